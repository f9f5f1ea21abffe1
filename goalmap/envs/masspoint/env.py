"""MassPoint: a point that always moves forward and only chooses how to turn.

The paper's 2-D mass point (section 4.1.1): a 2 x 2 arena bounded by walls,
the agent starts in the lower part, moves forward at a fixed speed and turns
by a bounded angle each step; it observes only its position and has at most
50 steps. The step rule and every constant not given by the paper are ours
(the book, chapter 1) and live in :class:`MassPointConfig`.

The step rule is written once, in :func:`step`, and shared by the Gymnasium
environment (one agent) and the batched rollout (a population), so that the
two produce the same trajectories. MassPoint's scripted demonstrator, its
drawing and its record, :data:`~goalmap.envs.masspoint.MASSPOINT`, are in
:mod:`goalmap.envs.masspoint`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from goalmap.core.policies import MLPPolicy
from goalmap.core.trajectories import pad_after_end
from goalmap.envs.base import ACTION_SPACES, check_action
from goalmap.envs.layouts import MASSPOINT_TARGETS, MASSPOINT_WAYPOINTS, validate_layout


@dataclass(frozen=True)
class MassPointConfig:
    """Physical constants of MassPoint (all ours unless said otherwise)."""

    half_width: float = 1.0
    """Half-width of the square arena ``[-half_width, half_width]^2`` (paper: a 2 x 2 arena)."""
    start: tuple[float, float] = (0.0, -0.8)
    """Start position, in the lower part of the arena (paper)."""
    start_heading: float = math.pi / 2
    """Start heading in radians: facing ``+y``."""
    speed: float = 0.05
    """Distance travelled per step, ``v``."""
    theta_max: float = math.pi / 8
    """Largest turn per step, in radians."""
    max_steps: int = 50
    """Step limit (paper)."""
    r_touch: float = 0.05
    """A target closer than this is touched and ends the episode."""
    start_noise: float = 0.0
    """Half-width of uniform noise on the start position and heading (off by default)."""
    action_space: str = "default"
    """``"default"``: 1-D turn. ``"alt"``: 2-D (turn, speed), speed in ``[0.5 v, 1.5 v]``."""

    def __post_init__(self):
        if self.action_space not in ACTION_SPACES:
            raise ValueError(f"action_space must be one of {ACTION_SPACES}, got {self.action_space!r}")
        for name in ("speed", "theta_max", "r_touch", "half_width"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        if int(self.max_steps) != self.max_steps or self.max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer, got {self.max_steps!r}")
        if self.start_noise < 0:
            raise ValueError(f"start_noise must be >= 0, got {self.start_noise!r}")

    @property
    def act_dim(self) -> int:
        """Action size (derived from ``action_space``)."""
        return 1 if self.action_space == "default" else 2


def step(cfg: MassPointConfig, targets: np.ndarray, pos, heading, action):
    """One step for ``n`` agents at once.

    ``pos`` is ``(n, 2)``, ``heading`` ``(n,)``, ``action`` ``(n, act_dim)``
    already clipped to ``[-1, 1]``. Returns the new ``pos`` and ``heading``,
    whether a wall was touched and whether a target was touched.
    """
    heading = heading + action[:, 0] * cfg.theta_max  # heading += a * theta_max
    if cfg.action_space == "alt":
        speed = cfg.speed * (1.0 + 0.5 * action[:, 1])  # speed in [0.5 v, 1.5 v]
    else:
        speed = cfg.speed
    new = np.empty_like(pos)
    new[:, 0] = pos[:, 0] + speed * np.cos(heading)  # position += v (cos, sin)(heading)
    new[:, 1] = pos[:, 1] + speed * np.sin(heading)
    hit_wall = (np.abs(new) >= cfg.half_width).any(axis=1)
    np.clip(new, -cfg.half_width, cfg.half_width, out=new)
    r2 = cfg.r_touch**2
    touched = np.zeros(len(new), dtype=bool)
    for tx, ty in targets:  # a handful of targets: a loop over them beats an (n, k, 2) array
        touched |= (new[:, 0] - tx) ** 2 + (new[:, 1] - ty) ** 2 <= r2
    return new, heading, hit_wall, touched


def start_states(cfg: MassPointConfig, n: int, rng: np.random.Generator | None):
    """Start positions ``(n, 2)`` and headings ``(n,)``, with the optional start noise."""
    pos = np.tile(np.asarray(cfg.start, dtype=np.float64), (n, 1))
    heading = np.full(n, cfg.start_heading, dtype=np.float64)
    if cfg.start_noise > 0:
        if rng is None:
            raise ValueError("start_noise > 0 needs a random generator (pass seed=)")
        pos = pos + rng.uniform(-cfg.start_noise, cfg.start_noise, size=(n, 2))
        heading = heading + rng.uniform(-cfg.start_noise, cfg.start_noise, size=n)
    return pos, heading


def rollout(cfg: MassPointConfig, targets: np.ndarray, policy: MLPPolicy, params, rng=None):
    """Roll out a population of controllers at once (vectorised NumPy).

    Returns ``obs`` ``(n, max_steps + 1, 2)`` float32, padded after each end
    with the last observation, and ``lengths`` ``(n,)``, the steps taken.
    Rows that have ended are dropped from the working set once they make up
    half of it, so a population that dies early costs little.
    """
    w = policy.unpack(params)
    n, T = len(params), cfg.max_steps
    pos, heading = start_states(cfg, n, rng)
    obs = np.empty((n, T + 1, 2), dtype=np.float32)
    obs[:, 0] = pos
    lengths = np.full(n, T, dtype=np.int64)
    rows = np.arange(n)  # rows of the working set
    alive = np.ones(n, dtype=bool)  # per working-set row
    full = True  # the working set is every row (cheap slice writes)
    for t in range(T):
        o = pos.astype(np.float32)
        a = np.clip(policy.forward(w, o, t), -1.0, 1.0)
        pos, heading, hit_wall, touched = step(cfg, targets, pos, heading, a)
        if full:
            obs[:, t + 1] = pos
        else:
            obs[rows, t + 1] = pos
        ended = alive & (hit_wall | touched)
        if ended.any():
            lengths[rows[ended]] = t + 1
            alive &= ~ended
            if not alive.any():
                break
            if alive.sum() * 2 <= len(alive):  # compact the working set
                rows, pos, heading, w = rows[alive], pos[alive], heading[alive], w.take(alive)
                alive = np.ones(len(rows), dtype=bool)
                full = False
    pad_after_end(obs, lengths)
    return obs, lengths


class MassPointGoalEnv(gym.Env, EzPickle):
    """
    ## Description
    A point in the square arena ``[-1, 1]^2``, bounded by walls, that always
    moves forward at a fixed speed and each step chooses how much to turn
    (the 2-D mass point of the paper, section 4.1.1). Five targets lie in fixed
    positions away from the agent; an instruction names one of them. This
    environment has no reward: instruction following is scored by the task's
    metric (see ``goalmap.make_task``), computed from the observed trajectory.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: the turn, as a fraction of ``theta_max``.
    With ``action_space="alt"``: ``Box(-1, 1, (2,), float32)``, the turn and a
    speed setting mapped to ``[0.5 speed, 1.5 speed]``. Actions outside the
    bounds are clipped; a non-finite action raises ``ValueError``.

    ## Observation Space
    ``Box(-1, 1, (2,), float32)``: the agent's position ``(x, y)``.

    ## Rewards
    None (always ``0.0``): the method this environment serves uses no reward.
    ``info`` carries the metric terms instead.

    ## Starting State
    Position ``(0, -0.8)``, heading ``+y``; with ``start_noise > 0``, uniform
    noise of that half-width on the position and on the heading.

    ## Episode End
    - Termination: a wall is touched, or a target is within ``r_touch``.
    - Truncation: ``max_steps`` steps.

    ## Info
    ``dist_targets`` (distance to every target), ``touched_target`` (its index,
    or -1), ``hit_wall`` and, for the trajectory task, ``dist_waypoints``.

    ## Arguments
    | Parameter | Default | Description |
    |---|---|---|
    | `targets` | `None` | `(k, 2)` target positions; `None` for the default five |
    | `action_space` | `"default"` | `"default"` (turn) or `"alt"` (turn, speed) |
    | `speed` | `0.05` | distance per step |
    | `theta_max` | `0.39269908169872414` | largest turn per step (pi/8) |
    | `max_steps` | `50` | step limit |
    | `r_touch` | `0.05` | touch radius of a target |
    | `start_noise` | `0.0` | half-width of the start noise |
    | `render_mode` | `None` | `None` or `"rgb_array"` |

    ## Version History
    - v0: first version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}
    has_waypoints = False
    environment_name = "masspoint"

    def __init__(
        self,
        targets=None,
        action_space: str = "default",
        speed: float = 0.05,
        theta_max: float = math.pi / 8,
        max_steps: int = 50,
        r_touch: float = 0.05,
        start_noise: float = 0.0,
        render_mode: str | None = None,
        waypoints=None,
    ):
        EzPickle.__init__(
            self, targets, action_space, speed, theta_max, max_steps, r_touch, start_noise,
            render_mode, waypoints,
        )
        self.cfg = MassPointConfig(
            speed=speed, theta_max=theta_max, max_steps=max_steps, r_touch=r_touch,
            start_noise=start_noise, action_space=action_space,
        )
        a = self.cfg.half_width
        self.targets = validate_layout(
            MASSPOINT_TARGETS if targets is None else targets, name="targets", low=-a, high=a,
            start=self.cfg.start, min_start_distance=r_touch,
        )
        if self.has_waypoints:
            self.waypoints = validate_layout(
                MASSPOINT_WAYPOINTS if waypoints is None else waypoints, name="waypoints",
                low=-a, high=a, start=self.cfg.start, min_start_distance=0.0,
            )
        elif waypoints is not None:
            raise ValueError("waypoints are only used by the trajectory task (MassPointTraj-v0)")
        else:
            self.waypoints = np.zeros((0, 2))
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.action_space = spaces.Box(-1.0, 1.0, (self.cfg.act_dim,), np.float32)
        self.observation_space = spaces.Box(-a, a, (2,), np.float32)
        self._pos = None
        self._heading = None
        self._t = 0
        self._path = []

    def _info(self, dist, hit_wall):
        touched = int(np.argmin(dist)) if dist.min() ** 2 <= self.cfg.r_touch**2 else -1
        info = {"dist_targets": dist.astype(np.float64), "touched_target": touched,
                "hit_wall": bool(hit_wall), "t": self._t}
        if self.has_waypoints:
            info["dist_waypoints"] = np.linalg.norm(self.waypoints - self._pos[0], axis=1)
        return info

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        pos, heading = start_states(self.cfg, 1, self.np_random)
        self._pos, self._heading, self._t = pos, heading, 0
        self._ended = False
        self._path = [pos[0].copy()]
        dist = np.linalg.norm(self.targets - pos[0], axis=1)
        return pos[0].astype(np.float32), self._info(dist, False)

    def step(self, action):
        if self._pos is None:
            raise RuntimeError("call reset() before step()")
        if self._ended:
            raise RuntimeError("the episode has ended: call reset() before step()")
        a = check_action(action, self.cfg.act_dim)
        self._pos, self._heading, hit_wall, touched = step(
            self.cfg, self.targets, self._pos, self._heading, a[None]
        )
        self._t += 1
        self._path.append(self._pos[0].copy())
        terminated = bool(hit_wall[0] or touched[0])
        truncated = (not terminated) and self._t >= self.cfg.max_steps
        self._ended = terminated or truncated
        dist = np.linalg.norm(self.targets - self._pos[0], axis=1)
        return self._pos[0].astype(np.float32), 0.0, terminated, truncated, self._info(dist, hit_wall[0])

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from goalmap.envs.drawing import render_arena_rgb  # matplotlib only when rendering

        return render_arena_rgb(self, np.asarray(self._path))


