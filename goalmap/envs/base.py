"""What the rest of goalmap knows about an environment: one record per arena, in one registry.

An arena (MassPoint, Reacher, or one of yours) is a Gymnasium environment
class for each kind of task (``"goal"``: reach a target; ``"traj"``: pass a
waypoint, then reach a target) plus an :class:`Environment` record: its
bounds and default layout, its success threshold, how to roll out a
population of controllers at once, how a scripted demonstrator steers in it,
how to draw it, and its budgets per profile. Register the record with
:func:`register_environment`; ``make_task(f"{name}-goal")`` then works, and
so do exploration, the follower, the baselines, the experiments and the
figures. Nothing outside ``goalmap.envs`` branches on an arena's name.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from gymnasium.envs.registration import register, registry

from goalmap.core.plugins import note_registration

KINDS = ("goal", "traj")
"""The two kinds of task: reach a target, or pass a waypoint and then reach a target."""
ACTION_SPACES = ("default", "alt")
"""Every arena has its default action space and a new one (``"alt"``, experiment E3)."""


def check_action(action, act_dim: int) -> np.ndarray:
    """Validate one action: a finite array of shape ``(act_dim,)``; return it clipped to [-1, 1]."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (act_dim,):
        raise ValueError(f"action must have shape ({act_dim},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {a.tolist()}")
    return np.clip(a, -1.0, 1.0)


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


@dataclass(frozen=True)
class Budgets:
    """The budgets of one arena on one profile (environment steps; ours)."""

    explore_steps: dict
    """GEP budget of the chapters' exploration runs (chapters 2 to 4), per kind of task."""
    curve_steps: int
    """GEP budget of chapter 2's exploration curves (GEP against random, the noise, the phase)."""
    ppo_steps: int
    """PPO training budget of chapter 5's learning curves (goal task)."""


