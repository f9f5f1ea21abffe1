"""An arena from an environment no one here wrote: :func:`from_gymnasium` wraps a Gymnasium environment.

The wrapped environment keeps its own physics and observations; the adapter
gives it what goalmap asks of an arena: a Gymnasium class per kind of task
(``targets=``, ``waypoints=``, ``action_space=``, ``start_noise=``; actions in
``[-1, 1]`` mapped onto the environment's own box; episodes of a fixed
number of steps from a fixed start), a batched rollout, a drawing and a
record (:class:`~goalmap.envs.Environment`). What it needs to know is only
what differs from one benchmark to another:

- ``make()``: a new environment of the benchmark (``gym.make(...)``);
- ``observe(obs)``: what the controllers see, as a flat array (a maze ball's
  position and velocity, say; default the observation itself);
- ``position(observed)``: where the agent is in it (the first two entries by
  default): trajectories, goals and the metric are positions;
- the layout (``targets``, ``waypoints``), ``bounds`` of positions, the
  episode length, the success threshold and a demonstrator
  (``demonstrator(env, kind, waypoint, target) -> act(env, aim, t)``, reading
  ``env.observed``, the last observation).

Optional: ``sample_goals(rng, n)`` (GEP's goals where the agent can be),
``free(positions)`` (where the agent can be: a layout elsewhere is refused),
``draw(ax, cfg)`` (walls), ``alt_action(a)`` (experiment E3's new action
space; without it the arena has none), ``budgets``, ``budget_scale``,
``strict_threshold`` (reported beside the success threshold),
``demonstrator_draws`` (a demonstrator that varies by draws of its own),
``title`` (of the Gymnasium ids) and ``ppo`` (``PPOConfig`` fields for the
arena: ``{"reward": "benchmark"}`` for a benchmark's own dense reward). Register the record with
:func:`~goalmap.envs.register_environment`; :mod:`goalmap.envs.pointmaze` is
one made so.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from goalmap.envs.base import Budgets, DemoConfig, Environment, check_action
from goalmap.envs.layouts import validate_layout

__all__ = ["AdaptedConfig", "from_gymnasium"]


@dataclass(frozen=True)
class AdaptedConfig:
    """The settings of an adapted arena's episodes (``env.unwrapped.cfg``)."""

    max_steps: int
    """Steps of an episode (the benchmark's own limit must not be shorter)."""
    action_space: str = "default"
    """``"default"``, or ``"alt"`` where the arena has a new action space."""
    start_noise: float = 0.0
    """0: every episode starts from the benchmark's reset with seed :attr:`reset_seed` (a fixed start); more:
    from the seed given to ``reset`` (the benchmark's own start noise)."""
    r_touch: float = 0.05
    """A waypoint counts as passed within this distance (the baselines' reward)."""
    reset_seed: int = 0
    """The seed of the fixed start."""


def _first_two(observed):
    return observed[..., :2]


