"""Budgets, decided in one place.

``quick`` runs in seconds to minutes (CI and nbval); ``full`` makes the
published book. The profile comes from the environment variable
``GOALMAP_PROFILE`` (default ``full``); notebooks read it from here and never
hard-code a budget.

A :class:`Profile` holds every budget of the chapters: the ones that do not
depend on the arena are its fields; the ones that do (exploration steps,
PPO steps) are in each environment's record (:class:`goalmap.envs.Budgets`)
and read through :meth:`Profile.budgets`. An experiment's grids are in its
own record (:mod:`goalmap.experiments`), one config per profile name, so
that adding an experiment or an environment touches no file but its own.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from goalmap.envs import Budgets, environment_names, get_environment, split_task_name

PROFILE_ENV = "GOALMAP_PROFILE"


@dataclass(frozen=True)
class Profile:
    """The budgets of one profile."""

    name: str
    """``"quick"`` or ``"full"``."""
    demos_per_instruction: int
    """Demonstrations per instruction drawn in the chapters."""
    random_controllers: int
    """Random controllers drawn in chapter 1."""
    seeds: tuple
    """Seeds of the experiments' runs and of chapter 2's curves."""
    encoders: dict = field(default_factory=dict)
    """Settings of the follower's encoders (``FollowerConfig.encoders``): fewer epochs on ``quick``."""
    distance: dict = field(default_factory=dict)
    """Settings of ``Dist_phi``'s training (fields of ``DistanceConfig``): shorter fits on ``quick``."""
    curve_points: int = 12
    """Chapter 2: step counts per exploration curve, log-spaced from ``first_step`` to the budget."""
    first_step: int = 1_000
    """Chapter 2: first step count of the curves."""
    ppo_tasks: tuple = ("masspoint-goal", "reacher-goal")
    """Chapter 5: tasks of the PPO learning curves (each arena's budget: :meth:`ppo_steps`)."""
    bc_demos: tuple = (1, 2, 5, 10, 20)
    """Chapter 5: demonstrations per instruction of the BC curves."""
    bc_tasks: tuple = ()
    """Chapter 5: tasks of the BC curves."""
    baseline_seed: int = 0
    """Chapter 5: seed of its runs (one run each: the chapter shows the method, E1 the statistics)."""

    def budgets(self, task) -> Budgets:
        """The arena budgets of ``task`` (a Task, or a task or arena name) on this profile."""
        name = task if isinstance(task, str) else task.arena
        arena = name if name in environment_names() else split_task_name(name)[0]
        return get_environment(arena).budgets[self.name]

    def explore_steps(self, task) -> int:
        """GEP budget of the chapters' exploration runs of ``task`` (a Task or a task name)."""
        kind = split_task_name(task)[1] if isinstance(task, str) else task.kind
        return self.budgets(task).explore_steps[kind]

    def curve_steps(self, task) -> int:
        """Chapter 2: GEP budget of the exploration curves of ``task``'s arena."""
        return self.budgets(task).curve_steps

    def ppo_steps(self, task) -> int:
        """Chapter 5: PPO's training budget on ``task``'s arena."""
        return self.budgets(task).ppo_steps

    def at_steps(self, task) -> np.ndarray:
        """Chapter 2: the step counts of the curves of ``task``'s arena (10,000 always among them)."""
        budget = self.curve_steps(task)
        grid = np.geomspace(self.first_step, budget, self.curve_points).round().astype(np.int64)
        return np.unique(np.concatenate([grid, [10_000] if 10_000 <= budget else []]).astype(np.int64))


PROFILES = {
    "quick": Profile(
        name="quick", demos_per_instruction=3, random_controllers=64, seeds=(0,),
        encoders={"gru-autoencoder": {"epochs": 15}}, distance={"batches_per_epoch": 25, "patience": 5},
        curve_points=8, bc_demos=(1, 2, 5),
        bc_tasks=("masspoint-goal", "reacher-goal", "masspoint-traj"),
    ),
    "full": Profile(
        name="full", demos_per_instruction=5, random_controllers=256, seeds=(0, 1, 2, 3, 4),
        bc_demos=(1, 2, 5, 10, 20), bc_tasks=("masspoint-goal", "reacher-goal", "masspoint-traj", "reacher-traj"),
    ),
}


def get_profile(name: str | None = None) -> Profile:
    """The profile ``name``, or the one ``GOALMAP_PROFILE`` selects (default ``full``)."""
    name = name or os.environ.get(PROFILE_ENV, "full")
    if name not in PROFILES:
        raise ValueError(f"profile must be one of {tuple(PROFILES)}, got {name!r} (from ${PROFILE_ENV})")
    return PROFILES[name]
