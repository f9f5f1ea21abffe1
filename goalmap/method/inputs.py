"""What the method's learners check and read of their inputs: a buffer of the task's sizes, demonstrations of
its instructions (their observations and instruction indices only, never their actions), and where those
demonstrations start and end."""

from __future__ import annotations

import numpy as np

from goalmap.core.trajectories import Trajectories
from goalmap.method.buffer import Buffer


def check_buffer(task, buffer) -> Buffer:
    """``buffer``, checked to be a :class:`Buffer` of at least 2 entries of ``task``'s sizes."""
    if not isinstance(buffer, Buffer):
        raise TypeError(f"buffer must be a goalmap Buffer, got {type(buffer).__name__}")
    if len(buffer) < 2:
        raise ValueError(f"buffer must hold at least 2 entries to fit the follower, got {len(buffer)}"
                         + (" (it is empty)" if len(buffer) == 0 else ""))
    if buffer.goal_dim != task.goal_dim:
        raise ValueError(f"buffer goals are {buffer.goal_dim}-D but task {task.name!r} has {task.goal_dim}-D goals")
    if buffer.param_dim != task.param_dim:
        raise ValueError(f"buffer params are {buffer.param_dim}-D but task {task.name!r} controllers have "
                         f"{task.param_dim} parameters")
    if buffer.max_steps != task.max_steps:
        raise ValueError(f"buffer trajectories have {buffer.max_steps} steps, task {task.name!r} has "
                         f"{task.max_steps}")
    return buffer

def demo_trajectories(task, demos):
    """The demonstrations' observation trajectories and instruction indices (never their actions)."""
    try:
        obs, lengths, idx = demos.obs, demos.lengths, demos.instruction_indices
    except AttributeError as exc:
        raise TypeError("demos must have .obs, .lengths and .instruction_indices (a goalmap Demos)") from exc
    if idx is None:
        raise ValueError("demos.instruction_indices is missing: which instruction does each demo follow?")
    obs, lengths, idx = np.asarray(obs), np.asarray(lengths), np.asarray(idx)
    if obs.ndim != 3 or obs.shape[1:] != (task.max_steps + 1, 2):
        raise ValueError(f"demos.obs must have shape (n, {task.max_steps + 1}, 2), got {obs.shape}")
    if lengths.shape != (len(obs),) or idx.shape != (len(obs),):
        raise ValueError(f"demos.lengths and demos.instruction_indices must have shape ({len(obs)},)")
    if not np.issubdtype(idx.dtype, np.integer):
        raise TypeError(f"demos.instruction_indices must be integers, got dtype {idx.dtype}")
    if len(idx) and (idx.min() < 0 or idx.max() >= task.n_instructions):
        raise ValueError(f"demos.instruction_indices must lie in [0, {task.n_instructions}), got "
                         f"{np.unique(idx).tolist()}")
    own = getattr(demos, "codes", None) is not None  # demos with codes of their own need not cover them all
    missing = [] if own else np.setdiff1d(np.arange(task.n_instructions), idx)
    if len(missing):
        raise ValueError(f"too few demos: instructions {missing.tolist()} of task {task.name!r} have no "
                         f"demonstration (need at least one per instruction)")
    if not np.all(np.isfinite(obs)):
        raise ValueError("demos.obs must be finite")
    return Trajectories(obs, lengths), idx


def demo_places(demo_tr, idx, n_instructions: int) -> dict:
    """Where the demonstrations start and end: ``{"demo_start": [x, y], "demo_ends": [[x, y] or None, ...]}``,
    the mean first observation of all of them and, per instruction, the mean last observation of its own
    (``None`` for an instruction with none). What a relation such as "the rightmost target" is read against
    (:func:`goalmap.language.relations.ground`): the follower's own data, not the arena's coordinates."""
    obs, lengths = np.asarray(demo_tr.obs, dtype=np.float64), np.asarray(demo_tr.lengths)
    last = obs[np.arange(len(obs)), lengths]
    idx = np.asarray(idx)
    ends = [last[idx == k].mean(axis=0).round(6).tolist() if np.any(idx == k) else None for k in range(n_instructions)]
    return {"demo_start": obs[:, 0].mean(axis=0).round(6).tolist(), "demo_ends": ends}


def check_warm_start(warm, cls, config, buffer) -> None:
    """Refuse a warm start that is not a fitted ``cls``, could carry data ``buffer`` does not hold, or has
    another ``config``."""
    if not isinstance(warm, cls) or not warm.fitted:
        raise TypeError("warm_start must be a fitted InstructionFollower or None")
    if warm.config != config:
        raise ValueError("warm_start must have the same FollowerConfig as this follower")
    n = len(warm.buffer)
    if n > len(buffer) or not (np.array_equal(warm.buffer.params, buffer.params[:n])
                               and np.array_equal(warm.buffer.obs, buffer.obs[:n])):
        raise ValueError("warm_start must be fitted on a prefix of this buffer (a smaller budget of the same "
                         "exploration): anything else could leak data this fit has not seen")
