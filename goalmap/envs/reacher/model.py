"""Reacher's physics: Gymnasium's two-link MuJoCo arm, its kinematics and a batched rollout.

The paper's MuJoCo reacher (section 4.1.1): the arm starts pointing to the
right, two torques drive its joints, it observes only its fingertip position
and has at most 15 steps. The model is Gymnasium's own ``reacher.xml``, loaded
from the installed package, with ``frame_skip = 2`` (dt = 0.02 s). The
target body of that file plays no part (five targets of our own replace it).

The environment (one arm, ``mujoco.mj_step``) and the batched rollout (a
population, ``mujoco.rollout`` over a pool of ``MjData``) share the action
map (:func:`controls`) and the forward kinematics (:func:`fingertip`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from goalmap.core.policies import MLPPolicy
from goalmap.core.trajectories import pad_after_end
from goalmap.envs.base import ACTION_SPACES

#: Initial state: both joints at 0 (arm along +x), no velocity.
START_QPOS = np.zeros(2)


def reacher_xml_path() -> str:
    """Path of ``reacher.xml`` inside the installed gymnasium package."""
    import gymnasium

    return os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", "reacher.xml")


#: MuJoCo thread pools inherited from a parent process, kept so that they are never destroyed.
_INHERITED_POOLS = []


def _after_fork_in_child() -> None:
    """A forked process has none of its parent's threads: give it its own MuJoCo rollout pool.

    ``mujoco.rollout``'s persistent pool is a module global; in a child of a
    process that used it, it refers to threads that do not exist there, and
    the first batched rollout would wait for them forever. The inherited pool
    is set aside (destroying it would wait for the same threads) and a new one
    is made on first use.
    """
    import mujoco.rollout as mjr

    if mjr.persistent_rollout is not None:
        _INHERITED_POOLS.append(mjr.persistent_rollout)
        mjr.persistent_rollout = None


os.register_at_fork(after_in_child=_after_fork_in_child)


@lru_cache(maxsize=1)
def load_model() -> mujoco.MjModel:
    """The MuJoCo model of Gymnasium's Reacher (loaded once per process)."""
    return mujoco.MjModel.from_xml_path(reacher_xml_path())


def link_lengths(model: mujoco.MjModel) -> tuple[float, float]:
    """``(l1, l2)``: joint0 to joint1, and joint1 to the fingertip, read from the model."""
    l1 = float(model.body("body1").pos[0])
    l2 = float(model.body("fingertip").pos[0])
    return l1, l2


