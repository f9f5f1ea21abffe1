"""Human-like demonstrators of the trajectory tasks (ours): smooth via-point movements, tracked by the robot.

The paper's demonstrations are a person's. A person asked to pass a point
and then reach another moves smoothly, and never the same way twice. The
model here is the classic one of human via-point reaching: the path of least
jerk through the via point (Flash and Hogan, 1985), with zero velocity and
acceleration at both ends. Each demonstration draws its own variation, as
a person shows from one try to the next (:class:`HumanConfig`): when the via
point is passed (a fraction of the movement's time), how long the movement
takes (the Reacher), a small sideways deviation of each leg, and a small
miss of the via point itself. The robot then tracks that path with its own
dynamics:

- **MassPoint** moves at a fixed speed and only turns, so it tracks the
  path's shape: it steers at the point of the path a little ahead of the
  nearest one (pure pursuit, Coulter, 1992).
- **Reacher** tracks the path in time through its joints: the cross-entropy
  method finds the torque sequence whose fingertip stays nearest the path in
  the simulator (scored by the tracking error only, never by the task's
  metric), and feedback on the planned joint states corrects the action
  noise as it is executed.

Both record the actions they executed, which only behaviour cloning reads.
They are registered as ``masspoint-human`` and ``reacher-human``
(``make_task(..., demonstrator="reacher-human")``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from functools import lru_cache

import numpy as np

from goalmap.envs.base import DemoConfig

__all__ = ["HumanConfig", "MASSPOINT_HUMAN", "REACHER_HUMAN", "minimum_jerk_path"]


@dataclass(frozen=True)
class HumanConfig:
    """The variation of a human-like demonstrator from one demonstration to the next (ours)."""

    via_time: float = 0.05
    """Half-width of the uniform draw of when the via point is passed, as a fraction of the movement's time,
    around the time of least jerk (a person's via-point timing is near it: Flash and Hogan, 1985)."""
    lateral: float = 0.03
    """Standard deviation of each leg's sideways bow, as a fraction of the leg's length."""
    via_speed: tuple = (0.0, 1.0)
    """Range of the speed at the via point, as a fraction of the free path's (uniform): 0 stops there, 1 keeps
    the free path of least jerk (:func:`minimum_jerk_path`)."""
    via_miss: float = 0.0
    """Standard deviation of the miss of the via point itself, in arena units (per axis)."""
    duration: tuple = (1.0, 1.0)
    """Range of the movement's duration as a fraction of the episode (the Reacher; MassPoint's speed is fixed)."""
    samples: int = 120
    """Samples of the reference path."""


def minimum_jerk_path(start, via, end, n: int, via_index: int, via_speed: float = 1.0) -> np.ndarray:
    """``(n + 1, d)``: the discrete path of least jerk from ``start`` through ``via`` (at sample ``via_index``)
    to ``end``, at rest at both ends (zero velocity and acceleration).

    It minimises the sum of squared third differences subject to ``x_0 = x_1 = x_2 = start``,
    ``x_{n-2} = x_{n-1} = x_n = end`` and ``x_{via_index} = via``: the discrete form of Flash and Hogan's
    (1985) via-point movement. ``via_speed`` in ``[0, 1]`` scales the velocity at the via point from the
    free path's (1) to a stop (0: two segments of least jerk, each from rest to rest).
    """
    start, via, end = (np.asarray(p, dtype=np.float64) for p in (start, via, end))
    if not 3 <= via_index <= n - 3:
        raise ValueError(f"via_index must lie in [3, n - 3], got {via_index} for n = {n}")
    if not 0.0 <= via_speed <= 1.0:
        raise ValueError(f"via_speed must lie in [0, 1], got {via_speed!r}")
    D = np.zeros((n - 2, n + 1))
    for i in range(n - 2):
        D[i, i: i + 4] = (-1.0, 3.0, -3.0, 1.0)
    rows, values = [], []
    for i, p in ((0, start), (1, start), (2, start), (n - 2, end), (n - 1, end), (n, end), (via_index, via)):
        e = np.zeros(n + 1)
        e[i] = 1.0
        rows.append(e)
        values.append(p)

    def solve(C, d):
        m = len(C)
        K = np.zeros((n + 1 + m, n + 1 + m))
        K[: n + 1, : n + 1] = 2.0 * D.T @ D
        K[: n + 1, n + 1:], K[n + 1:, : n + 1] = C.T, C
        rhs = np.zeros((n + 1 + m, start.shape[0]))
        rhs[n + 1:] = d
        return np.linalg.solve(K, rhs)[: n + 1]

    X = solve(np.array(rows), np.array(values))
    if via_speed < 1.0:  # the via point's velocity, scaled from the free path's
        e = np.zeros(n + 1)
        e[via_index + 1], e[via_index - 1] = 1.0, -1.0
        velocity = X[via_index + 1] - X[via_index - 1]
        X = solve(np.array(rows + [e]), np.array(values + [via_speed * velocity]))
    return X


def _bow(path, via_index, rng, lateral):
    """Each leg of ``path`` bowed sideways by a draw of ``lateral`` times its length (a half sine per leg)."""
    out = path.copy()
    for lo, hi in ((0, via_index), (via_index, len(path) - 1)):
        chord = path[hi] - path[lo]
        length = np.linalg.norm(chord)
        if length < 1e-9 or lateral <= 0:
            continue
        normal = np.array([-chord[1], chord[0]]) / length
        s = np.linspace(0.0, 1.0, hi - lo + 1)
        out[lo: hi + 1] += (rng.normal(0.0, lateral) * length * np.sin(np.pi * s))[:, None] * normal
    return out


def reference(start, waypoint, target, cfg: HumanConfig, rng) -> np.ndarray:
    """One demonstration's reference path ``(cfg.samples + 1, 2)``: least jerk through a via point drawn
    near ``waypoint``, at a drawn fraction of the time, each leg bowed by a draw."""
    n = cfg.samples
    via = np.asarray(waypoint, dtype=np.float64) + rng.normal(0.0, cfg.via_miss, 2)
    best = least_jerk_time(start, via, target, n)
    k = int(np.clip(round((best + rng.uniform(-cfg.via_time, cfg.via_time)) * n), 3, n - 3))
    return _bow(minimum_jerk_path(start, via, target, n, k, rng.uniform(*cfg.via_speed)), k, rng, cfg.lateral), k


def _jerk(path) -> float:
    return float(np.sum(np.diff(path, n=3, axis=0) ** 2))


@lru_cache(maxsize=1024)
def _least_jerk_time(key: bytes, n: int) -> float:
    start, via, end = np.frombuffer(key).reshape(3, -1)
    ks = np.arange(3, n - 2)
    costs = [_jerk(minimum_jerk_path(start, via, end, n, int(k))) for k in ks]
    return float(ks[int(np.argmin(costs))] / n)


def least_jerk_time(start, via, end, n: int) -> float:
    """The fraction of the movement's time at which the path of least jerk through ``via`` passes it, when
    that time is free too (searched over the ``n`` samples)."""
    key = np.ascontiguousarray(np.stack([start, via, end]), dtype=np.float64).tobytes()
    return _least_jerk_time(key, n)


# -- MassPoint: pure pursuit of the path ---------------------------------------------------

#: How far ahead along the path MassPoint steers, in arena units (ours: two steps of its speed).
MASSPOINT_LOOKAHEAD = 0.1
MASSPOINT_HUMAN_CONFIG = HumanConfig(via_speed=(0.0, 0.3))
#: How far from the other targets a person keeps the path (ours: MassPoint touches a target within 0.05).
MASSPOINT_CLEARANCE = 0.12


def _keep_clear(path, targets, target, clearance):
    """``path`` with every point nearer than ``clearance`` to a target other than ``target`` pushed out to it."""
    out = path.copy()
    for c in np.asarray(targets, dtype=np.float64):
        if np.allclose(c, target):
            continue
        d = out - c
        r = np.linalg.norm(d, axis=1)
        near = r < clearance
        out[near] = c + d[near] / np.maximum(r[near], 1e-9)[:, None] * clearance
    return out


def _arc_resample(path, spacing):
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    grid = np.arange(0.0, s[-1] + spacing, spacing).clip(max=s[-1])
    return np.stack([np.interp(grid, s, path[:, d]) for d in range(path.shape[1])], 1)


def masspoint_steer(env, kind, waypoint, target, rng):
    """MassPoint's human-like demonstrator for one instruction (module docstring)."""
    from goalmap.envs.masspoint import demo_action

    if kind != "traj":
        return lambda env, aim, t: demo_action(env, aim)
    start = np.asarray(env.cfg.start, dtype=np.float64)
    spacing = 0.01
    path = reference(start, waypoint, target, MASSPOINT_HUMAN_CONFIG, rng)[0]
    path = _arc_resample(_keep_clear(path, env.targets, target, MASSPOINT_CLEARANCE), spacing)
    ahead = int(round(MASSPOINT_LOOKAHEAD / spacing))
    state = {"j": 0}

    def act(env, aim, t):
        pos = env._pos[0]
        window = path[state["j"]: state["j"] + 4 * ahead]
        state["j"] += int(np.argmin(np.linalg.norm(window - pos, axis=1)))
        return demo_action(env, path[min(state["j"] + ahead, len(path) - 1)])

    return act


# -- Reacher: the path tracked in time through the joints ----------------------------------

#: A Reacher demonstration that misses is redone up to this many times (ours: a person discards a failed try).
REACHER_RETRIES = 9
REACHER_HUMAN_CONFIG = HumanConfig(duration=(0.9, 1.0), via_speed=(0.0, 0.3))


@dataclass(frozen=True)
class TrackPlanConfig:
    """The cross-entropy search of the torques that track a Reacher reference path (ours)."""

    knots: int = 15
    samples: int = 256
    elites: int = 25
    iterations: int = 40
    init_std: float = 1.0
    min_std: float = 0.02
    seed: int = 0
    aim_weight: float = 3.0
    """Weight of the error at the via point and at the end, beside the whole path's root mean square."""


def _reacher_reference(env, waypoint, target, cfg: HumanConfig, rng):
    """The fingertip reference ``(T + 1, 2)`` at the environment's steps, and the step of its via point: the
    movement takes a drawn number of the episode's steps, then rests at its end."""
    from goalmap.envs.reacher.model import fingertip

    T = env.cfg.max_steps
    start = fingertip(env.data.qpos[:2].copy(), env.lengths)
    steps = int(np.clip(round(rng.uniform(*cfg.duration) * T), 6, T))
    sub = max(1, cfg.samples // steps)  # samples per step: the via point falls on a step
    path, k = reference(start, waypoint, target, replace(cfg, samples=steps * sub), rng)
    via_step = int(round(k / sub))
    at_steps = path[np.minimum(np.arange(T + 1) * sub, len(path) - 1)]
    at_steps[via_step] = path[k] if k % sub == 0 else at_steps[via_step]
    return at_steps, via_step, steps


def _track_plan(action_space: str, targets: bytes, ref: bytes, via_step: int, end_step: int, cfg: TrackPlanConfig):
    """The tracking plan of one reference, from a sweep's fit cache when it holds it."""
    from goalmap.core import fit_cache

    fields = {"action_space": action_space, "targets": np.frombuffer(targets).tolist(),
              "reference": np.frombuffer(ref).tolist(), "via_step": via_step, "end_step": end_step,
              "plan": asdict(cfg)}
    return fit_cache.arrays("reacher-human-plans", fields,
                            lambda: _search_plan(action_space, targets, ref, via_step, end_step, cfg))


def _search_plan(action_space: str, targets: bytes, ref: bytes, via_step: int, end_step: int, cfg: TrackPlanConfig):
    from goalmap.envs.reacher.model import ReacherConfig, ReacherPool

    targets = np.frombuffer(targets).reshape(-1, 2)
    rcfg = ReacherConfig(action_space="default")
    T = rcfg.max_steps
    ref = np.frombuffer(ref).reshape(T + 1, 2)
    pool = ReacherPool()
    rng = np.random.default_rng(cfg.seed)
    K = cfg.knots
    basis = np.stack([np.interp(np.arange(T), np.linspace(0, T - 1, K), np.eye(K)[j]) for j in range(K)], 1)
    mu, sd = np.zeros((K, 2)), np.full((K, 2), cfg.init_std)
    best = (np.inf, None)
    for _ in range(cfg.iterations):
        Z = mu + sd * rng.standard_normal((cfg.samples, K, 2))
        A = np.clip(np.einsum("tk,nkd->ntd", basis, Z), -1.0, 1.0)
        obs, lengths, _ = pool.rollout_open_loop(rcfg, targets, A)
        err = np.linalg.norm(obs.astype(np.float64) - ref[None], axis=-1)  # after an end: the last observation
        # the whole path, and the points a person aims at: the via point, and the end once there
        score = (np.sqrt(np.mean(err**2, axis=1)) + cfg.aim_weight * err[:, via_step]
                 + cfg.aim_weight * err[:, end_step:].max(axis=1))
        elite = np.argsort(score, kind="stable")[: cfg.elites]
        if score[elite[0]] < best[0]:
            best = (score[elite[0]], A[elite[0]])
        mu, sd = Z[elite].mean(axis=0), Z[elite].std(axis=0) + cfg.min_std
    actions = best[1]
    _, _, qs = pool.rollout_open_loop(rcfg, targets, actions[None])
    if action_space == "alt":
        from goalmap.envs.reacher.model import ALT_MAP

        actions = np.linalg.solve(ALT_MAP, actions.T).T
    return actions, qs[0]


def reacher_steer(env, kind, waypoint, target, rng):
    """Reacher's human-like demonstrator for one instruction (module docstring)."""
    from goalmap.envs.reacher.demonstrator import demo_action, track

    if kind != "traj":
        return lambda env, aim, t: demo_action(env, aim)
    ref, via_step, end_step = _reacher_reference(env, waypoint, target, REACHER_HUMAN_CONFIG, rng)
    as_bytes = lambda a: np.ascontiguousarray(a, dtype=np.float64).tobytes()  # noqa: E731
    plan = _track_plan(env.cfg.action_space, as_bytes(env.targets), as_bytes(ref), via_step, end_step,
                       TrackPlanConfig())
    return lambda env, aim, t: track(env, plan, t)


def _settings(cfg: HumanConfig, **extra) -> dict:
    return {"human": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()}, **extra}


def _register():
    from goalmap.envs import MASSPOINT, REACHER
    from goalmap.envs.demonstrators import Demonstrator, register_demonstrator

    mp = register_demonstrator(Demonstrator(
        name="masspoint-human", arena="masspoint", steer=masspoint_steer, draws=True,
        config={"goal": MASSPOINT.demo_config, "traj": DemoConfig(action_noise=0.1, waypoint_jitter=0.0,
                                                                   switch_radius=0.05)},
        settings=_settings(MASSPOINT_HUMAN_CONFIG, lookahead=MASSPOINT_LOOKAHEAD, clearance=MASSPOINT_CLEARANCE),
        description="a smooth via-point movement of least jerk, varied as a person's, steered along"))
    rc = register_demonstrator(Demonstrator(
        name="reacher-human", arena="reacher", steer=reacher_steer, draws=True, retries=REACHER_RETRIES,
        config={"goal": REACHER.demo_config["goal"], "traj": DemoConfig(action_noise=0.05, waypoint_jitter=0.0,
                                                                         switch_radius=0.012)},
        settings=_settings(REACHER_HUMAN_CONFIG, plan=asdict(TrackPlanConfig()), retries=REACHER_RETRIES),
        description="a smooth via-point movement of least jerk, varied as a person's, tracked through the joints"))
    return mp, rc


MASSPOINT_HUMAN, REACHER_HUMAN = _register()
