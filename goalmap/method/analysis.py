"""Where a follower's score comes from: what the buffer could give, and what other choices would pick.

The book's chapter 4 compares the follower's choice of policy with
references computed here: the best entry of the buffer for every
instruction by the task's own metric (:func:`buffer_scores`, a ceiling of
any search over that buffer), and the entries that simpler rules would pick
(:func:`reference_picks`).
"""

from __future__ import annotations

import numpy as np

from goalmap.core.timing import phase
from goalmap.method.buffer import Buffer
from goalmap.method.goal_spaces import point_features
from goalmap.method.inputs import demo_trajectories
from goalmap.method.keypoints import keypoint_distances

SHAPE_POINTS = 16
"""Points per trajectory of the \"nearest in shape\" rule of :func:`reference_picks`."""


@phase("oracle")
def buffer_scores(task, buffer: Buffer) -> np.ndarray:
    """``(n_instructions, len(buffer))``: the metric of every buffer entry for every instruction.

    Its row minimum is the best any policy of the buffer can do for that
    instruction, the ceiling of every goal search over this buffer.
    """
    tr = buffer.trajectories()
    return np.stack([task.score(tr, np.full(len(tr), k)) for k in range(task.n_instructions)])


def embedding_distances(follower, task, demos) -> np.ndarray:
    """``(n_instructions, len(buffer))``: the median over each instruction's demos of Eq. (2).

    ``||f(tau_c) - f(tau_g)||`` for every buffer entry: what ``Dist_phi(c, g)``
    regresses, per instruction (the L1 loss of Eq. 3 fits the median).
    """
    demo_tr, idx = demo_trajectories(task, demos)
    pair = getattr(follower.encoder, "pair_distances", None)  # an encoder with its own comparison
    if pair is not None:
        d = pair(demo_tr, follower.buffer.trajectories())
        return np.stack([np.median(d[idx == k], axis=0) for k in range(task.n_instructions)])
    hd = follower.encoder.encode(demo_tr)
    hb = follower.encoder.encode(follower.buffer.trajectories())
    out = np.empty((task.n_instructions, len(hb)))
    for k in range(task.n_instructions):
        out[k] = np.median(np.linalg.norm(hd[idx == k][:, None, :] - hb[None], axis=-1), axis=0)
    return out


def reference_picks(follower, task, demos) -> dict:
    """The buffer entry (index, per instruction) that each simpler rule picks for ``task``'s instructions.

    - ``"exact Eq. (2)"``: the entry of least median latent distance to the
      instruction's demonstrations (:func:`embedding_distances`), no ``Dist_phi``;
    - ``"nearest to the demos' goal"``: the entry whose goal is nearest the
      median goal of the instruction's demonstrations;
    - ``"nearest to (w, t)"`` (trajectory tasks): the entry whose goal
      ``(o_mid, o_T)`` is nearest (waypoint, target);
    - ``"nearest in shape"`` (trajectory tasks): the entry whose :data:`SHAPE_POINTS` points,
      equally spaced in time, are nearest (Euclidean) the mean of the demonstrations' points: the
      trajectory most like the demonstrations, whatever its score;
    - ``"key points"`` (trajectory tasks): the entry of least median key-point distance to the
      instruction's demonstrations (:func:`goalmap.method.keypoints.keypoint_distances`: pass near the
      demonstration's via point, then end near its end), no ``Dist_phi``;
    - ``"best in the buffer"``: the entry of least metric (an oracle).
    """
    n, buffer = task.n_instructions, follower.buffer
    picks = {"exact Eq. (2)": embedding_distances(follower, task, demos).argmin(axis=1)}
    demo_goals = task.goals(demos)
    median_goal = np.stack([np.median(demo_goals[demos.instruction_indices == k], axis=0) for k in range(n)])
    picks["nearest to the demos' goal"] = buffer.nearest(median_goal)[1][:, 0]
    way, tgt = task.instruction_points(np.arange(n))
    if not np.isnan(way).any():
        picks["nearest to (w, t)"] = buffer.nearest(np.concatenate([way, tgt], axis=1))[1][:, 0]
        picks["nearest in shape"] = nearest_in_shape(task, buffer, demos)
        picks["key points"] = _median_argmin(keypoint_distances(demos, buffer.trajectories()),
                                             np.asarray(demos.instruction_indices), n)
    picks["best in the buffer"] = buffer_scores(task, buffer).argmin(axis=1)
    return picks


def _median_argmin(d: np.ndarray, idx: np.ndarray, n: int) -> np.ndarray:
    """Per instruction, the column of ``d`` (demos x entries) of least median over its demonstrations' rows."""
    return np.array([np.median(d[idx == k], axis=0).argmin() for k in range(n)], dtype=np.int64)


def reference_scores(follower, task, demos) -> dict:
    """``{rule: (n_instructions,) scores}`` of :func:`reference_picks`, by the task's metric."""
    scores = buffer_scores(task, follower.buffer)
    rows = np.arange(task.n_instructions)
    return {rule: scores[rows, idx] for rule, idx in reference_picks(follower, task, demos).items()}


def nearest_in_shape(task, buffer: Buffer, demos, points: int = SHAPE_POINTS) -> np.ndarray:
    """``(n_instructions,)``: per instruction, the buffer entry most like its demonstrations in shape.

    Each trajectory is summarised by ``points`` observations equally spaced in
    time (:func:`goalmap.method.goal_spaces.point_features`); the pick is the entry
    nearest the mean summary of the instruction's demonstrations. Set against
    the oracle it shows whether a buffer holds policies that both resemble the
    demonstrations and succeed.
    """
    fb = point_features(buffer.trajectories(), points)
    fd = point_features(demos.trajectories() if hasattr(demos, "trajectories") else demos, points)
    idx = np.asarray(demos.instruction_indices)
    means = np.stack([fd[idx == k].mean(axis=0) for k in range(task.n_instructions)])
    return np.array([np.linalg.norm(fb - m, axis=1).argmin() for m in means], dtype=np.int64)
