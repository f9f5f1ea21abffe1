"""The maze's human-like demonstrator (ours): a person's path along the corridors, tracked by the ball.

Asked to reach a cell, or to pass a point and then reach a cell, a person
goes along the corridors, by the shortest route (breadth-first over the
maze's cells, :meth:`~goalmap.envs.pointmaze.maze.Maze.route`), and never
the same way twice. The path is the route's bends, each shifted a little
sideways and rounded off by a drawn amount, through the waypoint itself
(missed by a small draw); where the route turns back (a waypoint at a dead
end, or beyond the target) the path stops there and turns. Along it the
speed follows the two-thirds power law of human drawing movements (speed
proportional to the curvature to the power -1/3: Lacquaniti, Terzuolo and
Viviani, 1983), at most a drawn cruising speed, speeding up and slowing down
at a drawn acceleration; the movement starts after a drawn reaction time and
is hurried when it would not end in time. The ball tracks that path in time:
a force proportional to the distance from the path's point of the moment,
plus one to the difference of velocities (a PD law on the ball's position and
velocity, the controller's own observation), then holds the target.

Every draw comes from the demonstrations' random generator (the record's
``demonstrator_draws``), so a seeded draw of demonstrations is the same every
time. The action noise of :class:`goalmap.envs.DemoConfig` is added on top.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from goalmap.envs.pointmaze.maze import Maze

__all__ = ["MAZE_GAINS", "MAZE_HUMAN_CONFIG", "MazeHumanConfig", "TrackingGains", "corridor_demonstrator",
           "reference_path"]

#: The most bends a route's path draws variation for (ours: the Medium maze's longest routes have about 12).
MAX_BENDS = 40
#: Spacing of the path's samples along its length, m.
SPACING = 0.01


@dataclass(frozen=True)
class MazeHumanConfig:
    """The variation of the maze's demonstrator from one demonstration to the next (ours)."""

    cruise: tuple = (2.0, 3.0)
    """Range of the cruising speed, m/s (uniform; the ball's top speed is about 5.2)."""
    accel: tuple = (6.0, 10.0)
    """Range of the acceleration along the path, m/s^2 (uniform), speeding up and slowing down."""
    power_gain: float = 2.5
    """The two-thirds power law's gain: the speed is at most ``power_gain * curvature ** (-1/3)``, m^(2/3)/s."""
    corner: tuple = (0.25, 0.4)
    """Range of how far before and after a bend the path turns, m (uniform, per bend): its rounding."""
    via_corner: float = 0.1
    """How far before and after the waypoint the path turns where it bends there, m (it passes close by)."""
    sway: float = 0.06
    """Standard deviation of each bend's sideways shift, m, per axis (clipped at 2.5 of them)."""
    via_miss: float = 0.03
    """Standard deviation of the miss of the waypoint, m, per axis."""
    delay: int = 10
    """The movement starts after a uniform draw of 0 to this many steps (a reaction time)."""
    hurry: float = 0.85
    """The movement takes at most this fraction of the episode: a slower one is sped up to fit."""


@dataclass(frozen=True)
class TrackingGains:
    """The ball's tracking law: ``action = kp (x_path - x) + kd (v_path - v)`` (ours; an action of 1 is a force
    of 100 N on the 4.2 kg ball, about 24 m/s^2: ``kp = 4`` is a natural frequency of about 10 rad/s)."""

    kp: float = 4.0
    """Action per metre from the path's point."""
    kd: float = 0.8
    """Action per m/s of velocity difference (about critical damping at ``kp``)."""


MAZE_HUMAN_CONFIG = MazeHumanConfig()
MAZE_GAINS = TrackingGains()


