"""The curves the experiments share: ours along a budget grid, PPO and BC, each with the robust evaluation.

One run of an experiment returns a *curve*, a list of points
``{"steps", "score", "success", "scores", ...}``
(:func:`~goalmap.experiments.results.curve_point`). The experiments of the
catalogue build theirs from these: :func:`follower_curve` (ours fitted and
followed at every budget of a grid), :func:`ppo_curve`, :func:`bc_curve`; the
last point of each also holds the robust evaluation (:data:`PERTURBED`).
"""

from __future__ import annotations

import numpy as np

from goalmap.experiments.catalog.fits import follower_config
from goalmap.experiments.catalog.robustness import PerturbedStarts, perturbed_actor, perturbed_params
from goalmap.experiments.catalog.settings import ppo_settings
from goalmap.experiments.results import curve_point

__all__ = ["PERTURBED", "bc_curve", "curve_point", "follower", "follower_curve", "grid_curve", "perturbed_ours",
           "ppo_curve", "with_perturbed"]


def follower(profile: str):
    """A new follower with the profile's settings (:func:`follower_config`)."""
    from goalmap.method.follower import InstructionFollower

    return InstructionFollower(follower_config(profile))


#: The robust evaluation's protocol at every run's final budget (:mod:`goalmap.experiments.catalog.robustness`).
PERTURBED = PerturbedStarts()


def follower_curve(task, buffer, demos, grid, seed, profile, *, config=None, warm: bool = False, extra=None):
    """Ours at every budget ``b`` of ``grid``: fit on the buffer's first ``b`` steps and follow (``steps = b``).

    ``config``: the follower's settings (default: the profile's); ``warm``: each fit starts from the
    previous budget's (experiment C1); ``extra(head)``: more fields for each point (T1's oracle).
    The last point also holds the robust evaluation (``"perturbed"``, :data:`PERTURBED`).
    """
    from goalmap.core import fit_cache
    from goalmap.method.follower import InstructionFollower

    config = follower(profile).config if config is None else config
    demo_tr = demos.trajectories()
    own = [] if getattr(demos, "codes", None) is None else [np.asarray(demos.codes)]  # sentence-labelled demos
    demo_key = fit_cache.digest(demo_tr.obs, demo_tr.lengths, np.asarray(demos.instruction_indices), *own)
    out, prev = [], None
    for b in grid:
        head = buffer.head(b)
        last = b == grid[-1]

        def fit_and_follow():
            nonlocal prev
            f = InstructionFollower(config).fit(task, head, demos, seed=seed, warm_start=prev if warm else None)
            scores = f.evaluate(task, seed=seed)
            prev = f
            point = {"steps": int(b), "steps_spent": int(head.steps), "score": float(scores.mean()),
                     "success": float(task.success(scores).mean()), "scores": scores.tolist()}
            if last:
                point["perturbed"] = perturbed_ours(f, task, seed)
            return point

        if warm:  # a warm fit depends on the previous one: never cached
            point = fit_and_follow()
        else:  # the same fit, on the same bytes, is done once per sweep (goalmap.core.fit_cache)
            point = fit_cache.point({"task": task.identity(), "follower": config.resolved(task), "seed": int(seed),
                                     "buffer": fit_cache.digest(head.params, head.obs, head.lengths),
                                     "demos": demo_key, "perturbed": PERTURBED.to_dict() if last else None},
                                    fit_and_follow)
        out.append({**point, **(extra(head) if extra else {})})
    return out


def perturbed_ours(follower, task, seed) -> dict:
    """The robust evaluation of a fitted follower: its chosen controllers, from perturbed starts."""
    return perturbed_params(task, follower.policy_for(task.instructions, seed=seed), PERTURBED, seed)


def grid_curve(task, buffer, demos, grid, seed, profile) -> list:
    """Ours along E1's budget grid: :func:`follower_curve`, with the fits experiment C1 picked for the task
    (:func:`goalmap.experiments.catalog.fits.grid_fits`; the profile's where it picked none)."""
    from goalmap.experiments.catalog.fits import grid_fits

    config, warm = grid_fits(task.name, profile)
    return follower_curve(task, buffer, demos, grid, seed, profile, config=config, warm=warm)


def ppo_curve(task, grid, seed, profile, *, picked: bool = False) -> list:
    """PPO (:func:`ppo_settings`, C2's pick where ``picked``) trained on ``task`` for ``max(grid)`` steps,
    scored at every step count of ``grid``."""
    from goalmap.baselines import ppo

    model = ppo.train(task, max(grid), seed=seed, eval_at=list(grid),
                      config=ppo_settings(task, profile, picked=picked))
    return with_perturbed([curve_point(p["steps"], p["scores"], task) for p in model.curve], task, model, seed,
                           code_dim=model.spec["code_dim"])


def with_perturbed(curve, task, model, seed, code_dim=None) -> list:
    """``curve`` with the robust evaluation of a baseline's final ``model`` in its last point."""
    curve[-1]["perturbed"] = perturbed_actor(task, model.act, PERTURBED, seed, code_dim=code_dim)
    return curve


def bc_curve(task, demos_grid, seed) -> list:
    """BC cloned from every number of demonstrations per instruction in ``demos_grid``."""
    from goalmap.baselines import bc

    points, last = bc.demo_curve(task, demos_grid, seed=seed, return_last=True)
    curve = [curve_point(p["steps"], p["scores"], task, demos=p["demos"]) for p in points]
    return with_perturbed(curve, task, last, seed)
