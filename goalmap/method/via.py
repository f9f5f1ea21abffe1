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

- :func:`meeting_points`, **the meeting rule**: the demonstrations of
  several instructions that go through one via point share their first leg
  and part there (a person shows "through A, then to X" for several X). The
  instructions whose demonstrations share their paths' first part are
  grouped; a demonstration's ``v`` is the point of its path that the other
  instructions' paths of its group pass nearest, counting a point farther
  from the start as nearer by :data:`MEET_KAPPA` of that distance (the shared
  start does not count as a meeting). It reads the demonstrations'
  instructions (which rows show the same one), never a waypoint.

:func:`near_goals` draws goals around the demonstrations' goals, so that
``Dist_phi`` is trained where its minimum lies as well as at the buffer's
goals.
"""

from __future__ import annotations

import numpy as np

__all__ = ["intermediate_points", "meeting_goals", "meeting_points", "near_goals", "relabel", "relabelled_count",
           "training_goals", "via_goals", "waypoint_distances"]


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
    return _with_ends(intermediate_points(trajectories)[0], trajectories)


def _with_ends(v, trajectories) -> np.ndarray:
    """``(n, 4)``: each path's ``v`` beside its final observation ``o_T``."""
    final = np.asarray(trajectories.obs, dtype=np.float64)[np.arange(len(v)), np.asarray(trajectories.lengths)]
    return np.concatenate([v, final], axis=1)


#: The meeting rule's discount of a point's distance from the start (:func:`meeting_points`; chosen on the
#: selection seed 5's human-like demonstrations of both arenas, by the distance of ``v`` to the waypoint).
MEET_KAPPA = 0.2
#: Two instructions are grouped when their paths stay within this fraction of the arena's half-width of each
#: other over more than :data:`MEET_SHARED` of their length (medians over their demonstrations' pairs).
MEET_NEAR = 0.05
MEET_SHARED = 0.3


def _dense(path: np.ndarray, sub: int) -> np.ndarray:
    """``path`` ``(L + 1, 2)`` with ``sub - 1`` points put between each two of its steps."""
    f = np.arange(sub) / sub
    seg = path[1:] - path[:-1]
    return np.concatenate([(path[:-1, None] + f[None, :, None] * seg[:, None]).reshape(-1, path.shape[1]), path[-1:]])


def _to_path(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance from each of ``points`` ``(m, 2)`` to the polyline ``path``."""
    if len(path) == 1:
        return np.linalg.norm(points - path[0], axis=1)
    return np.sqrt(_segment_sq(points[:, None], path[None, :-1], path[None, 1:]).min(axis=1))


def _groups(paths, index, by, near) -> list:
    """The instructions whose paths share their first part (:data:`MEET_SHARED` of it within ``near``)."""
    arc = [np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))] for p in paths]

    def shared(a, b):  # the share of path a, from its start, that stays within near of path b
        far = np.flatnonzero(_to_path(paths[a], paths[b]) > near)
        k = far[0] - 1 if len(far) else len(paths[a]) - 1
        return arc[a][max(k, 0)] / max(arc[a][-1], 1e-12)

    parent = {i: i for i in index}

    def root(x):
        while parent[x] != x:
            x = parent[x]
        return x

    for n, i in enumerate(index):
        for j in index[n + 1:]:
            if (np.median([shared(a, b) for a in by[i] for b in by[j]]) > MEET_SHARED
                    and np.median([shared(b, a) for a in by[i] for b in by[j]]) > MEET_SHARED):
                parent[root(i)] = root(j)
    groups: dict = {}
    for i in index:
        groups.setdefault(root(i), []).append(i)
    return list(groups.values())


def meeting_points(trajectories, instruction_indices, half_width: float, *, kappa: float = MEET_KAPPA,
                   points: int = 96) -> np.ndarray:
    """The meeting rule (module docstring): ``(n, 2)``, the ``v`` of each demonstration.

    ``instruction_indices`` ``(n,)``: the instruction each row shows; ``half_width``: the arena's (the scale
    of :data:`MEET_NEAR`). On each path, densified to about ``points`` points, ``v`` minimises
    ``mean_b d(o, path_b) - kappa |o - o_0|`` over the paths ``b`` of the other instructions of its group.
    A row whose instruction has no group (no other instruction shares its first leg) gets the two-leg rule's
    ``v`` (:func:`intermediate_points`).
    """
    obs = np.asarray(trajectories.obs, dtype=np.float64)
    lengths = np.asarray(trajectories.lengths, dtype=np.int64)
    idx = np.asarray(instruction_indices)
    if idx.shape != (len(obs),):
        raise ValueError(f"instruction_indices must have one entry per trajectory ({len(obs)}), got {idx.shape}")
    v, _ = intermediate_points(trajectories)
    paths = [_dense(obs[r, : lengths[r] + 1], max(1, -(-points // max(int(lengths[r]), 1)))) for r in range(len(obs))]
    index = sorted(set(idx.tolist()))
    by = {i: np.flatnonzero(idx == i).tolist() for i in index}
    for group in _groups(paths, index, by, MEET_NEAR * half_width):
        if len(group) < 2:
            continue
        for i in group:
            others = [paths[b] for j in group if j != i for b in by[j]]
            for a in by[i]:
                p = paths[a]
                spread = np.mean([_to_path(p, q) for q in others], axis=0)
                v[a] = p[int(np.argmin(spread - kappa * np.linalg.norm(p - p[0], axis=1)))]
    return v


def meeting_goals(trajectories, instruction_indices, half_width: float) -> np.ndarray:
    """``(n, 4)``: ``(v, o_T)`` of each demonstration, ``v`` by the meeting rule (:func:`meeting_points`)."""
    return _with_ends(meeting_points(trajectories, instruction_indices, half_width), trajectories)


def waypoint_distances(task, demos) -> dict:
    """``{rule: (n,) distances}``: how far each rule's ``v`` of ``demos`` lies from its instruction's waypoint
    on the trajectory task ``task`` (a diagnostic: the rules never read the waypoints)."""
    if task.kind != "traj":
        raise ValueError(f"task must be a trajectory task, got {task.name!r}")
    idx = np.asarray(demos.instruction_indices)
    waypoints, _ = task.instruction_points(idx)
    tr = demos.trajectories()
    found = {"two-leg": intermediate_points(tr)[0],
             "meet": meeting_points(tr, idx, task.environment.half_width)}
    return {rule: np.linalg.norm(v - waypoints, axis=1) for rule, v in found.items()}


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
