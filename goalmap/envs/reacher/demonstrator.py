"""Reacher's scripted demonstrator: inverse kinematics and PD control, or a planned path tracked.

A goal-task demonstration steers the fingertip towards the aim point by
joint-space PD control on its inverse kinematics. The arm has only 15 steps
for a trajectory task, too few to aim at the waypoint and then at the
target, so there the demonstrator first plans a whole open-loop action
sequence in the simulator (the cross-entropy method, scored by the
trajectory metric) and then tracks it with feedback on the joint state, so
that its action noise does not accumulate. It reads the simulator's state,
which is fine for a stand-in for a person. Every constant here is ours.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from goalmap.core import metrics
from goalmap.envs.reacher.model import ALT_MAP, ReacherConfig, ReacherPool


def _wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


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


def demo_action(env, aim: np.ndarray) -> np.ndarray:
    """Joint-space PD control towards the inverse kinematics of ``aim``."""
    q = env.data.qpos[:2].copy()
    qd = env.data.qvel[:2].copy()
    q_star = _ik(np.asarray(aim, dtype=np.float64), env.lengths, q)
    torque = np.clip(REACHER_KP * (q_star - q) - REACHER_KD * qd, -1.0, 1.0)
    if env.cfg.action_space == "alt":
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
    refine_above: float = 0.01
    """A plan scoring above this (half the success threshold) is refined by a second search with
    ``refine_knots`` knots, started from it: eight knots are too coarse for the longest paths."""
    refine_knots: int = 15
    """Knots of the refining search."""
    refine_samples: int = 512
    """Sequences drawn per iteration of the refining search."""
    refine_elites: int = 40
    """Elites of the refining search."""
    refine_iterations: int = 40
    """Iterations of the refining search."""
    refine_std: float = 0.3
    """Initial standard deviation of the refining search, around the first plan."""


#: Feedback gains tracking the planned joint trajectory (ours; 4 and 0.2 kept 98 to 100% of noisy
#: demonstrations successful where 2 and 0.1 kept 77%).
TRACK_KP = 4.0
TRACK_KD = 0.2


def _cem_plan(pool, rcfg, targets, way, tgt, knots, samples, elites, iterations, mu, sd, min_std, rng):
    """CEM over ``knots`` action knots per joint; returns (best score, best actions (T, 2))."""
    T = rcfg.max_steps
    basis = np.stack([np.interp(np.arange(T), np.linspace(0, T - 1, knots), np.eye(knots)[j])
                      for j in range(knots)], 1)
    best = (np.inf, None)
    for _ in range(iterations):
        Z = mu + sd * rng.standard_normal((samples, knots, 2))
        A = np.clip(np.einsum("tk,nkd->ntd", basis, Z), -1.0, 1.0)
        obs, lengths, _ = pool.rollout_open_loop(rcfg, targets, A)
        n = len(A)
        score = metrics.traj_score(obs, lengths, np.repeat(way, n, 0), np.repeat(tgt, n, 0))
        elite = np.argsort(score, kind="stable")[:elites]
        if score[elite[0]] < best[0]:
            best = (score[elite[0]], A[elite[0]])
        mu, sd = Z[elite].mean(axis=0), Z[elite].std(axis=0) + min_std
    return best


@lru_cache(maxsize=64)
def _plan_cached(action_space: str, targets: bytes, way: bytes, tgt: bytes, cfg: PlanConfig):
    if action_space == "alt":  # the same torques, in the new space's actions: the same path exactly
        actions, qs = _plan_cached("default", targets, way, tgt, cfg)
        return np.linalg.solve(ALT_MAP, actions.T).T, qs
    from dataclasses import asdict

    from goalmap.core import fit_cache

    fields = {"action_space": action_space, "targets": np.frombuffer(targets).tolist(),
              "waypoint": np.frombuffer(way).tolist(), "target": np.frombuffer(tgt).tolist(), "plan": asdict(cfg)}
    return fit_cache.arrays("reacher-plans", fields, lambda: _plan(action_space, targets, way, tgt, cfg))


def _plan(action_space: str, targets: bytes, way: bytes, tgt: bytes, cfg: PlanConfig):
    targets = np.frombuffer(targets).reshape(-1, 2)
    way, tgt = np.frombuffer(way).reshape(1, 2), np.frombuffer(tgt).reshape(1, 2)
    rcfg = ReacherConfig(action_space=action_space)
    pool = ReacherPool()
    rng = np.random.default_rng(cfg.seed)
    K = cfg.knots
    best = _cem_plan(pool, rcfg, targets, way, tgt, K, cfg.samples, cfg.elites, cfg.iterations,
                     np.zeros((K, 2)), np.full((K, 2), cfg.init_std), cfg.min_std, rng)
    if best[0] > cfg.refine_above:  # too coarse for this path: refine, from the first plan
        T, R = rcfg.max_steps, cfg.refine_knots
        start = np.stack([np.interp(np.linspace(0, T - 1, R), np.arange(T), best[1][:, d]) for d in range(2)], 1)
        fine = _cem_plan(pool, rcfg, targets, way, tgt, R, cfg.refine_samples, cfg.refine_elites,
                         cfg.refine_iterations, start, np.full((R, 2), cfg.refine_std), cfg.min_std, rng)
        best = min(best, fine, key=lambda b: b[0])
    actions = best[1]
    _, _, qs = pool.rollout_open_loop(rcfg, targets, actions[None])
    return actions, qs[0]


def plan_reacher(action_space: str, targets, waypoint, target, cfg: PlanConfig = PlanConfig()):
    """Open-loop actions ``(T, 2)`` and joint states ``(T + 1, 4)`` that pass ``waypoint`` then reach ``target``.

    Found by the cross-entropy method over whole action sequences, scored by
    the trajectory metric in the simulator itself (a second, finer search
    refines a plan that is not good enough); cached per layout, in this
    process and, in a sweep, in its fit cache (:func:`goalmap.core.fit_cache.arrays`). In the new
    action space the plan is the original space's, mapped through
    :data:`~goalmap.envs.reacher.model.ALT_MAP` (same torques, same path).
    """
    as_bytes = lambda a: np.ascontiguousarray(a, dtype=np.float64).tobytes()  # noqa: E731
    return _plan_cached(action_space, as_bytes(targets), as_bytes(waypoint), as_bytes(target), cfg)


def track(env, plan, t):
    """The planned action at step ``t`` plus joint-space feedback towards the planned state."""
    actions, qs = plan
    err = TRACK_KP * (qs[t, :2] - env.data.qpos[:2]) + TRACK_KD * (qs[t, 2:] - env.data.qvel[:2])
    if env.cfg.action_space == "alt":
        err = np.linalg.solve(ALT_MAP, err)
    return np.clip(actions[t] + err, -1.0, 1.0)


def settings() -> dict:
    """The demonstrator's constants, JSON-ready (recorded with every result)."""
    from dataclasses import asdict

    return {"pd_kp": REACHER_KP, "pd_kd": REACHER_KD, "track_kp": TRACK_KP, "track_kd": TRACK_KD,
            "plan": asdict(PlanConfig())}


def demonstrator(env, kind: str, waypoint, target):
    """Reacher's demonstrator for one instruction (see the module docstring)."""
    if kind == "traj":
        plan = plan_reacher(env.cfg.action_space, env.targets, waypoint, target)
        return lambda env, aim, t: track(env, plan, t)
    return lambda env, aim, t: demo_action(env, aim)
