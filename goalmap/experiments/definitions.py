"""The four experiments of the paper (section 4; the book, chapters 6 to 9), as typed configs and run functions.

Every experiment runs on the four tasks and for each of its methods; one run
is one (experiment, task, method, seed, config) and returns a *curve*: a list
of ``{"steps", "score", ...}`` points, ``score`` being the mean over the
task's instructions of its metric, ``steps`` the experiment's x axis:

- **E1 data-efficiency** (Fig. 2): environment steps. Ours: the GEP budget
  (with a fixed number of demonstrations); PPO: training steps; BC: the
  environment steps of its demonstrations.
- **E2 instruction-swap** (Fig. 3): adaptation data after switching from
  one-hot codes to random binary codes. Ours: demonstration steps of the new
  demonstrations (only ``Dist_phi`` is retrained, the buffer is reused, no new
  environment step); PPO: further training steps on the new codes; BC:
  demonstration steps of the new demonstrations it is retrained on.
- **E3 action-swap** (Fig. 4): environment steps in the new action space.
  Ours: the new GEP budget (encoder and ``Dist_phi`` kept); PPO, BC: start over.
- **E4 noise-ablation**: ours only, GEP budget, for each ``sigma``.

Ours uses the follower's defaults (``FollowerConfig``) except for its
encoders' and ``Dist_phi``'s training settings, which come from the profile
(``Profile.encoders``, ``Profile.distance``; :func:`follower_config`): fewer
epochs of ``f_traj`` and shorter fits of ``Dist_phi`` on ``quick``.

Each experiment is registered as one record (:mod:`goalmap.experiments.registry`)
at the end of this module.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from goalmap.experiments.fits import experiment_fits, follower_config
from goalmap.experiments.registry import Experiment, register_experiment
from goalmap.experiments.results import curve_point as _point
from goalmap.experiments.robustness import PerturbedStarts, perturbed_actor, perturbed_params
from goalmap.tasks import make_task

METHODS = ("ours", "ppo", "bc")


@dataclass(frozen=True)
class DataEfficiencyConfig:
    """E1: score against environment steps."""

    grid: tuple = (1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000)
    """Environment-step budgets at which every method is scored (the book, chapters 6 to 9)."""
    demos_per_instruction: int = 5
    """Demonstrations per instruction given to ours (observations only)."""
    bc_demos: tuple = (1, 2, 5, 10, 20)
    """Demonstrations per instruction of BC's curve (its x value: their environment steps)."""


@dataclass(frozen=True)
class InstructionSwapConfig:
    """E2: adapting to an unfamiliar instruction set (random binary codes)."""

    pretrain_steps: int = 20_000
    """Environment steps of the first stage: ours' GEP budget and PPO's pre-training."""
    demos_per_instruction: int = 5
    """Demonstrations per instruction of the original (one-hot) instruction set."""
    adapt_demos: tuple = (1, 2, 5, 10)
    """New demonstrations per instruction (ours and BC)."""
    ppo_adapt_grid: tuple = (1_000, 2_000, 5_000, 10_000, 20_000, 50_000)
    """Further PPO training steps on the new codes."""


@dataclass(frozen=True)
class ActionSwapConfig:
    """E3: adapting to a new action space (``action_space="alt"``)."""

    pretrain_steps: int = 20_000
    """GEP budget in the original action space (trains ours' encoder and ``Dist_phi``)."""
    grid: tuple = (1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000)
    """Environment-step budgets in the new action space."""
    demos_per_instruction: int = 5
    """Demonstrations per instruction (ours: in the original space; it keeps ``Dist_phi``)."""
    bc_demos: tuple = (1, 2, 5, 10, 20)
    """BC's demonstrations per instruction, recorded in the new action space."""


@dataclass(frozen=True)
class NoiseAblationConfig:
    """E4: GEP's parameter-noise ``sigma``."""

    sigmas: tuple = (0.01, 0.1, 0.5)
    """The noise levels compared (paper section 4.5)."""
    grid: tuple = (1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000, 200_000)
    """GEP budgets at which the follower is scored."""
    demos_per_instruction: int = 5
    """Demonstrations per instruction."""


# -- the run functions ------------------------------------------------------------------

def follower(profile: str):
    """A new follower with the profile's settings (:func:`follower_config`)."""
    from goalmap.follower import InstructionFollower

    return InstructionFollower(follower_config(profile))


#: The robust evaluation's protocol at every run's final budget (:mod:`goalmap.experiments.robustness`).
PERTURBED = PerturbedStarts()


