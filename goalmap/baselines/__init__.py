"""The paper's two baselines (paper section 4.1.3; the book, chapter 5).

- :mod:`goalmap.baselines.ppo`: reinforcement learning, Stable-Baselines3
  PPO on a hand-designed dense reward.
- :mod:`goalmap.baselines.bc`: imitation learning, behaviour cloning of the
  demonstrator's actions.

Both see the task through :class:`goalmap.baselines.wrapper.InstructionEnv`
(position, instruction code, phase) and are scored like the follower.
Chapter 5's budgets are in the profile (:mod:`goalmap.tasks.profiles`).
"""

from goalmap.baselines.wrapper import InstructionEnv, evaluate, random_scores, rollout_instructions

__all__ = ["InstructionEnv", "evaluate", "random_scores", "rollout_instructions"]
