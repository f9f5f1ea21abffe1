"""The paper's metrics (section 4.1.1), batched over trajectories.

Goal task: the distance between the last observation and the instructed
target, ``||o_T - target||_2``.

Trajectory task: with ``t* = argmin_t ||o_t - waypoint||`` and ``d1`` that
minimum, ``d2 = min_{t >= t*} ||o_t - target||``; the score is
``sqrt(d1^2 + d2^2)``.

Lower is better; an instruction is followed when the score is at most the
task's success threshold ``eps`` (ours: 0.1 for MassPoint, 0.02 for Reacher).
"""

from __future__ import annotations

import numpy as np


def _valid(obs: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """``(n, T + 1)`` mask of the steps ``0..lengths[i]`` of each row."""
    return np.arange(obs.shape[1])[None, :] <= np.asarray(lengths)[:, None]


def final_obs(obs: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """``o_T`` of every row: ``obs[i, lengths[i]]``."""
    return obs[np.arange(len(obs)), np.asarray(lengths)]


def goal_score(obs, lengths, targets) -> np.ndarray:
    """``||o_T - target||_2`` per row; ``targets`` is ``(n, 2)``, one per row."""
    return np.linalg.norm(final_obs(obs, lengths).astype(np.float64) - targets, axis=-1)


def traj_terms(obs, lengths, waypoints, targets):
    """``(d1, d2, t_star)`` per row; ``waypoints`` and ``targets`` are ``(n, 2)``."""
    obs = np.asarray(obs, dtype=np.float64)
    valid = _valid(obs, lengths)
    dw = np.linalg.norm(obs - waypoints[:, None, :], axis=-1)
    dw = np.where(valid, dw, np.inf)
    t_star = np.argmin(dw, axis=1)
    d1 = dw[np.arange(len(obs)), t_star]
    dt = np.linalg.norm(obs - targets[:, None, :], axis=-1)
    after = valid & (np.arange(obs.shape[1])[None, :] >= t_star[:, None])
    d2 = np.where(after, dt, np.inf).min(axis=1)
    return d1, d2, t_star


def traj_score(obs, lengths, waypoints, targets) -> np.ndarray:
    """``sqrt(d1^2 + d2^2)`` per row (trajectory task)."""
    d1, d2, _ = traj_terms(obs, lengths, waypoints, targets)
    return np.sqrt(d1**2 + d2**2)
