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

from dataclasses import dataclass, field

import numpy as np

from goalmap.experiments.catalog.curves import (  # noqa: F401  (PERTURBED, follower: part of E1-E4's API)
    PERTURBED,
    bc_curve,
    curve_point,
    follower,
    follower_curve,
    grid_curve,
    perturbed_ours,
    ppo_curve,
    with_perturbed,
)
from goalmap.experiments.catalog.settings import (  # noqa: F401  (re-exported: the settings of E1-E4's runs)
    PICKED,
    action_swap_settings,
    fits_settings,
    grid_settings,
    method_settings,
    ppo_settings,
)
from goalmap.experiments.registry import Experiment, register_experiment
from goalmap.method.variants import Variant, get_variant, register_variant
from goalmap.tasks import make_task

METHODS = ("ours", "ppo", "bc")


@dataclass(frozen=True)
class DataEfficiencyConfig:
    """E1: score against environment steps."""

    grid: tuple = field(default=(1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000), metadata={"steps": True})
    """Environment-step budgets at which every method is scored (the book, chapters 6 to 9)."""
    demos_per_instruction: int = 5
    """Demonstrations per instruction given to ours (observations only)."""
    bc_demos: tuple = (1, 2, 5, 10, 20)
    """Demonstrations per instruction of BC's curve (its x value: their environment steps)."""


@dataclass(frozen=True)
class InstructionSwapConfig:
    """E2: adapting to an unfamiliar instruction set (random binary codes)."""

    pretrain_steps: int = field(default=20_000, metadata={"steps": True})
    """Environment steps of the first stage: ours' GEP budget and PPO's pre-training."""
    demos_per_instruction: int = 5
    """Demonstrations per instruction of the original (one-hot) instruction set."""
    adapt_demos: tuple = (1, 2, 5, 10)
    """New demonstrations per instruction (ours and BC)."""
    ppo_adapt_grid: tuple = field(default=(1_000, 2_000, 5_000, 10_000, 20_000, 50_000), metadata={"steps": True})
    """Further PPO training steps on the new codes."""


@dataclass(frozen=True)
class ActionSwapConfig:
    """E3: adapting to a new action space (``action_space="alt"``)."""

    pretrain_steps: int = field(default=20_000, metadata={"steps": True})
    """GEP budget in the original action space (trains ours' encoder and ``Dist_phi``)."""
    grid: tuple = field(default=(1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000), metadata={"steps": True})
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
    grid: tuple = field(default=(1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000, 200_000),
                        metadata={"steps": True})
    """GEP budgets at which the follower is scored."""
    demos_per_instruction: int = 5
    """Demonstrations per instruction."""


def run_data_efficiency(task_name: str, method: str, seed: int, profile: str, cfg: DataEfficiencyConfig) -> list:
    from goalmap.method.exploration import explore_for

    task = make_task(task_name)
    if method == "ours":
        demos = task.demonstrate(cfg.demos_per_instruction, seed)
        buffer = explore_for(task, max(cfg.grid), demos, seed=seed)
        return grid_curve(task, buffer, demos, cfg.grid, seed, profile)
    if method == "ppo":
        return ppo_curve(task, cfg.grid, seed, profile, picked=True)
    if method == "bc":
        return bc_curve(task, cfg.bc_demos, seed)
    raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def run_instruction_swap(task_name: str, method: str, seed: int, profile: str, cfg: InstructionSwapConfig) -> list:
    from goalmap.method.exploration import explore_for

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
            out.append(curve_point(sub.steps, scores, new_task, demos=n))
        out[-1]["perturbed"] = perturbed_ours(ours, new_task, seed)
        return out
    if method == "ppo":
        from goalmap.baselines import ppo

        model = ppo.train(task, pre, seed=seed, code_dim=max(task.code_dim, new_task.code_dim),
                          config=ppo_settings(task, profile))
        model = ppo.train(new_task, max(cfg.ppo_adapt_grid), seed=seed, init=model,
                          eval_at=[0, *cfg.ppo_adapt_grid])
        return with_perturbed([curve_point(p["steps"], p["scores"], new_task) for p in model.curve], new_task, model,
                               seed, code_dim=model.spec["code_dim"])
    if method == "bc":
        return bc_curve(new_task, cfg.adapt_demos, seed + 1000)
    raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def run_action_swap(task_name: str, method: str, seed: int, profile: str, cfg: ActionSwapConfig) -> list:
    from goalmap.method.exploration import explore_for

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
            out.append(curve_point(b, scores, alt, steps_spent=int(head.steps)))
        out[-1]["perturbed"] = perturbed_ours(moved, alt, seed)
        return out
    if method == "ppo":
        return ppo_curve(alt, cfg.grid, seed, profile)
    if method == "bc":
        return bc_curve(alt, cfg.bc_demos, seed)
    raise ValueError(f"method must be one of {METHODS}, got {method!r}")


#: E4's noise levels as variants of the method (the paper's ablation, section 4.5): ``ours-sigma<value>``.
SIGMA_COLORS = {0.01: "#9ecae1", 0.1: "#1f77b4", 0.5: "#08306b"}
SIGMA_VARIANTS = tuple(register_variant(Variant(f"ours-sigma{s}", f"ours, $\\sigma$ = {s}", exploration={"noise": s},
                                                origin="paper", color=SIGMA_COLORS.get(s))).name
                       for s in NoiseAblationConfig().sigmas)


def run_noise_ablation(task_name: str, method: str, seed: int, profile: str, cfg: NoiseAblationConfig) -> list:
    from goalmap.method.exploration import explore_for

    if method not in SIGMA_VARIANTS:
        raise ValueError(f"method must be one of {SIGMA_VARIANTS}, got {method!r}")
    sigma = get_variant(method).exploration["noise"]
    task = make_task(task_name)
    demos = task.demonstrate(cfg.demos_per_instruction, seed)
    buffer = explore_for(task, max(cfg.grid), demos, noise=sigma, seed=seed)
    return follower_curve(task, buffer, demos, cfg.grid, seed, profile)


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
    methods=SIGMA_VARIANTS,
    runner=run_noise_ablation, chapter="notebooks/09_noise_ablation", settings=method_settings,
))