def _follower_curve(task, buffer, demos, grid, seed, profile, *, config=None, warm: bool = False, extra=None):
    """Ours at every budget ``b`` of ``grid``: fit on the buffer's first ``b`` steps and follow (``steps = b``).

    ``config``: the follower's settings (default: the profile's); ``warm``: each fit starts from the
    previous budget's (experiment C1); ``extra(head)``: more fields for each point (T1's oracle).
    The last point also holds the robust evaluation (``"perturbed"``, :data:`PERTURBED`).
    """
    from goalmap import fit_cache
    from goalmap.follower import InstructionFollower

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
                point["perturbed"] = _perturbed_ours(f, task, seed)
            return point

        if warm:  # a warm fit depends on the previous one: never cached
            point = fit_and_follow()
        else:  # the same fit, on the same bytes, is done once per sweep (goalmap.fit_cache)
            point = fit_cache.point({"task": task.identity(), "follower": config.resolved(task), "seed": int(seed),
                                     "buffer": fit_cache.digest(head.params, head.obs, head.lengths),
                                     "demos": demo_key, "perturbed": PERTURBED.to_dict() if last else None},
                                    fit_and_follow)
        out.append({**point, **(extra(head) if extra else {})})
    return out


def _perturbed_ours(follower, task, seed) -> dict:
    """The robust evaluation of a fitted follower: its chosen controllers, from perturbed starts."""
    return perturbed_params(task, follower.policy_for(task.instructions, seed=seed), PERTURBED, seed)


#: The runs C1's and C2's picks apply to: E1's ours and PPO, where they were judged. A sweep with the picks
#: in E2 to E4 too moved some of their curves beyond the seeds' intervals (E4's noise levels 0.01 and 0.5,
#: E2's PPO on masspoint-traj), and E4 compares noise levels fitted alike, so E2 to E4 keep their settings.
PICKED = {("data-efficiency", "ours"), ("data-efficiency", "ppo")}


def _grid_curve(task, buffer, demos, grid, seed, profile) -> list:
    """Ours along E1's budget grid: :func:`_follower_curve`, with the fits experiment C1 picked for the task
    (:func:`goalmap.experiments.fits.grid_fits`; the profile's where it picked none)."""
    from goalmap.experiments.fits import grid_fits

    config, warm = grid_fits(task.name, profile)
    return _follower_curve(task, buffer, demos, grid, seed, profile, config=config, warm=warm)


def _picked_settings(experiment: str):
    """The ``settings`` of an experiment whose runs of :data:`PICKED` take C1's and C2's picks."""
    def settings(task_name: str, method: str, profile: str) -> dict:
        from goalmap.experiments.fits import grid_fits

        out = method_settings(task_name, method, profile)
        if (experiment, method) not in PICKED:
            return out
        if method == "ppo":
            out["ppo"] = ppo_settings(make_task(task_name), profile, picked=True).to_dict()
            return out
        config, warm = grid_fits(task_name, profile)
        if config is not None:
            out["follower"] = json.loads(json.dumps(config.resolved(make_task(task_name))))
            out["warm_start"] = warm
        return out

    settings.__doc__ = (f":func:`method_settings` of {experiment}, with C1's and C2's picks for its runs of "
                        ":data:`PICKED`.")
    return settings


grid_settings = _picked_settings("data-efficiency")
"""E1's settings (:func:`_picked_settings`)."""


def ppo_settings(task, profile: str = "full", *, picked: bool = False):
    """PPO's settings in E1 to E3: experiment P1's pick for ``task``
    (:func:`goalmap.experiments.ppo_tuning.tuned_config`; the arena's own where P1 has not run); with
    ``picked`` (E1), experiment C2's pick of environments side by side on the full profile
    (:data:`goalmap.experiments.cheap_ppo.PICKS`)."""
    from goalmap.experiments.cheap_ppo import PICKS, ppo_config
    from goalmap.experiments.ppo_tuning import tuned_config

    if picked and profile == "full" and task.name in PICKS:
        return ppo_config(task, PICKS[task.name])
    return tuned_config(task)


def _ppo_curve(task, grid, seed, profile, *, picked: bool = False) -> list:
    """PPO (:func:`ppo_settings`, C2's pick where ``picked``) trained on ``task`` for ``max(grid)`` steps,
    scored at every step count of ``grid``."""
    from goalmap.baselines import ppo

    model = ppo.train(task, max(grid), seed=seed, eval_at=list(grid),
                      config=ppo_settings(task, profile, picked=picked))
    return _with_perturbed([_point(p["steps"], p["scores"], task) for p in model.curve], task, model, seed,
                           code_dim=model.spec["code_dim"])


def _with_perturbed(curve, task, model, seed, code_dim=None) -> list:
    """``curve`` with the robust evaluation of a baseline's final ``model`` in its last point."""
    curve[-1]["perturbed"] = perturbed_actor(task, model.act, PERTURBED, seed, code_dim=code_dim)
    return curve


