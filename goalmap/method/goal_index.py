"""Exact enumeration of ``argmin_i Dist_phi(c, g_i)`` by branch and bound (ours): :class:`GoalIndex`."""

from __future__ import annotations

import numpy as np

from goalmap.method.distance import DistanceFunction, as_2d

__all__ = ["GoalIndex"]


class GoalIndex:
    """Exact ``argmin_i Dist_phi(c, g_i)`` over a fixed set of goals, by branch and bound (ours).

    The enumeration of the paper's GSP scores every buffer goal; with a
    100,000-entry buffer that is 100,000 network evaluations per
    instruction. This index gives the same answer while scoring a few
    hundred: the goals are split into boxes (a k-d partition of
    ``leaf_size`` goals each), and for a code ``c`` interval arithmetic
    through the one hidden layer bounds ``Dist_phi(c, .)`` from below on
    each box: a unit with weights ``w`` over a box of centre ``m`` and
    half-widths ``r`` has its pre-activation within ``a + w.m +- |w|.r``,
    and the output layer takes the ReLU of the lower or upper end by the sign
    of its weight. Boxes are scored exactly in order of their bound until the
    next bound exceeds the best score found, so the result is the argmin
    over all goals (ties: the lowest index, as :func:`goalmap.method.gsp.enumerate_policies`).
    """

    def __init__(self, dist: DistanceFunction, goals, *, leaf_size: int = 256):
        goals = as_2d(goals, "goals", dist.goal_dim)
        if len(goals) == 0:
            raise ValueError("goals must hold at least one goal")
        if isinstance(leaf_size, bool) or not isinstance(leaf_size, (int, np.integer)) or leaf_size < 1:
            raise ValueError(f"leaf_size must be a positive int, got {leaf_size!r}")
        self.dist = dist
        self.n = len(goals)
        G = dist.normalise_goals(goals)
        leaves, stack = [], [np.arange(len(G))]
        while stack:  # k-d partition: split at the median of the widest side
            idx = stack.pop()
            if len(idx) <= leaf_size:
                leaves.append(np.sort(idx))
                continue
            pts = G[idx]
            o = np.argsort(pts[:, np.argmax(np.ptp(pts, axis=0))], kind="stable")
            half = len(idx) // 2
            stack += [idx[o[half:]], idx[o[:half]]]
        self.order = np.concatenate(leaves)
        sizes = np.array([len(leaf) for leaf in leaves])
        self.starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        self.ends = np.cumsum(sizes)
        lo = np.stack([G[leaf].min(axis=0) for leaf in leaves])
        hi = np.stack([G[leaf].max(axis=0) for leaf in leaves])
        _, Wg, _, w2, b2 = dist._layers()
        Wg64 = Wg.astype(np.float64)
        self._centre = ((lo + hi) / 2) @ Wg64  # (n_leaves, H)
        self._radius = ((hi - lo) / 2) @ np.abs(Wg64)
        self._feats = dist.goal_features(goals[self.order])  # W_g g, (n, H) float32, in leaf order
        self._w2p, self._w2n = np.maximum(w2, 0).astype(np.float64), np.minimum(w2, 0).astype(np.float64)

    @property
    def n_leaves(self) -> int:
        """Boxes of the partition."""
        return len(self.starts)

    def lower_bounds(self, codes) -> np.ndarray:
        """``(m, n_leaves)`` lower bounds of ``Dist_phi(c, g)`` over each box (network units)."""
        A = self.dist.code_features(codes).astype(np.float64)
        b2 = self.dist._layers()[4]
        out = np.empty((len(A), self.n_leaves))
        step = max(1, 2**21 // max(1, self._centre.size))
        for r in range(0, len(A), step):
            pre = A[r : r + step, None, :] + self._centre[None]
            out[r : r + step] = (np.maximum(pre - self._radius, 0) @ self._w2p
                                 + np.maximum(pre + self._radius, 0) @ self._w2n + b2)
        return out

    def argmin(self, codes, *, chunk: int = 2**21):
        """``(idx, dist)``: per code, the goal of least ``Dist_phi`` (its index in ``goals``) and that value.

        Boxes are visited in rounds, every code scoring its next-best box in
        one batched evaluation per round (at most ``chunk`` activations at once).
        """
        A = self.dist.code_features(codes)
        m = len(A)
        lower = self.lower_bounds(codes)
        _, _, _, w2, b2 = self.dist._layers()
        by_bound = np.argsort(lower, axis=1, kind="stable")
        sorted_bounds = np.take_along_axis(lower, by_bound, axis=1)
        best = np.full(m, np.inf)
        arg = np.full(m, -1, dtype=np.int64)
        width = int((self.ends - self.starts).max())
        offsets = np.arange(width)
        big = np.iinfo(np.int64).max
        step = max(1, chunk // (width * A.shape[1]))
        visited = 0
        for r in range(self.n_leaves):
            # float32 scores vs float64 bounds: a margin keeps the bound on the safe side
            open_ = sorted_bounds[:, r] - 1e-4 * (1.0 + np.abs(np.where(np.isfinite(best), best, 0.0))) <= best
            act = np.flatnonzero(open_)
            if len(act) == 0:
                break
            visited += len(act)
            for c in range(0, len(act), step):
                rows_c = act[c : c + step]
                leaf = by_bound[rows_c, r]
                pos = self.starts[leaf][:, None] + offsets[None]
                valid = pos < self.ends[leaf][:, None]
                pos = np.minimum(pos, self.n - 1)
                pre = A[rows_c, None, :] + self._feats[pos]
                np.maximum(pre, 0.0, out=pre)
                vals = (pre @ w2 + b2).astype(np.float64)
                vals[~valid] = np.inf
                v = vals.min(axis=1)
                goal = np.where(vals == v[:, None], self.order[pos], big).min(axis=1)  # ties: lowest index
                better = (v < best[rows_c]) | ((v == best[rows_c]) & (goal < arg[rows_c]))
                best[rows_c[better]] = v[better]
                arg[rows_c[better]] = goal[better]
        self.last_visited = visited / max(1, m)
        """Boxes scored per code in the last :meth:`argmin` (diagnostic)."""
        return arg, best * self.dist.scale
