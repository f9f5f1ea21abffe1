"""Experiment P1 (ours, beyond the paper): does PPO get a fair chance? A small disclosed tuning sweep.

E1 to E3 run PPO with fixed settings: Stable-Baselines3's defaults on
MassPoint and rl-baselines3-zoo's ``Reacher-v2`` entry on the Reacher (tuned
for another observation, horizon and a budget of 1M steps). Neither was tuned
for these tasks. P1 tries a handful of changes to each arena's settings, on
each task, with 2 seeds and E1's grid to 100k steps:

- ``ppo``: the arena's settings (E1's PPO);
- ``ppo-lr-x3`` / ``ppo-lr-div3``: the learning rate 3 times larger / smaller;
- ``ppo-nsteps-div4``: a quarter of the environment steps per update (4 times
  as many updates in the same budget; the minibatch size kept, capped by the rollout);
- ``ppo-ent0.01``: an entropy bonus of 0.01 (more exploration);
- ``ppo-lr-x3-nsteps-div4``: both of the first two changes.

The rule, written before the runs (:func:`best_setting`): per task, the
setting of least mean score over the 2 seeds at 100k steps, averaged with
its score at 50k (so that a setting good only at the very end is not
favoured); ties (within 0.005) go to the arena's settings, then to the order
above. The reported PPO runs of E1 to E3 then use each task's best setting.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace

import numpy as np

from goalmap.experiments.registry import Experiment, register_experiment
from goalmap.tasks import make_task

#: The settings tried: method name -> changes to the arena's PPOConfig, ``field: ("times", factor)``
#: or ``field: ("=", value)``.
SETTINGS = {
    "ppo": {},
    "ppo-lr-x3": {"learning_rate": ("times", 3.0)},
    "ppo-lr-div3": {"learning_rate": ("times", 1 / 3)},
    "ppo-nsteps-div4": {"n_steps": ("times", 1 / 4)},
    "ppo-ent0.01": {"ent_coef": ("=", 0.01)},
    "ppo-lr-x3-nsteps-div4": {"learning_rate": ("times", 3.0), "n_steps": ("times", 1 / 4)},
}
TIE = 0.005
"""Settings whose rule score is within this of the best are tied."""


@dataclass(frozen=True)
class PPOTuningConfig:
    """P1: PPO scored along E1's grid, for each setting."""

    grid: tuple = (1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000)
    """Training steps at which PPO is scored."""


def ppo_config(task, method: str):
    """PPO's settings ``method`` on ``task``: the arena's, changed as :data:`SETTINGS` says."""
    from goalmap.baselines.ppo import PPOConfig

    if method not in SETTINGS:
        raise ValueError(f"method must be one of {tuple(SETTINGS)}, got {method!r}")
    base = PPOConfig.for_task(task)
    changes = {}
    for name, (how, value) in SETTINGS[method].items():
        if how == "=":
            changes[name] = value
        elif name == "n_steps":
            changes[name] = max(1, int(round(base.n_steps * value)))
        else:
            changes[name] = getattr(base, name) * value
    if "n_steps" in changes:
        changes["batch_size"] = min(base.batch_size, changes["n_steps"] * base.n_envs)
    return replace(base, **changes)


def setting_settings(task_name: str, method: str, profile: str) -> dict:
    """Every setting of a P1 run (as :func:`goalmap.experiments.catalog.definitions.method_settings`)."""
    task = make_task(task_name)
    return json.loads(json.dumps({"task": task.identity(), "ppo": ppo_config(task, method).to_dict()}))


def run_ppo_tuning(task_name: str, method: str, seed: int, profile: str, cfg: PPOTuningConfig) -> list:
    """One setting on one task: PPO's curve along the grid."""
    from goalmap.baselines import ppo
    from goalmap.experiments.results import curve_point as _point

    task = make_task(task_name)
    config = ppo_config(task, method)
    model = ppo.train(task, max(cfg.grid), seed=seed, eval_at=list(cfg.grid), config=config)
    return [_point(p["steps"], p["scores"], task) for p in model.curve]


PPO_TUNING = register_experiment(Experiment(
    name="ppo-tuning", label="P1", title="PPO's settings, tuned a little per task", paper="ours",
    x_label="PPO training steps",
    configs={"quick": PPOTuningConfig(grid=(500, 1_000, 2_000)), "full": PPOTuningConfig()},
    methods=tuple(SETTINGS), runner=run_ppo_tuning, chapter="notebooks/05_baselines",
    settings=setting_settings, in_report=False, seeds={"quick": (0,), "full": (0, 1)},
))


#: Each task's setting as :func:`best_setting` picks it from the committed P1 runs (a test keeps the two
#: equal). The reported PPO runs of E1 to E3 are to use it (:func:`tuned_config`) from their full rerun on.
TUNED = {"masspoint-goal": "ppo-lr-x3", "masspoint-traj": "ppo-lr-div3", "reacher-goal": "ppo-lr-x3",
         "reacher-traj": "ppo"}


def tuned_config(task):
    """PPO's settings for ``task`` as P1 chose them (:data:`TUNED`; the arena's own where P1 has not run)."""
    return ppo_config(task, TUNED.get(task.name, "ppo"))


def best_setting(records: list, *, at=(50_000, 100_000)) -> dict:
    """The rule of the module docstring applied to P1 ``records``: ``{task: {"best", "scores", "tied"}}``.

    ``scores`` maps each setting to the mean over seeds and over the budgets ``at`` of its score.
    """
    out = {}
    for task in sorted({r["task"] for r in records}):
        scores = {}
        for m in SETTINGS:
            mine = [r for r in records if r["task"] == task and r["method"] == m]
            if mine:
                scores[m] = float(np.mean([p["score"] for r in mine for p in r["curve"] if p["steps"] in at]))
        best = min(scores.values())
        tied = [m for m in SETTINGS if m in scores and scores[m] <= best + TIE]
        out[task] = {"best": tied[0], "scores": scores, "tied": tied}
    return out


__all__ = ["PPO_TUNING", "PPOTuningConfig", "SETTINGS", "TUNED", "best_setting", "ppo_config", "run_ppo_tuning",
           "setting_settings", "tuned_config"]
