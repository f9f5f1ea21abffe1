"""The trajectory tasks' 4-D goal space read from the trajectory itself (paper section 4.1.4; the rules are ours).

The paper's trajectory goal is "a 4-dimensional continuous space ... the
former two dimensions represent the coordinate of an intermediate point
while the latter two indicate the target point"; which intermediate point,
it does not say. Two readings are here, both ours:

- :func:`intermediate_points`, **the two-leg rule**: the point ``v`` of a
  path for which the two straight legs ``o_0 -> v -> o_T`` fit the whole path
  best (least squares: every step up to ``v`` measured from the first leg,
  every step from ``v`` on from the second). A demonstration that turns at a
  corner or bends through a via point has its ``v`` there; its goal is
  ``(v, o_T)`` (:func:`via_goals`). It never reads a waypoint, a target or
  the task's metric.
- :func:`relabel`, **hindsight relabelling of the buffer**: a stored
  controller whose path passed ``o_t`` and later ``o_t'`` has reached the goal
  ``(o_t, o_t')`` for every ``t <= t'`` (as hindsight experience replay
  relabels goals, Andrychowicz et al., 2017). GSP then returns the entry with
  the nearest relabelled goal, not only the nearest end.

:func:`near_goals` draws goals around the demonstrations' goals, so that
``Dist_phi`` is trained where its minimum lies as well as at the buffer's
goals.
"""

from __future__ import annotations

import numpy as np

__all__ = ["intermediate_points", "near_goals", "relabel", "relabelled_count", "training_goals", "via_goals"]


def _segment_sq(p, a, b):
    """Squared distance from points ``p`` ``(..., 2)`` to the segments ``a -> b`` (broadcast)."""
    ab = b - a
    denom = np.maximum(np.sum(ab * ab, axis=-1), 1e-18)
    s = np.clip(np.sum((p - a) * ab, axis=-1) / denom, 0.0, 1.0)
    d = p - (a + s[..., None] * ab)
    return np.sum(d * d, axis=-1)


