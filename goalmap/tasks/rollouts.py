"""The reference rollout: a task's controllers run one at a time in its Gymnasium environment (what the
batched rollouts of the arenas are checked against)."""

from __future__ import annotations

import numpy as np

from goalmap.core.trajectories import Trajectories, pad_after_end


def reference_rollout(task, params, *, seed=None, return_ends: bool = False):
    """:meth:`goalmap.tasks.Task.rollout_env`: a plain loop over the Gymnasium environment, one row at a time."""
    params = np.asarray(params, dtype=np.float64)
    env = task.make_env()
    n, T = len(params), task.max_steps
    obs = np.zeros((n, T + 1, 2), np.float32)
    lengths = np.zeros(n, np.int64)
    ends = np.empty(n, dtype=object)
    for i in range(n):
        w = task.policy.unpack(params[i : i + 1])
        o, _ = env.reset(seed=None if seed is None else seed + i)
        obs[i, 0] = task.position_of(o)
        for t in range(T):
            a = task.policy.forward(w, o[None], t)[0]
            o, _, term, trunc, info = env.step(a)
            obs[i, t + 1] = task.position_of(o)
            if term or trunc:
                lengths[i] = t + 1
                ends[i] = ("target" if info["touched_target"] >= 0 else
                           "wall" if info.get("hit_wall", False) else "limit")
                break
    env.close()
    pad_after_end(obs, lengths)
    return (Trajectories(obs, lengths), ends.astype(str)) if return_ends else Trajectories(obs, lengths)