def _bc_curve(task, demos_grid, seed) -> list:
    """BC cloned from every number of demonstrations per instruction in ``demos_grid``."""
    from goalmap.baselines import bc

    points, last = bc.demo_curve(task, demos_grid, seed=seed, return_last=True)
    curve = [_point(p["steps"], p["scores"], task, demos=p["demos"]) for p in points]
    return _with_perturbed(curve, task, last, seed)


def run_data_efficiency(task_name: str, method: str, seed: int, profile: str, cfg: DataEfficiencyConfig) -> list:
    from goalmap.exploration import explore_for

    task = make_task(task_name)
    if method == "ours":
        demos = task.demonstrate(cfg.demos_per_instruction, seed)
        buffer = explore_for(task, max(cfg.grid), demos, seed=seed)
        return _grid_curve(task, buffer, demos, cfg.grid, seed, profile)
    if method == "ppo":
        return _ppo_curve(task, cfg.grid, seed, profile, picked=True)
    if method == "bc":
        return _bc_curve(task, cfg.bc_demos, seed)
    raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def run_instruction_swap(task_name: str, method: str, seed: int, profile: str, cfg: InstructionSwapConfig) -> list:
    from goalmap.exploration import explore_for

    task = make_task(task_name)
    new_task = task.with_instructions("random-binary", seed=seed)  # 8-D codes, shuffled assignment
    pre = cfg.pretrain_steps
    if method == "ours":
        demos = task.demonstrate(cfg.demos_per_instruction, seed)
        ours = follower(profile).fit(task, explore_for(task, pre, demos, seed=seed), demos, seed=seed)
        all_new = new_task.demonstrate(max(cfg.adapt_demos), seed + 1000)
        rank = np.arange(len(all_new)) % max(cfg.adapt_demos)
        out = []
        for n in cfg.adapt_demos:
            sub = all_new.subset(np.flatnonzero(rank < n))
            scores = ours.fit_distance(new_task, sub, seed=seed).evaluate(new_task, seed=seed)
            out.append(_point(sub.steps, scores, new_task, demos=n))
        out[-1]["perturbed"] = _perturbed_ours(ours, new_task, seed)
        return out
    if method == "ppo":
        from goalmap.baselines import ppo

        model = ppo.train(task, pre, seed=seed, code_dim=max(task.code_dim, new_task.code_dim),
                          config=ppo_settings(task, profile))
        model = ppo.train(new_task, max(cfg.ppo_adapt_grid), seed=seed, init=model,
                          eval_at=[0, *cfg.ppo_adapt_grid])
        return _with_perturbed([_point(p["steps"], p["scores"], new_task) for p in model.curve], new_task, model,
                               seed, code_dim=model.spec["code_dim"])
    if method == "bc":
        return _bc_curve(new_task, cfg.adapt_demos, seed + 1000)
    raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def run_action_swap(task_name: str, method: str, seed: int, profile: str, cfg: ActionSwapConfig) -> list:
    from goalmap.exploration import explore_for

    task = make_task(task_name)
    alt = task.with_action_space("alt")
    if method == "ours":
        demos = task.demonstrate(cfg.demos_per_instruction, seed)  # in the original space: observations only
        ours = follower(profile).fit(task, explore_for(task, cfg.pretrain_steps, demos, seed=seed), demos, seed=seed)
        buffer = explore_for(alt, max(cfg.grid), demos, seed=seed + 1)  # re-explore in the new action space only
        out = []
        for b in cfg.grid:
            head = buffer.head(b)
            moved = ours.with_buffer(head, alt)
            scores = moved.evaluate(alt, seed=seed)
            out.append(_point(b, scores, alt, steps_spent=int(head.steps)))
        out[-1]["perturbed"] = _perturbed_ours(moved, alt, seed)
        return out
    if method == "ppo":
        return _ppo_curve(alt, cfg.grid, seed, profile)
    if method == "bc":
        return _bc_curve(alt, cfg.bc_demos, seed)
    raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def run_noise_ablation(task_name: str, method: str, seed: int, profile: str, cfg: NoiseAblationConfig) -> list:
    from goalmap.exploration import explore_for

    if not method.startswith("ours-sigma"):
        raise ValueError(f"method must be ours-sigma<value>, got {method!r}")
    sigma = float(method.removeprefix("ours-sigma"))
    task = make_task(task_name)
    demos = task.demonstrate(cfg.demos_per_instruction, seed)
    buffer = explore_for(task, max(cfg.grid), demos, noise=sigma, seed=seed)
    return _follower_curve(task, buffer, demos, cfg.grid, seed, profile)