@dataclass(frozen=True)
class Environment:
    """Everything the library needs to know about one arena (see the module docstring)."""

    name: str
    """Short lower-case name: the first half of the task names (``masspoint`` in ``masspoint-goal``)."""
    env_ids: dict
    """Gymnasium id per kind of task (``"goal"``, ``"traj"``), registered by :func:`register_environment`."""
    entry_points: dict
    """The environment class per kind (a class or a ``"module:Class"`` string), as Gymnasium registers it."""
    half_width: float
    """Observations lie in ``[-half_width, half_width]^2``: the goal and observation bounds."""
    start: tuple
    """The observation at the start of an episode (without start noise)."""
    touch_radius: float
    """Default touch radius of a target: closer than this ends the episode."""
    default_targets: np.ndarray
    """``(k, 2)`` default target positions."""
    default_waypoints: np.ndarray
    """``(m, 2)`` default waypoint positions (trajectory task)."""
    success_threshold: float
    """An instruction is followed when the metric is at most this (``eps``; ours)."""
    obs_scale: float
    """Multiplier of the observations fed to controllers, so that they span about ``[-1, 1]`` (ours)."""
    rollout: Callable
    """``rollout(cfg, targets, policy, params, rng) -> (obs, lengths)``: a population at once, batched;
    ``cfg`` is the environment's own config (``env.unwrapped.cfg``)."""
    demonstrator: Callable
    """``demonstrator(env, kind, waypoint, target) -> act``, with ``act(env, aim, t) -> action``:
    how a scripted demonstrator steers in the unwrapped ``env`` towards ``aim`` at step ``t``."""
    demo_config: DemoConfig | dict
    """How imperfect the arena's demonstrator is: one :class:`DemoConfig`, or one per kind of task."""
    draw: Callable
    """``draw(ax, cfg) -> start``: the arena's fixed parts (walls, the arm) into a Matplotlib axis;
    returns the start position. Targets, waypoints and instructions are drawn by
    :func:`goalmap.envs.drawing.draw_arena`."""
    ticks: tuple
    """Axis ticks of the arena figures."""
    margin: float
    """Room around the arena in its figures, as a fraction of ``half_width``."""
    budgets: dict
    """:class:`Budgets` per profile name (``"quick"``, ``"full"``)."""
    demonstrator_settings: dict = field(default_factory=dict)
    """The constants of the demonstrator beyond :attr:`demo_config` (gains, planner), JSON-ready:
    recorded with every result, so that a changed demonstrator makes new runs."""
    disc: bool = False
    """Whether the reachable observations fill the disc of radius ``half_width`` (an arm's reach)
    rather than the whole square; figures blank what lies outside."""
    ppo: dict = field(default_factory=dict)
    """PPO hyperparameters for this arena (``goalmap.baselines.ppo.PPOConfig`` fields; empty:
    Stable-Baselines3's defaults), with ``source`` saying where they come from."""
    description: str = ""
    """One line for tables: what the arena is."""
    alt_action_space: dict = field(default_factory=dict)
    """What the new action space (``"alt"``, experiment E3) is, JSON-ready: recorded with E3's runs, so
    that a changed new space makes new runs."""
    stepper: Callable | None = None
    """``stepper(cfg, targets, n)``: ``n`` episodes stepped together, exactly as ``n`` of the arena's
    environments would step them (``None``: the arena has none). The object has ``reset(rows) -> obs``
    (``(len(rows), 2)`` float32: those rows start again) and ``step(actions) -> (obs, ended)`` (actions
    ``(n, act_dim)`` clipped to [-1, 1]; ``ended``: the environment's own termination, not the step limit).
    PPO's batched environments (:class:`goalmap.baselines.vec_env.InstructionVecEnv`) step through it."""
    position: Callable | None = None
    """``position(obs) -> (..., 2)``: where the agent is, from what its controller observes (the arena's
    observation, ``(..., controller_dim)``). Trajectories, goals, the metric and the follower see positions;
    controllers see the whole observation (a ball's velocity, say). ``None``: the observation is the position."""
    bounds: tuple | None = None
    """``(low, high)`` of positions, one value per axis (``None``: the square of :attr:`half_width`, read from
    the environment's observation space)."""
    sample_goals: Callable | None = None
    """``sample_goals(rng, n) -> (n, 2)`` positions where the agent can be, for GEP's goals (``None``: uniform in
    :attr:`bounds`); on trajectory tasks each half of a goal is drawn so."""
    budget_scale: int = 1
    """Experiments' step budgets are multiplied by it on this arena (an arena of long episodes needs more
    steps for as many trajectories): fields of an experiment's config marked ``metadata={"steps": True}``."""
    strict_threshold: float | None = None
    """A stricter threshold than :attr:`success_threshold`, reported beside it where a benchmark's own radius is
    wide (``None``: none)."""
    demonstrator_draws: bool = False
    """Whether :attr:`demonstrator` varies from one demonstration to the next by draws of its own: it then takes
    the demonstrations' random generator as a fifth argument (:attr:`goalmap.envs.demonstrators.Demonstrator.draws`)."""

    def position_of(self, obs) -> np.ndarray:
        """The positions of observations ``obs`` (:attr:`position`)."""
        return obs if self.position is None else self.position(obs)

    @property
    def limits(self) -> tuple[float, float]:
        """The ``(low, high)`` axis limits that show the whole arena."""
        return -(1 + self.margin) * self.half_width, (1 + self.margin) * self.half_width

    @property
    def task_names(self) -> tuple:
        """The names of this arena's tasks: ``<name>-goal``, ``<name>-traj``."""
        return tuple(f"{self.name}-{kind}" for kind in self.env_ids)


_REGISTRY: dict[str, Environment] = {}

#: Arenas that come with goalmap but are registered only once asked for by name (``make_task("pointmaze-goal")``):
#: their modules need an optional extra, and the book's experiments run over the registered arenas only.
#: Name -> the module whose ``register()`` registers it.
OPTIONAL_ENVIRONMENTS = {"pointmaze": "goalmap.envs.pointmaze", "pointmaze_medium": "goalmap.envs.pointmaze"}


def load_optional(name: str) -> None:
    """Register the optional arena ``name`` (an arena's or a task's name; :data:`OPTIONAL_ENVIRONMENTS`) unless it
    is registered already; any other name is left alone. Its module raises ``ImportError`` naming its extra."""
    arena = name if name in OPTIONAL_ENVIRONMENTS else str(name).rpartition("-")[0]
    if arena in OPTIONAL_ENVIRONMENTS and arena not in _REGISTRY:
        import importlib

        importlib.import_module(OPTIONAL_ENVIRONMENTS[arena]).register()


