"""Scripted demonstrators: stand-ins for the paper's human demonstrations.

A demonstrator steers towards a sequence of aim points (a jittered waypoint,
then the target) with the arena's own feedback law (its record's
:attr:`~goalmap.envs.Environment.demonstrator`), and adds Gaussian noise to
every action: it is imperfect on purpose, as a person would be. It reads the
simulator's state (heading, joint velocities) to steer, which is fine for a
stand-in for a person. It records its actions, which only the behaviour
cloning baseline may use; the method of the paper sees only the observations.

Every constant here is ours (the book, chapter 1); how imperfect a
demonstrator is lives in :class:`goalmap.envs.DemoConfig`.

A demonstrator is a record (:class:`Demonstrator`): its steering law, its
imperfection and its constants. Each arena's own is made from its record
(:meth:`Demonstrator.of`) and found under the arena's name; others, for the
same arenas, are registered with :func:`register_demonstrator` and chosen
with ``make_task(..., demonstrator=NAME)``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from goalmap.core.plugins import note_registration
from goalmap.core.trajectories import Demos, pad_after_end
from goalmap.envs import DemoConfig, Environment, environment_names, get_environment

__all__ = ["DemoConfig", "Demonstrator", "demonstrate", "demonstrate_one", "demonstrator_names", "get_demonstrator",
           "register_demonstrator", "unregister_demonstrator"]


@dataclass(frozen=True)
class Demonstrator:
    """A scripted demonstrator of one arena (see the module docstring)."""

    name: str
    """Its name (an arena's own demonstrator is named after the arena)."""
    arena: str
    """The arena it demonstrates in (an environment's name)."""
    steer: Callable
    """``steer(env, kind, waypoint, target) -> act``, with ``act(env, aim, t) -> action``: how it steers in the
    unwrapped ``env`` towards ``aim`` at step ``t`` (an arena's :attr:`~goalmap.envs.Environment.demonstrator`)."""
    config: DemoConfig | dict
    """How imperfect it is: one :class:`DemoConfig`, or one per kind of task."""
    settings: dict = field(default_factory=dict)
    """Its constants beyond :attr:`config`, JSON-ready: recorded with every result (a run's id changes with them)."""
    description: str = ""
    """One line: what it does."""
    retries: int = 0
    """How many times a demonstration that misses (its score above the arena's success threshold) is redone, as
    a person discards a failed try; the last try is kept whatever it scores. ``Demos.tries`` counts them."""
    draws: bool = False
    """Whether it varies from one demonstration to the next by draws of its own: ``steer`` then takes the
    demonstrations' random generator as a fifth argument, ``steer(env, kind, waypoint, target, rng)``."""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"a demonstrator needs a name, got {self.name!r}")
        if not callable(self.steer):
            raise TypeError(f"steer of demonstrator {self.name!r} must be callable")
        configs = self.config.values() if isinstance(self.config, dict) else [self.config]
        if not all(isinstance(c, DemoConfig) for c in configs):
            raise TypeError(f"config of demonstrator {self.name!r} must be a DemoConfig or a dict of them per kind")

    @classmethod
    def of(cls, environment: Environment) -> "Demonstrator":
        """The arena's own demonstrator, from its record."""
        return cls(name=environment.name, arena=environment.name, steer=environment.demonstrator,
                   config=environment.demo_config, settings=dict(environment.demonstrator_settings),
                   draws=environment.demonstrator_draws)

    def config_for(self, kind: str) -> DemoConfig:
        """Its imperfection on tasks of ``kind``."""
        return self.config[kind] if isinstance(self.config, dict) else self.config

    def identity(self, kind: str) -> dict:
        """What a run records of it on tasks of ``kind`` (an arena's own: its config and settings; another
        also its name)."""
        own = {} if self.name == self.arena else {"name": self.name}
        return {**asdict(self.config_for(kind)), **self.settings, **own}


_REGISTRY: dict[str, Demonstrator] = {}


def register_demonstrator(demonstrator: Demonstrator, *, replace: bool = False) -> Demonstrator:
    """Add a demonstrator of a registered arena; returns it. Its name may not be an arena's (each arena's
    own demonstrator has that name)."""
    if not isinstance(demonstrator, Demonstrator):
        raise TypeError(f"demonstrator must be a Demonstrator, got {type(demonstrator).__name__}")
    get_environment(demonstrator.arena)  # a clear error for an unknown arena
    if demonstrator.name in environment_names():
        raise ValueError(f"{demonstrator.name!r} is an arena's name: its own demonstrator has it")
    if demonstrator.name in _REGISTRY and _REGISTRY[demonstrator.name] is not demonstrator and not replace:
        raise ValueError(f"a demonstrator named {demonstrator.name!r} is already registered")
    _REGISTRY[demonstrator.name] = demonstrator
    note_registration()  # the module that registered it: a sweep's workers import it
    return demonstrator


def unregister_demonstrator(name: str) -> Demonstrator:
    """Remove the registered demonstrator ``name``; returns its record."""
    if name not in _REGISTRY:
        raise ValueError(f"no registered demonstrator {name!r} (registered: {tuple(_REGISTRY)})")
    return _REGISTRY.pop(name)