# -- the settings a run depends on ------------------------------------------------------

def method_settings(task_name: str, method: str, profile: str) -> dict:
    """Every setting of a run of ``method`` on ``task_name`` besides the experiment's config.

    The task (layout, physics, instructions, success threshold, demonstrator)
    and the method's own: for ours, the follower (its encoder's complete
    settings included) and the Goal Exploration Process; for PPO and BC
    their hyperparameters. Recorded in every result and hashed into its run
    id, so a changed default makes new runs.
    """
    from dataclasses import asdict

    from goalmap.baselines.bc import BCConfig
    from goalmap.exploration import GEPConfig

    task = make_task(task_name)
    out = {"task": task.identity(),
           "demonstrator": {**asdict(task.demo_config), **task.environment.demonstrator_settings}}
    if method.startswith("ours"):

        out["follower"] = follower_config(profile).resolved(task)
        out["exploration"] = GEPConfig.for_task(task).to_dict()
    elif method == "ppo":
        out["ppo"] = ppo_settings(task, profile).to_dict()
    elif method == "bc":
        out["bc"] = BCConfig().to_dict()
    return json.loads(json.dumps(out))


def fits_settings(experiment: str):
    """The ``settings`` of an experiment that fits ours with :func:`~goalmap.experiments.fits.experiment_fits`:
    :func:`method_settings`, with those fits where they are not the profile's."""
    def settings(task_name: str, method: str, profile: str) -> dict:
        out = method_settings(task_name, method, profile)
        config = experiment_fits(experiment, task_name, profile)
        if method.startswith("ours") and config is not None:
            out["follower"] = json.loads(json.dumps(config.resolved(make_task(task_name))))
        return out

    settings.__doc__ = f":func:`method_settings` of {experiment}, with its fits (:func:`fits_settings`)."
    return settings


def action_swap_settings(task_name: str, method: str, profile: str) -> dict:
    """:func:`method_settings`, and what E3's new action space is (the arena's ``alt_action_space``)."""
    return {**method_settings(task_name, method, profile),
            "new_action_space": make_task(task_name).environment.alt_action_space}


# -- the records ------------------------------------------------------------------------

DATA_EFFICIENCY = register_experiment(Experiment(
    name="data-efficiency", label="E1", title="Data efficiency", paper="paper Fig. 2",
    x_label="environment steps (ours: GEP; PPO: training; BC: demonstrations)",
    units={"bc": "demonstration steps"},
    configs={"quick": DataEfficiencyConfig(grid=(500, 1_000, 2_000), demos_per_instruction=3, bc_demos=(1, 3)),
             "full": DataEfficiencyConfig()},
    methods=METHODS, runner=run_data_efficiency, chapter="notebooks/06_data_efficiency", settings=grid_settings,
))

INSTRUCTION_SWAP = register_experiment(Experiment(
    name="instruction-swap", label="E2", title="Unfamiliar instruction set", paper="paper Fig. 3",
    x_label="adaptation steps (ours, BC: new demonstrations; PPO: training)",
    units={"ours": "new demonstration steps", "bc": "new demonstration steps", "ppo": "further environment steps"},
    configs={"quick": InstructionSwapConfig(pretrain_steps=2_000, demos_per_instruction=3, adapt_demos=(1, 3),
                                            ppo_adapt_grid=(500, 1_000)),
             "full": InstructionSwapConfig(pretrain_steps=20_000)},
    methods=METHODS, runner=run_instruction_swap, chapter="notebooks/07_instruction_swap", settings=method_settings,
))

ACTION_SWAP = register_experiment(Experiment(
    name="action-swap", label="E3", title="New action space", paper="paper Fig. 4",
    x_label="environment steps in the new action space",
    units={"bc": "demonstration steps"},
    configs={"quick": ActionSwapConfig(pretrain_steps=2_000, grid=(500, 1_000, 2_000), demos_per_instruction=3,
                                       bc_demos=(1, 3)),
             "full": ActionSwapConfig(pretrain_steps=20_000)},
    methods=METHODS, runner=run_action_swap, chapter="notebooks/08_action_swap", settings=action_swap_settings,
))

NOISE_ABLATION = register_experiment(Experiment(
    name="noise-ablation", label="E4", title="GEP noise ablation", paper="paper section 4.5",
    x_label="GEP environment steps",
    configs={"quick": NoiseAblationConfig(grid=(500, 1_000, 2_000), demos_per_instruction=3),
             "full": NoiseAblationConfig()},
    methods=tuple(f"ours-sigma{s}" for s in NoiseAblationConfig().sigmas),
    runner=run_noise_ablation, chapter="notebooks/09_noise_ablation", settings=method_settings,
))