class MassPointTrajEnv(MassPointGoalEnv):
    """
    ## Description
    MassPoint (see ``MassPointGoalEnv``) with two waypoints added to the five
    targets, for the trajectory task: an instruction reads "pass waypoint j,
    then reach target i". Waypoints never end an episode.

    ## Action Space
    As ``MassPointGoalEnv``.

    ## Observation Space
    As ``MassPointGoalEnv``.

    ## Rewards
    None (always ``0.0``).

    ## Starting State
    As ``MassPointGoalEnv``.

    ## Episode End
    As ``MassPointGoalEnv``: a wall, a target (not a waypoint), or the step limit.

    ## Arguments
    | Parameter | Default | Description |
    |---|---|---|
    | `targets` | `None` | `(k, 2)` target positions; `None` for the default five |
    | `action_space` | `"default"` | `"default"` (turn) or `"alt"` (turn, speed) |
    | `speed` | `0.05` | distance per step |
    | `theta_max` | `0.39269908169872414` | largest turn per step (pi/8) |
    | `max_steps` | `50` | step limit |
    | `r_touch` | `0.05` | touch radius of a target |
    | `start_noise` | `0.0` | half-width of the start noise |
    | `render_mode` | `None` | `None` or `"rgb_array"` |
    | `waypoints` | `None` | `(m, 2)` waypoint positions; `None` for the default two |

    ## Version History
    - v0: first version.
    """

    has_waypoints = True


def config_from_kwargs(**kwargs) -> MassPointConfig:
    """A :class:`MassPointConfig` with the given fields replaced."""
    return replace(MassPointConfig(), **kwargs)
