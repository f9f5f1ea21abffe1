"""The goal-searching process (paper section 3.3.2): from goals to stored policies.

Given goals, GSP returns the buffer entries whose goals are nearest, and so
the controllers to run (:func:`nearest_policies`). It is the last step of
both variants of the paper (the book, chapters 3 and 4):

- **(b) CEM, then nearest.** The cross-entropy method finds
  ``g* = argmin_g Dist_phi(c, g)`` in the continuous goal space; GSP then
  takes the entry of ``Z`` whose goal is nearest ``g*``.
- **(a) Enumeration.** ``argmin_i Dist_phi(c, g_i)`` over the goals ``g_i``
  stored in ``Z`` (:func:`enumerate_policies`), for any scoring function.
"""

from __future__ import annotations

import numpy as np

from goalmap.core.checks import check_positive_int
from goalmap.method.buffer import Buffer


def _check_buffer(buffer) -> Buffer:
    if not isinstance(buffer, Buffer):
        raise TypeError(f"buffer must be a goalmap Buffer, got {type(buffer).__name__}")
    if len(buffer) == 0:
        raise ValueError("buffer is empty: there is no policy to return")
    return buffer


def nearest_policies(buffer: Buffer, goals):
    """The stored controllers whose goals are nearest ``goals`` (``(m, goal_dim)``).

    Returns ``(params, idx)``: ``params`` ``(m, param_dim)`` of the entries
    ``idx`` ``(m,)`` of ``buffer`` (``buffer.nearest(goals, k=1)``).
    """
    _check_buffer(buffer)
    goals = np.asarray(goals, dtype=np.float64)
    if goals.ndim != 2 or goals.shape[1] != buffer.goal_dim:
        raise ValueError(
            f"goals must have shape (m, {buffer.goal_dim}) (one goal per row; reshape a single goal "
            f"with goals[None]), got {goals.shape}"
        )
    _, idx = buffer.nearest(goals, k=1)
    idx = idx[:, 0]
    return buffer.params[idx].copy(), idx


def _to_numpy(x) -> np.ndarray:
    if hasattr(x, "detach"):  # a torch tensor
        x = x.detach().cpu().numpy()
    return np.asarray(x, dtype=np.float64)


def enumerate_policies(buffer: Buffer, score_fn, *, chunk_size: int | None = None, return_scores: bool = False):
    """GSP by enumeration: the buffer entries that minimise ``score_fn`` over the stored goals.

    ``score_fn`` maps buffer goals ``(n, goal_dim)`` to scores, lower is
    better: ``(n,)`` for one query (e.g. ``Dist_phi(c, g_i)`` for one
    instruction ``c``) or ``(m, n)`` for ``m`` queries at once. It may return
    a NumPy array or a torch tensor. ``chunk_size`` calls it on slices of at
    most that many goals (to bound memory on a large buffer); the result is
    the same.

    Returns ``(params, idx)``, ``params`` ``(m, param_dim)`` and ``idx``
    ``(m,)`` (``m = 1`` for a one-query ``score_fn``): per query, the entry of
    lowest score (the first one on ties). With ``return_scores``, also
    the ``(m,)`` lowest scores.
    """
    _check_buffer(buffer)
    if not callable(score_fn):
        raise TypeError(f"score_fn must be callable, got {type(score_fn).__name__}")
    if chunk_size is not None:
        check_positive_int(chunk_size, "chunk_size")
    goals, n = buffer.goals, len(buffer)
    step = n if chunk_size is None else int(chunk_size)
    best_score, best_idx, shape = None, None, None
    for start in range(0, n, step):
        part = _to_numpy(score_fn(goals[start: start + step].copy()))  # a writable copy (torch-friendly)
        size = min(step, n - start)
        if part.ndim == 1:
            part = part[None]
        if part.ndim != 2 or part.shape[1] != size or (shape is not None and part.shape[0] != shape):
            raise ValueError(
                f"score_fn must map ({size}, {buffer.goal_dim}) goals to scores of shape ({size},) or (m, {size}), "
                f"the same m for every call; got {part.shape}"
            )
        if not np.all(np.isfinite(part)):
            raise ValueError("score_fn returned non-finite scores")
        shape = part.shape[0]
        j = np.argmin(part, axis=1)
        s = part[np.arange(shape), j]
        if best_score is None:
            best_score, best_idx = s, j + start
        else:
            better = s < best_score  # strict: the earlier entry wins ties
            best_score = np.where(better, s, best_score)
            best_idx = np.where(better, j + start, best_idx)
    params = buffer.params[best_idx].copy()
    return (params, best_idx, best_score) if return_scores else (params, best_idx)
