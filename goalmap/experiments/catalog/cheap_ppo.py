"""Experiment C2 (ours, beyond the paper): PPO stepping several environments at once, same curves?

E1's PPO steps one Gymnasium environment at a time, and every step pays a
policy forward pass of its own: about a third of a full sweep's compute.
C2 runs E1's PPO with ``n_envs`` environments side by side (one batched
forward pass of the policy for all of them per step, and one step of the
arena's batched stepper, :class:`goalmap.baselines.vec_env.InstructionVecEnv`),
keeping the environment steps per update (``n_steps * n_envs``) and every
other hyperparameter; it is compared with E1's committed ``ppo`` of the
settings it starts from (:func:`goalmap.experiments.catalog.cheap_follower.compare_with_e1`,
the same rule as C1): ``ppo-8envs`` from the arena's settings (E1's PPO when C2
first ran), ``ppo-tuned-8envs`` from P1's pick (E1's PPO now).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace

from goalmap.experiments.registry import Experiment, register_experiment
from goalmap.tasks import make_task

#: The variants: method name -> (environments side by side, the settings they start from: ``"arena"``, the
#: arena's own, as E1 ran PPO when C2 was first run; ``"tuned"``, P1's pick, as E1 runs it now).
VARIANTS = {"ppo-8envs": (8, "arena"), "ppo-tuned-8envs": (8, "tuned")}


#: C2's picks on the full profile: per task, the variant E1 to E3 train PPO with, by
#: :func:`goalmap.experiments.catalog.cheap_follower.pick_variants` on C2's committed runs (``tests/test_cost.py``).
PICKS = {"masspoint-traj": "ppo-tuned-8envs"}


@dataclass(frozen=True)
class CheapPPOConfig:
    """C2: E1's grid, for PPO only."""

    grid: tuple = (1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000)
    """Training steps at which PPO is scored (E1's)."""


def base_config(task, method: str):
    """The PPO settings variant ``method`` starts from on ``task``: the arena's, or P1's pick (pinned)."""
    from goalmap.baselines.ppo import PPOConfig
    from goalmap.experiments.catalog.ppo_tuning import tuned_config

    return PPOConfig.for_task(task) if VARIANTS[method][1] == "arena" else tuned_config(task)


def ppo_config(task, method: str):
    """PPO's settings of variant ``method`` on ``task``: :func:`base_config`'s, with ``n_envs`` environments
    and the steps per update kept."""
    base, n = base_config(task, method), VARIANTS[method][0]
    if base.n_steps % n:
        raise ValueError(f"{n} environments do not divide the {base.n_steps} steps of an update")
    return replace(base, n_envs=n * base.n_envs, n_steps=base.n_steps // n)


def variant_settings(task_name: str, method: str, profile: str) -> dict:
    """Every setting of a C2 run (as :func:`goalmap.experiments.catalog.definitions.method_settings`)."""
    task = make_task(task_name)
    return json.loads(json.dumps({"task": task.identity(), "ppo": ppo_config(task, method).to_dict()}))


def run_cheap_ppo(task_name: str, method: str, seed: int, profile: str, cfg: CheapPPOConfig) -> list:
    """One variant on one task: E1's PPO curve with ``n_envs`` environments side by side."""
    from goalmap.baselines import ppo
    from goalmap.experiments.results import curve_point as _point

    if method not in VARIANTS:
        raise ValueError(f"method must be one of {tuple(VARIANTS)}, got {method!r}")
    task = make_task(task_name)
    model = ppo.train(task, max(cfg.grid), seed=seed, eval_at=list(cfg.grid), config=ppo_config(task, method))
    return [_point(p["steps"], p["scores"], task) for p in model.curve]  # as E1's PPO curve


def run_reference(task_name: str, method: str, seed: int, profile: str) -> list:
    """The run variant ``method`` is judged against: PPO with :func:`base_config`, one environment (the
    baseline ``benchmarks/sweep_cost.py`` times a variant against in one process)."""
    from goalmap.baselines import ppo

    task, grid = make_task(task_name), CHEAP_PPO.configs[profile].grid
    return ppo.train(task, max(grid), seed=seed, eval_at=list(grid), config=base_config(task, method)).curve


CHEAP_PPO = register_experiment(Experiment(
    name="cheap-ppo", label="C2", title="PPO with several environments side by side", paper="ours",
    x_label="PPO training steps",
    configs={"quick": CheapPPOConfig(grid=(500, 1_000, 2_000)), "full": CheapPPOConfig()},
    methods=tuple(VARIANTS), runner=run_cheap_ppo, chapter="notebooks/06_data_efficiency",
    settings=variant_settings, in_report=False,
))

__all__ = ["CHEAP_PPO", "PICKS", "VARIANTS", "CheapPPOConfig", "base_config", "ppo_config", "run_cheap_ppo",
           "run_reference", "variant_settings"]
