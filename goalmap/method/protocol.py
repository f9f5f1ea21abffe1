"""What every follower of the book is, ours and the baselines alike: one protocol.

Ours (:class:`goalmap.method.follower.InstructionFollower`), PPO
(:class:`goalmap.baselines.ppo.PPOFollower`) and BC
(:class:`goalmap.baselines.bc.BCFollower`) are made differently, since they
learn from different data (ours from observations only, PPO from rewards,
BC from demonstrated actions: each one's ``fit``), but once made they are
used alike:

- ``follow(task, *, seed=0) -> (scores, trajectories)``: every instruction of
  ``task`` followed once, its score by the task's metric (lower is better);
- ``evaluate(task, *, seed=0) -> scores``: the scores alone;
- ``save(path) -> Path``: a folder of checked files, written atomically;
- ``load(path, task=None)`` (a class method): the follower back; with a
  ``task``, checked to fit it (``ValueError`` otherwise).

What each can do beyond that is declared, not found by introspection:
:attr:`Follower.learns_from` and :attr:`Follower.warm_starts`.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from goalmap.core.trajectories import Trajectories

__all__ = ["LEARNS_FROM", "Follower"]

#: What a follower learns from: the paper's method needs observations only.
LEARNS_FROM = ("observations", "rewards", "actions")


@runtime_checkable
class Follower(Protocol):
    """A fitted follower of instructions (see the module docstring)."""

    learns_from: ClassVar[str]
    """One of :data:`LEARNS_FROM`: ``"observations"`` (ours), ``"rewards"`` (PPO), ``"actions"`` (BC)."""
    warm_starts: ClassVar[bool]
    """Whether its ``fit`` can start from another fit (ours: ``warm_start=``; PPO: ``init=``)."""

    def follow(self, task, *, seed: int = 0) -> tuple[np.ndarray, Trajectories]:
        """``(scores (n_instructions,), trajectories)``: every instruction of ``task`` followed once."""

    def evaluate(self, task, *, seed: int = 0) -> np.ndarray:
        """``(n_instructions,)`` the scores of :meth:`follow`."""

    def save(self, path) -> Path:
        """Write the follower to the folder ``path``; returns it."""

    @classmethod
    def load(cls, path, task=None) -> "Follower":
        """A follower written by :meth:`save`; with ``task``, checked to fit it."""