def from_gymnasium(name: str, make: Callable, *, targets, max_steps: int, success_threshold: float, bounds,
                   demonstrator: Callable, waypoints=None, observe: Callable | None = None,
                   position: Callable | None = None, sample_goals: Callable | None = None,
                   draw: Callable | None = None, alt_action: Callable | None = None,
                   demo_config: DemoConfig | dict | None = None, budgets: dict | None = None,
                   budget_scale: int = 1, obs_scale: float = 1.0, r_touch: float = 0.05, reset_seed: int = 0,
                   description: str = "", demonstrator_settings: dict | None = None, free: Callable | None = None,
                   strict_threshold: float | None = None, demonstrator_draws: bool = False,
                   title: str | None = None, ppo: dict | None = None) -> Environment:
    """The record of an arena made from the Gymnasium environments ``make()`` builds (see the module docstring).

    Its Gymnasium ids are ``goalmap/<Title>Goal-v0`` (and ``...Traj-v0`` when ``waypoints`` are given); ``title``
    defaults to ``name`` in CamelCase (``point_maze`` -> ``PointMaze``).
    """
    observe = observe or (lambda o: np.asarray(o, dtype=np.float64).ravel())
    position = position or _first_two
    targets = np.asarray(targets, dtype=np.float64)
    default_waypoints = np.zeros((0, 2)) if waypoints is None else np.asarray(waypoints, dtype=np.float64)
    low, high = (np.asarray(b, dtype=np.float64).reshape(2) for b in bounds)

    class AdaptedEnv(gym.Env):
        metadata = {"render_modes": []}
        environment_name = name
        has_waypoints = False

        def __init__(self, targets=None, waypoints=None, action_space="default", start_noise=0.0):
            if action_space not in ("default", "alt") or (action_space == "alt" and alt_action is None):
                raise ValueError(f"action_space must be 'default'{' or alt' if alt_action else ''} for {name!r}, "
                                 f"got {action_space!r}")
            self.inner = make()
            self.cfg = AdaptedConfig(int(max_steps), action_space, float(start_noise), float(r_touch), reset_seed)
            self.targets = default_targets if targets is None else _check_points(targets, "targets")
            way = default_waypoints if waypoints is None else _check_points(waypoints, "waypoints")
            self.waypoints = np.asarray(way, dtype=np.float64).reshape(-1, 2)
            box = self.inner.action_space
            self._low, self._high = box.low.astype(np.float64), box.high.astype(np.float64)
            self.action_space = spaces.Box(-1.0, 1.0, box.shape, np.float32)
            first = observe(self.inner.reset(seed=reset_seed)[0])
            self.observation_space = spaces.Box(-np.inf, np.inf, first.shape, np.float32)
            self.observed, self._t = first.astype(np.float32), 0

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            start = seed if (self.cfg.start_noise > 0 and seed is not None) else self.cfg.reset_seed
            self.observed, self._t = observe(self.inner.reset(seed=start)[0]).astype(np.float32), 0
            return self.observed.copy(), {}

        def step(self, action):
            a = check_action(action, self.action_space.shape[0])
            if self.cfg.action_space == "alt":
                a = np.clip(alt_action(a), -1.0, 1.0)
            o, _, _, _, _ = self.inner.step(self._low + (a + 1.0) / 2.0 * (self._high - self._low))
            self.observed, self._t = observe(o).astype(np.float32), self._t + 1
            ended = self._t >= self.cfg.max_steps
            return self.observed.copy(), 0.0, ended, False, {"touched_target": -1}

        def close(self):
            self.inner.close()

    class AdaptedTrajEnv(AdaptedEnv):
        has_waypoints = True

    def _check_points(points, what):
        arr = validate_layout(points, name=what, low=float(low.min()), high=float(high.max()), start=(np.inf,) * 2,
                              min_start_distance=0.0)
        outside = (arr < low).any(axis=1) | (arr > high).any(axis=1)
        if free is not None:
            outside |= ~np.asarray(free(arr), dtype=bool)
        if outside.any():
            raise ValueError(f"{what} {arr[outside].tolist()} lie where the agent of {name!r} cannot be")
        return arr

    default_targets = _check_points(targets, "targets")
    if waypoints is not None:
        default_waypoints = _check_points(waypoints, "waypoints")
    pool: dict = {}  # one environment per process for the batched rollout

    def rollout(cfg, targets, policy, params, rng):
        env = pool.get(cfg) or pool.setdefault(cfg, AdaptedEnv(targets, None, cfg.action_space, cfg.start_noise))
        n, T = len(params), cfg.max_steps
        obs, lengths = np.zeros((n, T + 1, 2), np.float32), np.full(n, T, np.int64)
        for i in range(n):
            w = policy.unpack(params[i: i + 1])
            o, _ = env.reset(seed=None if rng is None else int(rng.integers(2**31)))
            obs[i, 0] = position(o)
            for t in range(T):
                o, *_ = env.step(policy.forward(w, o[None], t)[0])
                obs[i, t + 1] = position(o)
        return obs, lengths

    def draw_box(ax, cfg):
        from matplotlib import patches

        ax.add_patch(patches.Rectangle(tuple(low), *(high - low), fill=False, lw=2.5, gid="wall", zorder=1))
        return np.asarray(start, dtype=np.float64)

    probe = AdaptedEnv()
    start = tuple(float(x) for x in position(probe.observed))
    probe.close()
    kinds = {"goal": AdaptedEnv, **({} if waypoints is None else {"traj": AdaptedTrajEnv})}
    title = title or "".join(part.capitalize() for part in name.split("_"))
    half = float(np.max(np.abs(np.concatenate([low, high]))))
    return Environment(
        name=name, env_ids={k: f"goalmap/{title}{k.capitalize()}-v0" for k in kinds}, entry_points=kinds,
        half_width=half, start=start, touch_radius=float(r_touch), default_targets=targets,
        default_waypoints=default_waypoints, success_threshold=float(success_threshold), obs_scale=float(obs_scale),
        rollout=rollout, demonstrator=demonstrator, demo_config=demo_config or DemoConfig(),
        draw=draw or draw_box, ticks=tuple(np.round(np.linspace(-half, half, 3), 2)), margin=0.08,
        budgets=budgets or {p: Budgets(explore_steps={k: 20 * max_steps for k in kinds}, curve_steps=20 * max_steps,
                                       ppo_steps=20 * max_steps) for p in ("quick", "full")},
        demonstrator_settings=dict(demonstrator_settings or {}), description=description,
        position=position, bounds=(low, high), sample_goals=sample_goals, budget_scale=budget_scale,
        strict_threshold=None if strict_threshold is None else float(strict_threshold),
        demonstrator_draws=bool(demonstrator_draws), ppo=dict(ppo or {}),
    )
