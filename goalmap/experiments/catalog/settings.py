"""The settings a run depends on besides its experiment's config, and the picks they take.

Every result records them and hashes them into its run id
(:class:`~goalmap.experiments.results.Run`), so a changed default makes new
runs. The picks of our experiments that other experiments take are read
here, each with where it comes from: C1's fits of ours
(:func:`~goalmap.experiments.catalog.fits.grid_fits`) and C2's PPO
(:data:`~goalmap.experiments.catalog.cheap_ppo.PICKS`) for E1's runs of
:data:`PICKED`, and P1's PPO (:func:`~goalmap.experiments.catalog.ppo_tuning.tuned_config`)
for every PPO run of E1 to E3.
"""

from __future__ import annotations

import json

from goalmap.experiments.catalog.fits import experiment_fits, follower_config
from goalmap.tasks import make_task

#: The runs C1's and C2's picks apply to: E1's ours and PPO, where they were judged. A sweep with the picks
#: in E2 to E4 too moved some of their curves beyond the seeds' intervals (E4's noise levels 0.01 and 0.5,
#: E2's PPO on masspoint-traj), and E4 compares noise levels fitted alike, so E2 to E4 keep their settings.
PICKED = {("data-efficiency", "ours"), ("data-efficiency", "ppo")}


def picked_settings(experiment: str):
    """The ``settings`` of an experiment whose runs of :data:`PICKED` take C1's and C2's picks."""
    def settings(task_name: str, method: str, profile: str) -> dict:
        from goalmap.experiments.catalog.fits import grid_fits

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


grid_settings = picked_settings("data-efficiency")
"""E1's settings (:func:`picked_settings`)."""


def ppo_settings(task, profile: str = "full", *, picked: bool = False):
    """PPO's settings in E1 to E3: experiment P1's pick for ``task``
    (:func:`goalmap.experiments.catalog.ppo_tuning.tuned_config`; the arena's own where P1 has not run); with
    ``picked`` (E1), experiment C2's pick of environments side by side on the full profile
    (:data:`goalmap.experiments.catalog.cheap_ppo.PICKS`)."""
    from goalmap.experiments.catalog.cheap_ppo import PICKS, ppo_config
    from goalmap.experiments.catalog.ppo_tuning import tuned_config

    if picked and profile == "full" and task.name in PICKS:
        return ppo_config(task, PICKS[task.name])
    return tuned_config(task)


def method_settings(task_name: str, method: str, profile: str) -> dict:
    """Every setting of a run of ``method`` on ``task_name`` besides the experiment's config.

    The task (layout, physics, instructions, success threshold, demonstrator)
    and the method's own: for ours, the follower (its encoder's complete
    settings included) and the Goal Exploration Process, with the fields a
    variant of the method sets (:mod:`goalmap.method.variants`: E4's noise); for PPO and BC
    their hyperparameters. Recorded in every result and hashed into its run
    id, so a changed default makes new runs.
    """

    from goalmap.baselines.bc import BCConfig
    from goalmap.method.exploration import GEPConfig

    from goalmap.method.variants import VARIANTS

    task = make_task(task_name)
    out = {"task": task.identity(),
           "demonstrator": task.demonstrator_identity}
    if method.startswith("ours"):
        variant = VARIANTS.get(method)  # a variant's own fields (E4's sigma), recorded as it runs them
        out["follower"] = follower_config(profile, **(dict(variant.follower) if variant else {})).resolved(task)
        out["exploration"] = GEPConfig.for_task(task, **(dict(variant.exploration) if variant else {})).to_dict()
    elif method == "ppo":
        out["ppo"] = ppo_settings(task, profile).to_dict()
    elif method == "bc":
        out["bc"] = BCConfig().to_dict()
    return json.loads(json.dumps(out))


def fits_settings(experiment: str):
    """The ``settings`` of an experiment that fits ours with :func:`~goalmap.experiments.catalog.fits.experiment_fits`:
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