def intermediate_points(trajectories, *, chunk: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """The two-leg rule (module docstring): ``(v (n, 2), k (n,))``, the point and the step of each path.

    For each path ``o_0..o_L`` and each step ``k`` in ``1..L-1``, the cost is
    ``sum_{t<=k} d(o_t, [o_0, o_k])^2 + sum_{t>=k} d(o_t, [o_k, o_L])^2``;
    ``k`` is the step of least cost (the first on ties). A path of fewer than
    two steps has ``k = L`` (its end).
    """
    obs = np.asarray(trajectories.obs, dtype=np.float64)
    lengths = np.asarray(trajectories.lengths, dtype=np.int64)
    n, T1 = obs.shape[0], obs.shape[1]
    ks = np.zeros(n, dtype=np.int64)
    t = np.arange(T1)
    for start in range(0, n, chunk):
        o, L = obs[start: start + chunk], lengths[start: start + chunk]
        m = len(o)
        first, last = o[:, 0], o[np.arange(m), L]  # (m, 2)
        v = o  # candidate k: (m, K = T1, 2)
        p = o[:, None, :, :]  # (m, 1, T1, 2)
        d_first = _segment_sq(p, first[:, None, None, :], v[:, :, None, :])  # (m, K, T1)
        d_second = _segment_sq(p, v[:, :, None, :], last[:, None, None, :])
        valid = t[None, None, :] <= L[:, None, None]
        before = (t[None, None, :] <= t[None, :, None]) & valid
        after = (t[None, None, :] >= t[None, :, None]) & valid
        cost = np.where(before, d_first, 0.0).sum(-1) + np.where(after, d_second, 0.0).sum(-1)  # (m, K)
        allowed = (t[None, :] >= 1) & (t[None, :] <= L[:, None] - 1)
        cost = np.where(allowed, cost, np.inf)
        k = np.argmin(cost, axis=1)
        ks[start: start + m] = np.where(L >= 2, k, L)
    return obs[np.arange(n), ks].copy(), ks


def via_goals(trajectories) -> np.ndarray:
    """``(n, 4)``: ``(v, o_T)`` of each path, ``v`` by the two-leg rule (:func:`intermediate_points`)."""
    v, _ = intermediate_points(trajectories)
    final = np.asarray(trajectories.obs, dtype=np.float64)[np.arange(len(v)), np.asarray(trajectories.lengths)]
    return np.concatenate([v, final], axis=1)


def _pairs(length: int, stride: int) -> tuple[np.ndarray, np.ndarray]:
    steps = np.unique(np.r_[np.arange(0, length + 1, stride), length])
    i, j = np.triu_indices(len(steps))
    return steps[i], steps[j]


def relabelled_count(lengths, stride: int = 1) -> int:
    """How many goals :func:`relabel` gives for paths of ``lengths`` at ``stride``."""
    total = 0
    for L, c in zip(*np.unique(np.asarray(lengths), return_counts=True)):
        m = len(np.unique(np.r_[np.arange(0, int(L) + 1, stride), int(L)]))
        total += int(c) * m * (m + 1) // 2
    return total


def relabel(trajectories, *, stride: int = 1, dtype=np.float32) -> tuple[np.ndarray, np.ndarray]:
    """Hindsight relabelling (module docstring): ``(goals (m, 4), entries (m,))``.

    Row ``r`` is the goal ``(o_t, o_t')``, ``t <= t'``, reached by path
    ``entries[r]``; ``t`` and ``t'`` run over the steps ``0, stride, 2 stride,
    ...`` and the last step of each path. Rows come path by path, in order.
    """
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValueError(f"stride must be a positive integer, got {stride!r}")
    obs = np.asarray(trajectories.obs)
    lengths = np.asarray(trajectories.lengths, dtype=np.int64)
    goals = np.empty((relabelled_count(lengths, stride), 2 * obs.shape[-1]), dtype=dtype)
    entries = np.empty(len(goals), dtype=np.int64)
    row = 0
    for L in np.unique(lengths):  # paths of one length share their pairs of steps
        rows = np.flatnonzero(lengths == L)
        ti, tj = _pairs(int(L), stride)
        o = obs[rows]
        block = np.concatenate([o[:, ti], o[:, tj]], axis=-1).reshape(-1, goals.shape[1])
        goals[row: row + len(block)] = block
        entries[row: row + len(block)] = np.repeat(rows, len(ti))
        row += len(block)
    order = np.argsort(entries, kind="stable")  # path by path
    return goals[order], entries[order]


def near_goals(centres, n: int, sigma, rng) -> np.ndarray:
    """``(n, d)`` goals drawn around ``centres`` ``(k, d)``: a centre at random, plus Gaussian noise of
    standard deviation ``sigma`` (a scalar or ``(d,)``)."""
    centres = np.asarray(centres, dtype=np.float64)
    pick = rng.integers(len(centres), size=n)
    return centres[pick] + rng.normal(0.0, 1.0, size=(n, centres.shape[1])) * np.asarray(sigma, dtype=np.float64)


def training_goals(pool, demo_goals, config, half_width: float, seed: int) -> np.ndarray:
    """``Dist_phi``'s training goals in the ``"via"`` space (ours): a seeded sample of ``pool`` (the buffer's
    relabelled goals) and, for ``config.near_demos`` (a :class:`~goalmap.method.follower_config.FollowerConfig`),
    Gaussian draws around ``demo_goals`` of standard deviation ``config.near_sigma * half_width``
    (:func:`near_goals`); ``config.distance_goals`` in all."""
    rng = np.random.default_rng([seed, 0x4D])
    n_near = int(round(config.near_demos * config.distance_goals))
    n_pool = config.distance_goals - n_near
    rows = np.sort(rng.choice(len(pool), n_pool, replace=False)) if len(pool) > n_pool else np.arange(len(pool))
    parts = [np.asarray(pool[rows], dtype=np.float64)]
    if n_near:
        parts.append(near_goals(demo_goals, n_near, config.near_sigma * half_width, rng))
    return np.concatenate(parts)


def _register_encoder():
    from goalmap.method.encoders import GoalEncoder, check_trajectories, register_encoder

    @register_encoder
    class ViaPointEncoder(GoalEncoder):
        """``f_via(tau) = (v, o_T)``: the two-leg rule's intermediate point and the final observation (ours:
        the rule; the 4-D space is the paper's, section 4.1.4). Nothing to learn."""

        name = "via-point"
        Config = None

        @property
        def latent_dim(self) -> int:
            """Size of ``h``: twice the observation size."""
            return 2 * self.obs_dim

        def encode(self, trajectories) -> np.ndarray:
            """``(n, 2 obs_dim)`` float64 ``(v, o_T)`` (:func:`via_goals`)."""
            tr = check_trajectories(trajectories)
            if tr.obs.shape[2] != self.obs_dim:
                raise ValueError(f"trajectories must have obs_dim {self.obs_dim}, got {tr.obs.shape[2]}")
            return via_goals(tr)

    return ViaPointEncoder


ViaPointEncoder = _register_encoder()
