"""Scripted demonstrators: stand-ins for the paper's human demonstrations.

A demonstrator steers towards a sequence of aim points (a jittered waypoint,
then the target) with a simple feedback law, and adds Gaussian noise to every
action: it is imperfect on purpose, as a person would be. It reads the
simulator's state (heading, joint velocities) to steer, which is fine for a
stand-in for a person. It records its actions, which only the behaviour
cloning baseline may use; the method of the paper sees only the observations.

Every constant here is ours (the book, chapter 1) and lives in :class:`DemoConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@dataclass(frozen=True)
class DemoConfig:
    """How imperfect a scripted demonstrator is (ours)."""

    action_noise: float = 0.1
    """Standard deviation of Gaussian noise added to each action (before clipping)."""
    waypoint_jitter: float = 0.03
    """Half-width of uniform noise on the aimed-at waypoint, in arena units."""
    target_jitter: float = 0.0
    """Half-width of uniform noise on the aimed-at target."""
    switch_radius: float = 0.05
    """The waypoint counts as passed once the agent is this close to the aimed point."""


#: Per-arena defaults: the Reacher's arena is about 5 times smaller.
DEMO_CONFIGS = {
    "masspoint": DemoConfig(action_noise=0.1, waypoint_jitter=0.03, switch_radius=0.05),
    "reacher": DemoConfig(action_noise=0.1, waypoint_jitter=0.006, switch_radius=0.012),
}


def _wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


def masspoint_action(env, aim: np.ndarray) -> np.ndarray:
    """Turn towards ``aim``: the heading error in units of ``theta_max``."""
    pos = env._pos[0]
    desired = np.arctan2(aim[1] - pos[1], aim[0] - pos[0])
    turn = np.clip(_wrap(desired - env._heading[0]) / env.cfg.theta_max, -1.0, 1.0)
    if env.cfg.action_space == "alt":
        # full speed far away, slower when close (speed setting in [-1, 1])
        speed = np.clip(4.0 * np.linalg.norm(aim - pos) - 1.0, -1.0, 1.0)
        return np.array([turn, speed])
    return np.array([turn])


def _ik(aim, lengths, q_now):
    """Joint angles placing the fingertip at ``aim``: the elbow branch nearest ``q_now``."""
    l1, l2 = lengths
    r2 = float(np.clip(aim @ aim, (l1 - l2) ** 2 + 1e-9, (l1 + l2) ** 2 - 1e-9))
    c = np.clip((r2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0)
    best = None
    for q1 in (np.arccos(c), -np.arccos(c)):
        q0 = np.arctan2(aim[1], aim[0]) - np.arctan2(l2 * np.sin(q1), l1 + l2 * np.cos(q1))
        q0 = q_now[0] + _wrap(q0 - q_now[0])
        q = np.array([q0, q1])
        cost = np.abs(q - q_now).sum()
        if best is None or cost < best[0]:
            best = (cost, q)
    return best[1]


#: PD gains of the Reacher demonstrator (ours), in units of the [-1, 1] action.
REACHER_KP = 4.0
REACHER_KD = 0.3


def reacher_action(env, aim: np.ndarray) -> np.ndarray:
    """Joint-space PD control towards the inverse kinematics of ``aim``."""
    q = env.data.qpos[:2].copy()
    qd = env.data.qvel[:2].copy()
    q_star = _ik(np.asarray(aim, dtype=np.float64), env.lengths, q)
    torque = np.clip(REACHER_KP * (q_star - q) - REACHER_KD * qd, -1.0, 1.0)
    if env.cfg.action_space == "alt":
        from goalmap.envs.reacher import ALT_MAP

        # invert ctrl = ALT_MAP @ action; saturate as the actuators would
        return np.clip(np.linalg.solve(ALT_MAP, torque), -1.0, 1.0)
    return torque


@dataclass(frozen=True)
class PlanConfig:
    """The cross-entropy planner behind the Reacher trajectory-task demonstrator (ours)."""

    knots: int = 8
    """Action knots per joint; the sequence is their linear interpolation over the steps."""
    samples: int = 256
    """Open-loop action sequences drawn per iteration."""
    elites: int = 25
    """Best sequences kept to refit the sampling distribution."""
    iterations: int = 30
    """Planner iterations."""
    init_std: float = 1.0
    """Initial standard deviation of every knot."""
    min_std: float = 0.02
    """Floor on the standard deviation (keeps the search alive)."""
    seed: int = 0
    """Seed of the planner (the plan is part of the demonstrator, not of a demonstration)."""


#: Feedback gains tracking the planned joint trajectory (ours).
TRACK_KP = 2.0
TRACK_KD = 0.1


@lru_cache(maxsize=64)
def _plan_cached(action_space: str, targets: bytes, way: bytes, tgt: bytes, cfg: PlanConfig):
    from goalmap import metrics
    from goalmap.envs.reacher import ReacherConfig, ReacherPool

    targets = np.frombuffer(targets).reshape(-1, 2)
    way, tgt = np.frombuffer(way).reshape(1, 2), np.frombuffer(tgt).reshape(1, 2)
    rcfg = ReacherConfig(action_space=action_space)
    pool = ReacherPool()
    rng = np.random.default_rng(cfg.seed)
    T, K = rcfg.max_steps, cfg.knots
    basis = np.stack([np.interp(np.arange(T), np.linspace(0, T - 1, K), np.eye(K)[j]) for j in range(K)], 1)
    mu, sd = np.zeros((K, 2)), np.full((K, 2), cfg.init_std)
    best = (np.inf, None)
    for _ in range(cfg.iterations):
        Z = mu + sd * rng.standard_normal((cfg.samples, K, 2))
        A = np.clip(np.einsum("tk,nkd->ntd", basis, Z), -1.0, 1.0)
        obs, lengths, _ = pool.rollout_open_loop(rcfg, targets, A)
        n = len(A)
        score = metrics.traj_score(obs, lengths, np.repeat(way, n, 0), np.repeat(tgt, n, 0))
        elite = np.argsort(score, kind="stable")[: cfg.elites]
        if score[elite[0]] < best[0]:
            best = (score[elite[0]], A[elite[0]])
        mu, sd = Z[elite].mean(axis=0), Z[elite].std(axis=0) + cfg.min_std
    actions = best[1]
    _, _, qs = pool.rollout_open_loop(rcfg, targets, actions[None])
    return actions, qs[0]


def plan_reacher(action_space: str, targets, waypoint, target, cfg: PlanConfig = PlanConfig()):
    """Open-loop actions ``(T, 2)`` and joint states ``(T + 1, 4)`` that pass ``waypoint`` then reach ``target``.

    Found by the cross-entropy method over whole action sequences, scored by
    the trajectory metric in the simulator itself; cached per layout.
    """
    as_bytes = lambda a: np.ascontiguousarray(a, dtype=np.float64).tobytes()  # noqa: E731
    return _plan_cached(action_space, as_bytes(targets), as_bytes(waypoint), as_bytes(target), cfg)


def _track(env, plan, t):
    """The planned action at step ``t`` plus joint-space feedback towards the planned state."""
    from goalmap.envs.reacher import ALT_MAP

    actions, qs = plan
    err = TRACK_KP * (qs[t, :2] - env.data.qpos[:2]) + TRACK_KD * (qs[t, 2:] - env.data.qvel[:2])
    if env.cfg.action_space == "alt":
        err = np.linalg.solve(ALT_MAP, err)
    return np.clip(actions[t] + err, -1.0, 1.0)


def demonstrate_one(env, arena: str, aims: list[np.ndarray], cfg: DemoConfig, rng, seed: int, plan=None):
    """One demonstration: observations ``(T + 1, 2)`` and actions ``(T, act_dim)``.

    Without ``plan``, steer towards each aim in turn. With ``plan`` (actions and
    joint states from :func:`plan_reacher`), follow it with feedback on the
    joint state, so that the noise does not accumulate.
    """
    policy = masspoint_action if arena == "masspoint" else reacher_action
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    observations, actions = [obs], []
    k = 0
    while True:
        if plan is not None:
            a = _track(u, plan, len(actions))
        else:
            a = policy(u, aims[k])
        a = np.clip(a + rng.normal(0.0, cfg.action_noise, size=a.shape), -1.0, 1.0)
        obs, _, terminated, truncated, _ = env.step(a.astype(np.float32))
        observations.append(obs)
        actions.append(a.astype(np.float32))
        if k < len(aims) - 1 and np.linalg.norm(obs - aims[k]) <= cfg.switch_radius:
            k += 1
        if terminated or truncated:
            break
    return np.asarray(observations, dtype=np.float32), np.asarray(actions, dtype=np.float32)