def get_demonstrator(name: str) -> Demonstrator:
    """The demonstrator ``name``: a registered one, or an arena's own (named after the arena)."""
    if name in _REGISTRY:
        return _REGISTRY[name]
    if name in environment_names():
        return Demonstrator.of(get_environment(name))
    raise ValueError(f"demonstrator must be one of {demonstrator_names()}, got {name!r}")


def demonstrator_names(arena: str | None = None) -> tuple:
    """Every demonstrator's name (of ``arena`` only, if given): the arenas' own, then the registered ones."""
    names = [*environment_names(), *_REGISTRY]
    return tuple(n for n in names if arena is None or get_demonstrator(n).arena == arena)


def demonstrate_one(env, act, aims: list[np.ndarray], cfg: DemoConfig, rng, seed: int, position=None,
                    seen: list | None = None):
    """One demonstration: positions ``(T + 1, 2)`` and actions ``(T, act_dim)``.

    ``act(env, aim, t)`` is the arena's steering law for this instruction
    (from its record's ``demonstrator``); ``aims`` are the points aimed at in
    turn, the next one once the agent is within ``cfg.switch_radius``.
    ``position(obs)``: the position in an observation (``None``: the observation is one); ``seen``, if given,
    receives the observations themselves.
    """
    where = (lambda o: o) if position is None else position
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    observations, actions = [where(obs)], []
    if seen is not None:
        seen.append(obs)
    k = 0
    while True:
        a = np.asarray(act(u, aims[k], len(actions)))
        a = np.clip(a + rng.normal(0.0, cfg.action_noise, size=a.shape), -1.0, 1.0)
        obs, _, terminated, truncated, _ = env.step(a.astype(np.float32))
        observations.append(where(obs))
        actions.append(a.astype(np.float32))
        if seen is not None:
            seen.append(obs)
        if k < len(aims) - 1 and np.linalg.norm(observations[-1] - aims[k]) <= cfg.switch_radius:
            k += 1
        if terminated or truncated:
            break
    return np.asarray(observations, dtype=np.float32), np.asarray(actions, dtype=np.float32)


def demonstrate(demonstrator: Demonstrator, env, kind: str, instructions, cfg: DemoConfig, rng,
                *, max_steps: int, act_dim: int, position=None) -> Demos:
    """Demonstrations of ``instructions``, a list of ``(index, waypoint or None, target)``, by ``demonstrator``.

    ``env`` is a Gymnasium environment of the demonstrator's arena for tasks
    of ``kind``; every random draw comes from ``rng``, in row order. ``position(obs)``: the position in an
    observation (:attr:`goalmap.envs.Environment.position`; ``None``: the observation is one).
    """
    n, T = len(instructions), max_steps
    obs = np.zeros((n, T + 1, 2), np.float32)
    actions = np.zeros((n, T, act_dim), np.float32)
    lengths = np.zeros(n, np.int64)
    idx = np.array([k for k, _, _ in instructions], dtype=np.int64)
    observed = None if position is None else np.zeros((n, T + 1, env.observation_space.shape[0]), np.float32)
    tries = np.ones(n, np.int64)
    threshold = get_environment(demonstrator.arena).success_threshold if demonstrator.retries else None
    for row, (_, way, tgt) in enumerate(instructions):
        aims = [tgt + rng.uniform(-cfg.target_jitter, cfg.target_jitter, 2)]
        if way is not None:
            aims.insert(0, way + rng.uniform(-cfg.waypoint_jitter, cfg.waypoint_jitter, 2))
        for attempt in range(demonstrator.retries + 1):
            extra = (rng,) if demonstrator.draws else ()
            act = demonstrator.steer(env.unwrapped, kind, way, tgt, *extra)
            seen = None if observed is None else []
            o, a = demonstrate_one(env, act, aims, cfg, rng, seed=int(rng.integers(2**31)), position=position,
                                   seen=seen)
            tries[row] = attempt + 1
            if attempt == demonstrator.retries or _followed(o, way, tgt, threshold):
                break
        L = len(a)
        obs[row, : L + 1], actions[row, :L], lengths[row] = o, a, L
        if observed is not None:
            observed[row, : L + 1] = np.asarray(seen, dtype=np.float32)
    pad_after_end(obs, lengths)
    if observed is not None:
        pad_after_end(observed, lengths)
    return Demos(obs, lengths, idx, actions, observed=observed, tries=tries)


def _followed(obs, waypoint, target, threshold) -> bool:
    """Whether one demonstration's positions ``(L + 1, 2)`` follow its instruction within ``threshold``."""
    from goalmap.core import metrics

    L = np.array([len(obs) - 1])
    if waypoint is None:
        score = metrics.goal_score(obs[None], L, np.asarray(target, dtype=np.float64)[None])
    else:
        score = metrics.traj_score(obs[None], L, np.asarray(waypoint, dtype=np.float64)[None],
                                   np.asarray(target, dtype=np.float64)[None])
    return bool(score[0] <= threshold)