def _vertices(maze: Maze, start, waypoint, target):
    """The route's points: the start, the centres of the cells it passes, the waypoint, the target; and which
    one is the waypoint. Straight runs are merged (only bends, the waypoint and the ends are kept)."""
    pts, via = [np.asarray(start, dtype=np.float64)], [False]
    here = maze.cell_of(start)
    for aim, is_via in (((waypoint, True),) if waypoint is not None else ()) + ((target, False),):
        cells = maze.route(here, maze.cell_of(aim))
        pts += [maze.centre(c) for c in cells[1:-1]] + [np.asarray(aim, dtype=np.float64)]
        via += [False] * (len(cells) - 2) + [is_via]
        here = cells[-1]
    out, flags = [pts[0]], [via[0]]
    for p, f in zip(pts[1:], via[1:]):
        if np.linalg.norm(p - out[-1]) < 1e-6:  # a waypoint at the target, or on the start
            flags[-1] = flags[-1] or f
            continue
        out.append(p)
        flags.append(f)
    keep = [0] + [k for k in range(1, len(out) - 1) if flags[k] or _turn(out[k - 1], out[k], out[k + 1]) < 0.999]
    keep.append(len(out) - 1)
    return np.array([out[k] for k in keep]), np.array([flags[k] for k in keep], dtype=bool)


def _turn(a, b, c) -> float:
    """The cosine of the angle between the directions ``a -> b`` and ``b -> c``."""
    u, v = b - a, c - b
    return float(u @ v / max(np.linalg.norm(u) * np.linalg.norm(v), 1e-12))


def _rounded(points, corners) -> np.ndarray:
    """The polyline ``points`` with each interior corner ``k`` cut ``corners[k]`` before and after it (at most
    0.45 of either side) and replaced by a quadratic Bézier arc."""
    out = [points[0]]
    for k in range(1, len(points) - 1):
        a, b, c = points[k - 1], points[k], points[k + 1]
        u_in, u_out = (b - a) / np.linalg.norm(b - a), (c - b) / np.linalg.norm(c - b)
        d = min(corners[k], 0.45 * np.linalg.norm(b - a), 0.45 * np.linalg.norm(c - b))
        p0, p2 = b - d * u_in, b + d * u_out
        s = np.linspace(0.0, 1.0, 17)[:, None]
        out += list((1 - s) ** 2 * p0 + 2 * s * (1 - s) * b + s**2 * p2)
    out.append(points[-1])
    return np.array(out)


def _resample(path) -> np.ndarray:
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    grid = np.linspace(0.0, s[-1], max(int(np.ceil(s[-1] / SPACING)), 2) + 1)
    return np.stack([np.interp(grid, s, path[:, d]) for d in range(2)], 1)


