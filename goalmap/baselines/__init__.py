"""The paper's two baselines (paper section 4.1.3; the book, chapter 5).

- :mod:`goalmap.baselines.ppo`: reinforcement learning, Stable-Baselines3
  PPO on a hand-designed dense reward.
- :mod:`goalmap.baselines.bc`: imitation learning, behaviour cloning of the
  demonstrator's actions.

Both see the task through :class:`goalmap.baselines.wrapper.InstructionEnv`
(position, instruction code, phase) and are scored like the follower.
:class:`BaselineBudgets` holds the budgets of chapter 5 per profile.
"""

from dataclasses import dataclass

from goalmap.baselines.wrapper import InstructionEnv, evaluate, random_scores, rollout_instructions
from goalmap.profiles import get_profile


@dataclass(frozen=True)
class BaselineBudgets:
    """Budgets of chapter 5 for one profile (ours)."""

    name: str
    """The profile: ``"quick"`` or ``"full"``."""
    ppo_steps: dict
    """PPO training budget (environment steps) per task of the chapter's learning curves."""
    bc_demos: tuple
    """Demonstrations per instruction of the BC demo curves."""
    bc_tasks: tuple
    """Tasks of the BC demo curves."""
    seed: int = 0
    """Seed of the chapter's runs (one run each: the chapter shows the method, chapter E1 the statistics)."""


BASELINE_BUDGETS = {
    "quick": BaselineBudgets(
        name="quick", ppo_steps={"masspoint-goal": 5_000, "reacher-goal": 5_000}, bc_demos=(1, 2, 5),
        bc_tasks=("masspoint-goal", "reacher-goal", "masspoint-traj"),
    ),
    "full": BaselineBudgets(
        name="full", ppo_steps={"masspoint-goal": 100_000, "reacher-goal": 50_000},
        bc_demos=(1, 2, 5, 10, 20), bc_tasks=("masspoint-goal", "reacher-goal", "masspoint-traj", "reacher-traj"),
    ),
}


def get_baseline_budgets(name: str | None = None) -> BaselineBudgets:
    """The chapter-5 budgets of the profile ``name``, or of the one ``GOALMAP_PROFILE`` selects."""
    return BASELINE_BUDGETS[get_profile(name).name]


__all__ = ["BASELINE_BUDGETS", "BaselineBudgets", "InstructionEnv", "evaluate", "get_baseline_budgets",
           "random_scores", "rollout_instructions"]
