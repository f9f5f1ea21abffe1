"""Key points: a trajectory comparison told which parts of a demonstration matter (ours).

The paper's goal space for a trajectory task is 4-D: "an intermediate point"
and "the target point" (section 4.1.4). Comparing whole trajectories (the
autoencoder's latent, or points equally spaced in time) asks a buffer entry
to *look like* the demonstrations all along; the scripted demonstrations run
straight legs with a sharp turn, which the buffer's smooth controllers rarely
draw, while entries that do pass both points take other paths (the book,
chapter 4). This encoder reads a demonstration as the paper's two points
instead and asks only that a trajectory pass near the first, then end near
the second:

- the **via point** of a trajectory is the observation farthest from the
  chord ``o_0 -> o_T`` (where the path turns most away from going straight to
  its end); the **end** is ``o_T``; ``f(tau) = (via, end)``, 4-D;
- the distance from a demonstration ``tau_c`` to a trajectory ``tau_g`` is
  the task family's own rule with the demonstration's key points in place of
  the instruction's: ``d1 = min_t ||o^g_t - via(tau_c)||``, at ``t*``, and
  ``d2 = min_{t >= t*} ||o^g_t - o^c_T||``, ``sqrt(d1^2 + d2^2)``
  (:func:`goalmap.core.metrics.traj_score`).

That distance is what ``Dist_phi`` regresses (:meth:`KeyPointEncoder.pair_distances`)
in place of Eq. (2). This is task knowledge, named as such: the follower is
told that a trajectory instruction means "by a point, then to a point", not
which point. It is a variant of the method (``ours-keypoints``), measured
against the paper's reading in the book's chapter 4.
"""

from __future__ import annotations

import numpy as np

from goalmap.core.metrics import final_obs, traj_score
from goalmap.method.encoders import GoalEncoder, check_trajectories, register_encoder

__all__ = ["KeyPointEncoder", "key_points", "keypoint_distances"]


def key_points(trajectories) -> np.ndarray:
    """``(n, 2 * obs_dim)``: ``(via point, end)`` of every trajectory (see the module docstring)."""
    tr = check_trajectories(trajectories)
    obs, lengths = tr.obs.astype(np.float64), np.asarray(tr.lengths)
    n, steps, _ = obs.shape
    start, end = obs[:, 0], final_obs(obs, lengths)
    chord = end - start
    length2 = np.maximum((chord**2).sum(axis=1), 1e-12)
    u = np.clip(((obs - start[:, None]) * chord[:, None]).sum(axis=-1) / length2[:, None], 0.0, 1.0)
    off = np.linalg.norm(obs - (start[:, None] + u[..., None] * chord[:, None]), axis=-1)  # distance to the chord
    off[np.arange(steps)[None, :] > lengths[:, None]] = -1.0  # padding is never a via point
    via = obs[np.arange(n), off.argmax(axis=1)]
    return np.concatenate([via, end], axis=1)


def keypoint_distances(demos, trajectories, chunk: int = 8) -> np.ndarray:
    """``(n_demos, n)``: the key-point distance from each demonstration to each trajectory."""
    kp = key_points(demos)
    tr = check_trajectories(trajectories)
    obs, lengths = tr.obs, np.asarray(tr.lengths)
    d = kp.shape[1] // 2
    out = np.empty((len(kp), len(obs)))
    for i in range(len(kp)):  # one demonstration against every trajectory, batched over trajectories
        out[i] = traj_score(obs, lengths, np.broadcast_to(kp[i, :d], (len(obs), d)),
                            np.broadcast_to(kp[i, d:], (len(obs), d)))
    return out


@register_encoder
class KeyPointEncoder(GoalEncoder):
    """``f(tau) = (via point, end)``, compared by :func:`keypoint_distances` (ours; see the module docstring).

    Nothing to learn, as :class:`~goalmap.method.encoders.GoalEncoder` (whose ``fit``, ``state`` and
    ``from_state`` it keeps); only the representation and the comparison differ.
    """

    name = "key-points"
    compares_pairs = True  # Dist_phi regresses its own pair distances (pair_distances)

    @property
    def latent_dim(self) -> int:
        """Size of ``h`` (derived): two points."""
        return 2 * self.obs_dim

    def encode(self, trajectories) -> np.ndarray:
        """``(n, 2 * obs_dim)`` float64: :func:`key_points`."""
        tr = check_trajectories(trajectories)
        if tr.obs.shape[2] != self.obs_dim:
            raise ValueError(f"trajectories must have obs_dim {self.obs_dim}, got {tr.obs.shape[2]}")
        return key_points(tr)

    def pair_distances(self, demos, trajectories) -> np.ndarray:
        """What ``Dist_phi`` regresses for (demonstration, buffer entry) pairs: :func:`keypoint_distances`."""
        return keypoint_distances(demos, trajectories)