def _timed(path, cruise, accel, gain):
    """The times ``(m,)`` and velocities ``(m, 2)`` along ``path`` (``(m, 2)``, evenly spaced), from rest to rest:
    the power law's speed, at most ``cruise``, reached and left at ``accel``."""
    ds = float(np.linalg.norm(path[1] - path[0]))
    heading = np.unwrap(np.arctan2(*np.diff(path, axis=0).T[::-1]))
    bend = np.abs(np.diff(heading)) / max(ds, 1e-12)
    curvature = np.convolve(np.pad(np.r_[bend[:1], bend, bend[-1:]], 2, mode="edge"), np.ones(5) / 5, "valid")
    v = np.minimum(cruise, gain * np.maximum(curvature, 1e-9) ** (-1.0 / 3.0))
    v[0] = v[-1] = 0.0
    for k in range(1, len(v)):  # speeding up
        v[k] = min(v[k], np.sqrt(v[k - 1] ** 2 + 2 * accel * ds))
    for k in range(len(v) - 2, -1, -1):  # slowing down
        v[k] = min(v[k], np.sqrt(v[k + 1] ** 2 + 2 * accel * ds))
    t = np.r_[0.0, np.cumsum(2 * ds / np.maximum(v[1:] + v[:-1], 1e-9))]
    tangent = np.gradient(path, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    return t, v[:, None] * tangent


def _draws(rng, cfg: MazeHumanConfig) -> dict:
    """One demonstration's variation (a fixed number of draws, whatever the route)."""
    return {"cruise": rng.uniform(*cfg.cruise), "accel": rng.uniform(*cfg.accel),
            "corners": rng.uniform(*cfg.corner, MAX_BENDS),
            "sway": np.clip(rng.normal(0.0, cfg.sway, (MAX_BENDS, 2)), -2.5 * cfg.sway, 2.5 * cfg.sway),
            "miss": rng.normal(0.0, cfg.via_miss, 2), "delay": int(rng.integers(cfg.delay + 1))}


def reference_path(maze: Maze, start, waypoint, target, steps: int, dt: float, draws: dict,
                   cfg: MazeHumanConfig = MAZE_HUMAN_CONFIG):
    """One demonstration's path in time: positions and velocities ``(steps + 1, 2)`` at the episode's steps."""
    way = None if waypoint is None else np.asarray(waypoint, dtype=np.float64) + draws["miss"]
    points, via = _vertices(maze, start, way, target)
    inner = np.arange(1, len(points) - 1)
    if len(inner) > MAX_BENDS:
        raise ValueError(f"a route of {len(inner)} bends is longer than the demonstrator draws for ({MAX_BENDS})")
    points = points.copy()
    points[inner] += np.where(via[inner, None], 0.0, draws["sway"][: len(inner)])
    corners = np.r_[0.0, np.where(via[inner], cfg.via_corner, draws["corners"][: len(inner)]), 0.0]
    # a leg ends where the path turns back: the ball stops there
    stops = [0] + [int(k) for k in inner if _turn(points[k - 1], points[k], points[k + 1]) < -0.5]
    stops.append(len(points) - 1)
    times, xs, vs, t0 = [], [], [], 0.0
    for a, b in zip(stops[:-1], stops[1:]):
        path = _resample(_rounded(points[a: b + 1], corners[a: b + 1]))
        t, v = _timed(path, draws["cruise"], draws["accel"], cfg.power_gain)
        times.append(t0 + t)
        xs.append(path)
        vs.append(v)
        t0 += t[-1]
    t, x, v = np.concatenate(times), np.concatenate(xs), np.concatenate(vs)
    delay = draws["delay"] * dt
    speedup = max(1.0, t[-1] / max(cfg.hurry * steps * dt - delay, dt))
    clock = (np.arange(steps + 1) * dt - delay) * speedup
    ref_x = np.stack([np.interp(clock, t, x[:, d]) for d in range(2)], 1)
    ref_v = np.stack([np.interp(clock, t, v[:, d], left=0.0, right=0.0) for d in range(2)], 1) * speedup
    return ref_x, ref_v


def corridor_demonstrator(maze: Maze, steps: int, dt: float, cfg: MazeHumanConfig = MAZE_HUMAN_CONFIG,
                          gains: TrackingGains = MAZE_GAINS):
    """The arena record's demonstrator: ``steer(env, kind, waypoint, target, rng) -> act(env, aim, t)``
    (the module docstring). The path is made at the first step, from where the ball is then."""

    def steer(env, kind, waypoint, target, rng):
        draws = _draws(rng, cfg)
        state = {}

        def act(env, aim, t):
            pos, vel = np.asarray(env.observed[:2], np.float64), np.asarray(env.observed[2:4], np.float64)
            if "x" not in state:
                state["x"], state["v"] = reference_path(maze, pos, waypoint, target, steps, dt, draws, cfg)
            k = min(int(t) + 1, steps)  # where the path is at the end of this step
            return np.clip(gains.kp * (state["x"][k] - pos) + gains.kd * (state["v"][k] - vel), -1.0, 1.0)

        return act

    return steer


def settings(cfg: MazeHumanConfig = MAZE_HUMAN_CONFIG, gains: TrackingGains = MAZE_GAINS) -> dict:
    """The demonstrator's constants, JSON-ready (recorded with every result)."""
    listed = {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()}
    return {"human": listed, "gains": asdict(gains), "route": "breadth-first over the cells"}