def optional_task_names() -> tuple:
    """The task names of the optional arenas (:data:`OPTIONAL_ENVIRONMENTS`), registered or not."""
    return tuple(f"{name}-{kind}" for name in OPTIONAL_ENVIRONMENTS for kind in KINDS)


def register_environment(env: Environment, *, replace: bool = False) -> Environment:
    """Add ``env`` to the registry and its classes to Gymnasium; return it.

    ``replace=True`` lets a record of the same name be registered again (a
    notebook re-run); otherwise a second record of one name is an error.

    Each id is registered with ``max_episode_steps=None``, so ``gym.spec(id).max_episode_steps`` is ``None``:
    an episode's step limit is an argument of the environment (``max_steps``; MassPoint's 50, the Reacher's 15),
    which ends its own episodes, so a ``TimeLimit`` fixed at registration would repeat the default and cut
    short a longer episode (``gym.make(id, max_steps=100)`` would stop at 50). The limit of an environment
    is ``env.unwrapped.cfg.max_steps``, a task's ``task.max_steps``.
    """
    if not isinstance(env, Environment):
        raise TypeError(f"env must be a goalmap.envs.Environment, got {type(env).__name__}")
    if not env.name or "-" in env.name or env.name != env.name.lower():
        raise ValueError(f"an environment's name must be lower case without '-', got {env.name!r}")
    if set(env.env_ids) - set(KINDS) or not env.env_ids or set(env.env_ids) != set(env.entry_points):
        raise ValueError(f"env_ids and entry_points must have the same keys among {KINDS}, got "
                         f"{sorted(env.env_ids)} and {sorted(env.entry_points)}")
    if isinstance(env.budget_scale, bool) or not isinstance(env.budget_scale, int) or env.budget_scale < 1:
        raise ValueError(f"budget_scale of {env.name!r} must be an int >= 1, got {env.budget_scale!r}")
    if env.name in _REGISTRY and not replace and _REGISTRY[env.name] is not env:
        raise ValueError(f"an environment named {env.name!r} is already registered")
    for kind, env_id in env.env_ids.items():
        if env_id in registry and replace:
            del registry[env_id]
        if env_id not in registry:
            # The environments end their own episodes (step limit included): no TimeLimit wrapper (see above).
            register(id=env_id, entry_point=env.entry_points[kind], max_episode_steps=None)
    _REGISTRY[env.name] = env
    note_registration()  # the module that registered it: a sweep's workers import it
    return env


def unregister_environment(name: str) -> Environment:
    """Remove the environment ``name`` from the registry and its ids from Gymnasium; returns its record."""
    env = get_environment(name)
    for env_id in env.env_ids.values():
        registry.pop(env_id, None)
    return _REGISTRY.pop(name)


def get_environment(name: str) -> Environment:
    """The registered environment ``name`` (an arena name such as ``masspoint``; an optional arena is registered
    on first use, :func:`load_optional`)."""
    if isinstance(name, str):
        load_optional(name)
    if name not in _REGISTRY:
        raise ValueError(f"environment must be one of {tuple(_REGISTRY)}, got {name!r}")
    return _REGISTRY[name]


def environment_names() -> tuple:
    """The names of the registered environments, in registration order."""
    return tuple(_REGISTRY)


def split_task_name(task_name: str) -> tuple[str, str]:
    """``"masspoint-goal"`` -> ``("masspoint", "goal")``: the arena and the kind of a task's name (the one place
    that reads a task's name)."""
    arena, _, kind = str(task_name).rpartition("-")
    if not arena or kind not in KINDS:
        raise ValueError(f"a task's name is <arena>-<kind> with a kind among {KINDS}, got {task_name!r}")
    return arena, kind


def task_names(*, optional: bool = False) -> tuple:
    """Every task name of every registered environment, environment by environment, but those of the optional
    arenas (:data:`OPTIONAL_ENVIRONMENTS`): the tasks the book's experiments run over, whether or not a
    PointMaze task was made in this process. ``optional=True``: the optional arenas registered so far too."""
    return tuple(t for env in _REGISTRY.values() if optional or env.name not in OPTIONAL_ENVIRONMENTS
                 for t in env.task_names)