@dataclass(frozen=True)
class ReacherConfig:
    """Constants of Reacher (ours unless said otherwise)."""

    frame_skip: int = 2
    """MuJoCo steps per environment step (Gymnasium's default; dt = 0.02 s)."""
    max_steps: int = 15
    """Step limit (paper)."""
    r_touch: float = 0.015
    """A target closer than this to the fingertip is touched and ends the episode."""
    start_noise: float = 0.0
    """Half-width of uniform noise on the start joint angles (off by default)."""
    action_space: str = "default"
    """``"default"``: torques of joint0, joint1. ``"alt"``: swapped, one negated, half gear."""

    def __post_init__(self):
        if self.action_space not in ACTION_SPACES:
            raise ValueError(f"action_space must be one of {ACTION_SPACES}, got {self.action_space!r}")
        if not self.r_touch > 0:
            raise ValueError(f"r_touch must be positive, got {self.r_touch!r}")
        for name in ("frame_skip", "max_steps"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if self.start_noise < 0:
            raise ValueError(f"start_noise must be >= 0, got {self.start_noise!r}")

    act_dim = 2


#: The new action space (ours): ctrl = ALT_MAP @ action, i.e. the two actuators
#: swapped and the first negated, at full gear (a signed permutation, so every
#: torque of the original space is still reachable). An earlier version also
#: halved the gear, which left the 15-step trajectory task out of reach of the
#: demonstrator (53% success against 97% at full gear).
ALT_MAP = np.array([[0.0, -1.0], [1.0, 0.0]])


def controls(cfg: ReacherConfig, action: np.ndarray) -> np.ndarray:
    """MuJoCo ``ctrl`` rows for ``(n, 2)`` actions clipped to [-1, 1]."""
    if cfg.action_space == "alt":
        return action @ ALT_MAP.T
    return action


def fingertip(qpos: np.ndarray, lengths: tuple[float, float]) -> np.ndarray:
    """Fingertip ``(x, y)`` for joint angles ``qpos[..., :2]`` (exact forward kinematics)."""
    l1, l2 = lengths
    q0 = qpos[..., 0]
    q01 = q0 + qpos[..., 1]
    return np.stack([l1 * np.cos(q0) + l2 * np.cos(q01), l1 * np.sin(q0) + l2 * np.sin(q01)], axis=-1)


def targets_touched(cfg: ReacherConfig, targets: np.ndarray, tip: np.ndarray):
    dist = np.linalg.norm(tip[:, None, :] - targets[None], axis=-1)
    return dist, dist.min(axis=1) <= cfg.r_touch


class ReacherPool:
    """A pool of ``MjData`` (one per thread) that steps a batch of arms together.

    Each environment step is one call of ``mujoco.rollout`` over all arms still
    running, ``frame_skip`` physics steps long, after one batched policy
    evaluation. The solver warm start of every row is reset to zero at each
    call, so that a row's result never depends on which thread ran it before.
    """

    def __init__(self, n_threads: int | None = None):
        self.model = load_model()
        n_threads = n_threads or min(os.cpu_count() or 1, 8)
        self.datas = [mujoco.MjData(self.model) for _ in range(n_threads)]
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.nstate = mujoco.mj_stateSize(self.model, self.spec)
        d = mujoco.MjData(self.model)
        self.state0 = np.zeros(self.nstate)
        mujoco.mj_getState(self.model, d, self.state0, self.spec)
        self.qpos_slice = slice(1, 1 + self.model.nq)  # FULLPHYSICS = [time, qpos, qvel, ...]
        self.lengths = link_lengths(self.model)

    def start_states(self, cfg: ReacherConfig, n: int, rng) -> np.ndarray:
        state = np.tile(self.state0, (n, 1))
        state[:, 1:3] = START_QPOS
        if cfg.start_noise > 0:
            if rng is None:
                raise ValueError("start_noise > 0 needs a random generator (pass seed=)")
            state[:, 1:3] += rng.uniform(-cfg.start_noise, cfg.start_noise, size=(n, 2))
        return state

    def step(self, cfg: ReacherConfig, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        """One environment step (``frame_skip`` physics steps) of every row of ``state``."""
        import mujoco.rollout as mjr

        ctrl = np.repeat(controls(cfg, action)[:, None, :], cfg.frame_skip, axis=1)
        out, _ = mjr.rollout(
            self.model, self.datas, state, ctrl, initial_warmstart=np.zeros((1, self.model.nv)),
            persistent_pool=True,
        )
        return out[:, -1, :]

    def rollout_open_loop(self, cfg: ReacherConfig, targets, actions: np.ndarray):
        """Roll out open-loop action sequences ``(n, max_steps, 2)``.

        Returns ``obs`` and ``lengths`` as :meth:`rollout`, plus the joint
        angles and velocities ``(n, max_steps + 1, 2)`` of each step.
        """
        n, T = len(actions), cfg.max_steps
        state = self.start_states(cfg, n, None)
        qs = np.zeros((n, T + 1, 4))
        qs[:, 0, :2] = state[:, 1:3]
        obs = np.empty((n, T + 1, 2), dtype=np.float32)
        obs[:, 0] = fingertip(state[:, self.qpos_slice], self.lengths)
        lengths = np.full(n, T, dtype=np.int64)
        alive = np.ones(n, dtype=bool)
        nq = self.model.nq
        for t in range(T):
            state = self.step(cfg, state, np.clip(actions[:, t], -1.0, 1.0))
            qs[:, t + 1, :2] = state[:, 1:3]
            qs[:, t + 1, 2:] = state[:, 1 + nq : 3 + nq]
            tip = fingertip(state[:, self.qpos_slice], self.lengths)
            obs[:, t + 1] = tip
            _, touched = targets_touched(cfg, targets, tip)
            ended = alive & touched
            lengths[ended] = t + 1
            alive &= ~ended
        pad_after_end(obs, lengths)
        return obs, lengths, qs

    def rollout(self, cfg: ReacherConfig, targets, policy: MLPPolicy, params, rng=None):
        """Roll out a population; same outputs as ``masspoint.rollout``."""
        w = policy.unpack(params)
        n, T = len(params), cfg.max_steps
        state = self.start_states(cfg, n, rng)
        obs = np.empty((n, T + 1, 2), dtype=np.float32)
        obs[:, 0] = fingertip(state[:, self.qpos_slice], self.lengths)
        lengths = np.full(n, T, dtype=np.int64)
        rows = np.arange(n)
        for t in range(T):
            o = obs[rows, t]
            a = np.clip(policy.forward(w, o, t), -1.0, 1.0)
            state = self.step(cfg, state, a)
            tip = fingertip(state[:, self.qpos_slice], self.lengths)
            obs[rows, t + 1] = tip
            _, ended = targets_touched(cfg, targets, tip)
            if ended.any():
                lengths[rows[ended]] = t + 1
                keep = ~ended
                rows, state, w = rows[keep], state[keep], w.take(keep)
                if len(rows) == 0:
                    break
        pad_after_end(obs, lengths)
        return obs, lengths


