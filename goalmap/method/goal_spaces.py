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
- ``"via"`` (the paper's 4-D space of an intermediate point and the target,
  section 4.1.4, with ours the rule that reads the intermediate point from the
  trajectory, :mod:`goalmap.method.via`): ``(v, o_T)``. With
  ``FollowerConfig(relabel=True)`` (ours) the buffer holds every pair
  ``(o_t, o_t')``, ``t <= t'``, of each path as a goal that entry reached
  (hindsight relabelling), and GSP returns the entry of the nearest one.

Each reading is a record (:class:`GoalSpaceKind`), registered by name
(:func:`register_goal_space`); a :class:`GoalSpace` holds the buffer
entries' goals in one of them, the box the network and CEM work in, and the
nearest-entry search of GSP.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["GOAL_SPACES", "GoalSpace", "GoalSpaceKind", "embed", "get_goal_space", "goal_space_names",
           "point_features", "register_goal_space", "unregister_goal_space"]


def point_features(trajectories, k: int) -> np.ndarray:
    """``(n, 2k)``: ``k`` observations of each trajectory equally spaced in time over its steps ``0..T``."""
    obs, lengths = np.asarray(trajectories.obs, dtype=np.float64), np.asarray(trajectories.lengths)
    t = np.rint(np.linspace(0.0, 1.0, k)[None, :] * lengths[:, None]).astype(np.int64)  # (n, k)
    return obs[np.arange(len(obs))[:, None], t].reshape(len(obs), k * obs.shape[-1])  # n = 0 gives (0, 2k)


@dataclass(frozen=True)
class GoalSpaceKind:
    """One reading of "goal" (see the module docstring): how to embed trajectories, and the box of the goals."""

    name: str
    """Its name in ``FollowerConfig(goal_space=...)``."""
    embed: Callable
    """``embed(trajectories, *, task, encoder, points) -> (n, d)`` goals."""
    bounds: Callable
    """``bounds(goals, *, task, points) -> (low, high)``: the box of CEM and of ``Dist_phi``'s input scaling,
    given the buffer's goals."""
    origin: str = "ours"
    """``"paper"`` or ``"ours"``."""
    buffer_goals: bool = False
    """Whether the buffer's own goals are this space's (GSP then searches with the buffer's own index)."""


def _latent_box(h, *, task, points):
    low, high = h.min(axis=0), h.max(axis=0)
    pad = 0.05 * np.maximum(high - low, 1e-6)  # a margin, and never an empty side
    return low - pad, high + pad


def _points_box(goals, *, task, points):
    low, high = task.obs_bounds
    return np.tile(low, points), np.tile(high, points)


_REGISTRY: dict[str, GoalSpaceKind] = {}


def register_goal_space(kind: GoalSpaceKind, *, replace: bool = False) -> GoalSpaceKind:
    """Add a goal space; returns it. ``FollowerConfig(goal_space=kind.name)`` then chooses it."""
    if not isinstance(kind, GoalSpaceKind):
        raise TypeError(f"kind must be a GoalSpaceKind, got {type(kind).__name__}")
    if kind.name in _REGISTRY and _REGISTRY[kind.name] is not kind and not replace:
        raise ValueError(f"a goal space named {kind.name!r} is already registered")
    _REGISTRY[kind.name] = kind
    return kind


def unregister_goal_space(name: str) -> GoalSpaceKind:
    """Remove the goal space ``name``; returns its record."""
    return _REGISTRY.pop(get_goal_space(name).name)


def get_goal_space(name: str) -> GoalSpaceKind:
    """The goal space registered as ``name``."""
    if name not in _REGISTRY:
        raise ValueError(f"goal_space must be one of {goal_space_names()}, got {name!r}")
    return _REGISTRY[name]


def goal_space_names() -> tuple:
    """The registered goal spaces' names."""
    return tuple(_REGISTRY)


register_goal_space(GoalSpaceKind("task", lambda tr, *, task, encoder, points: task.goals(tr),
                                  lambda goals, *, task, points: task.goal_bounds, buffer_goals=True))
register_goal_space(GoalSpaceKind("latent", lambda tr, *, task, encoder, points: encoder.encode(tr), _latent_box,
                                  origin="paper"))
register_goal_space(GoalSpaceKind("points", lambda tr, *, task, encoder, points: point_features(tr, points),
                                  _points_box))


def _via_embed(tr, *, task, encoder, points):
    from goalmap.method.via import via_goals

    return via_goals(tr)


def _via_box(goals, *, task, points):
    low, high = task.obs_bounds
    return np.tile(low, 2), np.tile(high, 2)


register_goal_space(GoalSpaceKind("via", _via_embed, _via_box, origin="paper"))

#: The goal spaces of the library (others may be registered): the task's goal, the latent h, K points.
GOAL_SPACES = goal_space_names()


def embed(name: str, trajectories, *, task, encoder, points: int = 8) -> np.ndarray:
    """The goals of ``trajectories`` in the goal space ``name``."""
    return get_goal_space(name).embed(trajectories, task=task, encoder=encoder, points=points)


class GoalSpace:
    """The buffer's goals in one goal space, their box, and GSP's nearest-entry search.

    Build one with :meth:`of`. ``goals`` is ``(n, d)``, row ``i`` for buffer
    entry ``i``; ``bounds`` the ``(low, high)`` box of CEM and of the
    network's input scaling.
    """

    def __init__(self, name: str, goals: np.ndarray, bounds, buffer=None, entries=None):
        self.name = name
        self.goals = np.asarray(goals, dtype=np.float32 if entries is not None else np.float64)
        self.bounds = tuple(np.asarray(b, dtype=np.float64) for b in bounds)
        self.entries = None if entries is None else np.asarray(entries, dtype=np.int64)
        """``(n_goals,)``: the buffer entry of each goal row, for a relabelled buffer (``None``: row ``i`` is
        entry ``i``)."""
        self._buffer = buffer  # the task space searches with the buffer's own index
        self._tree = None

    @classmethod
    def of(cls, name: str, *, task, buffer, encoder, points: int = 8, relabel: bool = False,
           stride: int = 1, bounds=None) -> "GoalSpace":
        """The goal space ``name`` over ``buffer`` (see the module docstring); ``relabel``: every pair of
        each path's positions as a goal (``"via"`` only), at ``stride`` steps; ``bounds``: the box to keep
        (a loaded follower's), instead of the kind's."""
        kind = get_goal_space(name)
        if relabel:
            from goalmap.method.via import relabel as relabelled

            if name != "via":
                raise ValueError(f"relabel needs the goal space 'via' (pairs of positions), got {name!r}")
            goals, entries = relabelled(buffer.trajectories(), stride=stride)
            box = bounds if bounds is not None else kind.bounds(goals, task=task, points=points)
            return cls(name, goals, box, entries=entries)
        if kind.buffer_goals:
            box = bounds if bounds is not None else kind.bounds(buffer.goals, task=task, points=points)
            return cls(name, buffer.goals, box, buffer)
        goals = kind.embed(buffer.trajectories(), task=task, encoder=encoder, points=points)
        return cls(name, goals, bounds if bounds is not None else kind.bounds(goals, task=task, points=points))

    def embed(self, trajectories, *, task, encoder, points: int = 8) -> np.ndarray:
        """Goals of other trajectories (demonstrations, say) in this space."""
        return embed(self.name, trajectories, task=task, encoder=encoder, points=points)

    @property
    def dim(self) -> int:
        return self.goals.shape[1]

    def entry_of(self, rows) -> np.ndarray:
        """The buffer entries of goal ``rows``."""
        rows = np.asarray(rows, dtype=np.int64)
        return rows if self.entries is None else self.entries[rows]

    def nearest_rows(self, query) -> np.ndarray:
        """``(m,)``: the goal row nearest each row of ``query`` (Euclidean)."""
        query = np.asarray(query, dtype=np.float64)
        if self._buffer is not None:
            return self._buffer.nearest(query, k=1)[1][:, 0]
        if self._tree is None:
            self._tree = cKDTree(self.goals)
        return np.asarray(self._tree.query(query, k=1)[1], dtype=np.int64).reshape(len(query))

    def nearest(self, query) -> np.ndarray:
        """``(m,)``: the buffer entry whose goal is nearest each row of ``query`` (Euclidean)."""
        return self.entry_of(self.nearest_rows(query))
