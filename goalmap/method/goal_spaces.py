"""Goal spaces: what ``Dist_phi(c, g)`` takes as its goal ``g``, and how GSP finds the nearest entry.

The paper's follower learns ``Dist_phi(c, g)`` on goals and searches them
(section 3.3); what a goal is, is left open. Three readings, chosen with
``FollowerConfig(goal_space=...)``:

- ``"task"`` (ours, the default): the task's behavioural feature, the one GEP
  explores with: ``o_T`` (goal task) or ``(o_mid, o_T)`` (trajectory task).
- ``"latent"`` (the paper's reading: the learned goal space of Péré et al.,
  2018): the trajectory encoder's latent ``h = f(tau)``, in which the
  demonstrations are compared with the buffer (Eq. 2).
- ``"points"`` (ours, a control): ``K`` points of the trajectory, equally
  spaced in time from ``o_0`` to ``o_T`` (``goal_points``), a richer
  hand-made summary.

A :class:`GoalSpace` holds the buffer entries' goals in that space, the box
the network and CEM work in, and the nearest-entry search of GSP.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

GOAL_SPACES = ("task", "latent", "points")

__all__ = ["GOAL_SPACES", "GoalSpace", "embed", "point_features"]


def point_features(trajectories, k: int) -> np.ndarray:
    """``(n, 2k)``: ``k`` observations of each trajectory equally spaced in time over its steps ``0..T``."""
    obs, lengths = np.asarray(trajectories.obs, dtype=np.float64), np.asarray(trajectories.lengths)
    t = np.rint(np.linspace(0.0, 1.0, k)[None, :] * lengths[:, None]).astype(np.int64)  # (n, k)
    return obs[np.arange(len(obs))[:, None], t].reshape(len(obs), k * obs.shape[-1])  # n = 0 gives (0, 2k)


def embed(name: str, trajectories, *, task, encoder, points: int = 8) -> np.ndarray:
    """The goals of ``trajectories`` in the goal space ``name``."""
    if name == "task":
        return task.goals(trajectories)
    if name == "latent":
        return encoder.encode(trajectories)
    if name == "points":
        return point_features(trajectories, points)
    raise ValueError(f"goal_space must be one of {GOAL_SPACES}, got {name!r}")


class GoalSpace:
    """The buffer's goals in one goal space, their box, and GSP's nearest-entry search.

    Build one with :meth:`of`. ``goals`` is ``(n, d)``, row ``i`` for buffer
    entry ``i``; ``bounds`` the ``(low, high)`` box of CEM and of the
    network's input scaling.
    """

    def __init__(self, name: str, goals: np.ndarray, bounds, buffer=None):
        self.name = name
        self.goals = np.asarray(goals, dtype=np.float64)
        self.bounds = tuple(np.asarray(b, dtype=np.float64) for b in bounds)
        self._buffer = buffer  # the task space searches with the buffer's own index
        self._tree = None

    @classmethod
    def of(cls, name: str, *, task, buffer, encoder, points: int = 8) -> "GoalSpace":
        """The goal space ``name`` over ``buffer`` (see the module docstring)."""
        if name == "task":
            return cls(name, buffer.goals, task.goal_bounds, buffer)
        if name == "latent":
            h = encoder.encode(buffer.trajectories())
            low, high = h.min(axis=0), h.max(axis=0)
            pad = 0.05 * np.maximum(high - low, 1e-6)  # a margin, and never an empty side
            return cls(name, h, (low - pad, high + pad))
        if name == "points":
            low, high = task.obs_bounds
            return cls(name, point_features(buffer.trajectories(), points), (np.tile(low, points), np.tile(high, points)))
        raise ValueError(f"goal_space must be one of {GOAL_SPACES}, got {name!r}")

    def embed(self, trajectories, *, task, encoder, points: int = 8) -> np.ndarray:
        """Goals of other trajectories (demonstrations, say) in this space."""
        return embed(self.name, trajectories, task=task, encoder=encoder, points=points)

    @property
    def dim(self) -> int:
        return self.goals.shape[1]

    def nearest(self, query) -> np.ndarray:
        """``(m,)``: the buffer entry whose goal is nearest each row of ``query`` (Euclidean)."""
        query = np.asarray(query, dtype=np.float64)
        if self._buffer is not None:
            return self._buffer.nearest(query, k=1)[1][:, 0]
        if self._tree is None:
            self._tree = cKDTree(self.goals)
        return np.asarray(self._tree.query(query, k=1)[1], dtype=np.int64).reshape(len(query))
