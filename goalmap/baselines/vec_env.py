"""PPO's environments, stepped together: ``n`` :class:`~goalmap.baselines.wrapper.InstructionEnv` in one.

Stable-Baselines3's ``DummyVecEnv`` steps one Gymnasium environment after the
other, each with its own checks, info dictionary and deep copy of it; at the
few microseconds the arenas' physics take, that bookkeeping is most of an
environment step. :class:`InstructionVecEnv` holds the ``n`` episodes as
arrays and steps them through the arena's batched stepper
(:attr:`goalmap.envs.Environment.stepper`, the physics of
:attr:`~goalmap.envs.Environment.rollout`).

It is the same environment, not an approximation: given the same seeds, it
returns what ``DummyVecEnv([InstructionEnv(task, ...)] * n)`` returns, bit for
bit (observations, rewards, ends and terminal observations; instructions
drawn from each row's own generator, seeded as Gymnasium seeds an
environment's), so a PPO run trained on it is the run trained on
``DummyVecEnv`` (``tests/test_baselines.py``). Its infos hold only what
Stable-Baselines3 reads (``terminal_observation``, ``TimeLimit.truncated``).
"""

from __future__ import annotations

import math
from contextlib import contextmanager

import numpy as np
import torch
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from goalmap.baselines.wrapper import EpisodeReward, InstructionEnv
from goalmap.tasks import Task


def batched(task: Task) -> bool:
    """Whether :class:`InstructionVecEnv` can step ``task``: its arena has a stepper, no start noise, and its
    controllers observe the position only."""
    return (task.environment.stepper is not None and not task.cfg.start_noise > 0
            and task.controller_dim == task.obs_dim and task.environment.position is None)


class InstructionVecEnv(VecEnv):
    """``n_envs`` :class:`~goalmap.baselines.wrapper.InstructionEnv` of ``task``, as one ``VecEnv``.

    The arguments after ``n_envs`` are :class:`~goalmap.baselines.wrapper.InstructionEnv`'s. Episodes
    draw their instruction from their row's generator; reset options are not taken (PPO passes none).
    """

    def __init__(self, task: Task, n_envs: int, *, code_dim: int | None = None, charge_remaining: bool = True,
                 scale_by_horizon: bool = True, remaining_route: bool = True, reward: str = "dense",
                 gamma: float = 0.99):
        if not batched(task):
            raise ValueError(f"task {task.name!r} cannot be stepped in a batch (its arena has no stepper, or "
                             "its start is noisy): use DummyVecEnv")
        template = InstructionEnv(task, code_dim=code_dim, charge_remaining=charge_remaining,
                                  scale_by_horizon=scale_by_horizon, remaining_route=remaining_route, reward=reward,
                                  gamma=gamma)
        self.render_mode = None
        super().__init__(int(n_envs), template.observation_space, template.action_space)
        inner = template.env
        self.stepper = task.environment.stepper(inner.cfg, inner.targets, self.num_envs)
        self.act_dim = int(template.action_space.shape[0])
        self._n_instructions = task.n_instructions
        self._way, self._tgt, self._leg = template._way, template._tgt, template._leg
        self._codes, self._T, self._scale = template._codes, template._T, template.scale
        self._is_traj, self._r_touch = template._is_traj, template._r_touch
        self._charge, self._route = template.charge_remaining, template.remaining_route
        n = self.num_envs
        self._rngs = [None] * n
        self._instruction = np.zeros(n, dtype=np.int64)
        self._t = np.zeros(n, dtype=np.int64)
        self._passed = np.zeros(n, dtype=bool)
        self._obs = np.zeros((n, *self.observation_space.shape), dtype=np.float32)
        self._rules = [EpisodeReward(template) for _ in range(n)]  # each row's episode, as InstructionEnv's
        self._actions = None
        template.close()

    # -- one row, as InstructionEnv -----------------------------------------------------------
    def _start(self, i: int, seed=None) -> None:
        if seed is not None or self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random(seed)  # as gym.Env.reset(seed=...)
        self._instruction[i] = int(self._rngs[i].integers(self._n_instructions))
        self._t[i], self._passed[i] = 0, False
        self._obs[i, 2:-1] = self._codes[self._instruction[i]]
        self._obs[i, -1] = 0.0

    def reset(self):
        rows = np.arange(self.num_envs)
        for i in rows:
            self._start(i, self._seeds[i])
        self._obs[:, :2] = self.stepper.reset(rows)
        for i in rows:
            self._rules[i].start(self._instruction[i], self._obs[i, :2])
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        a = np.asarray(self._actions, dtype=np.float64).reshape(self.num_envs, self.act_dim)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"actions must be finite, got {a.tolist()}")
        pos, ended = self.stepper.step(np.clip(a, -1.0, 1.0))
        self._t += 1
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos = [{} for _ in range(self.num_envs)]
        for i in range(self.num_envs):
            done = bool(ended[i]) or self._t[i] >= self._T
            rewards[i], _, self._passed[i] = self._rules[i].step(pos[i], int(self._t[i]), done)
            dones[i] = done
            infos[i]["TimeLimit.truncated"] = False
        self._obs[:, :2] = pos
        self._obs[:, -1] = self._t / self._T
        rows = np.flatnonzero(dones)
        if len(rows):
            for i in rows:
                infos[i]["terminal_observation"] = self._obs[i].copy()
                self._start(i)
            self._obs[rows, :2] = self.stepper.reset(rows)
            for i in rows:
                self._rules[i].start(self._instruction[i], self._obs[i, :2])
        return self._obs.copy(), rewards, dones, infos

    # -- the rest of the VecEnv interface -----------------------------------------------------
    def close(self) -> None:
        pass

    def get_attr(self, attr_name, indices=None):
        if attr_name == "render_mode":
            return [None] * len(self._indices(indices))
        raise AttributeError(f"InstructionVecEnv has no per-environment attribute {attr_name!r}")

    def set_attr(self, attr_name, value, indices=None) -> None:
        raise AttributeError(f"InstructionVecEnv cannot set {attr_name!r}")

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        raise AttributeError(f"InstructionVecEnv has no per-environment method {method_name!r}")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._indices(indices))

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices


def fast_stepping() -> bool:
    """Whether PPO steps its environments as one (off inside :func:`reference_stepping`)."""
    return _FAST["on"]


_FAST = {"on": True}


@contextmanager
def reference_stepping():
    """Train, for the block, as before the speed-ups below (the baseline of
    ``benchmarks/ppo_stepping.py`` and of the tests that show they change nothing): one Gymnasium
    environment at a time through ``DummyVecEnv``, torch's distributions checking their arguments, and
    Stable-Baselines3's own policy functions.

    The speed-ups, on by default: :class:`InstructionVecEnv` steps the environments as one, the
    policy's Gaussian skips the argument checks it makes at every step, and the policy runs through
    :func:`goalmap.baselines.lean.lean_policy`. A run trained either way is the same run, bit for bit
    (``tests/test_baselines.py``); ``benchmarks/ppo_stepping.py`` measures the gain.
    """
    previous = _FAST["on"]
    _FAST["on"] = False
    try:
        yield
    finally:
        _FAST["on"] = previous


@contextmanager
def unchecked_distributions():
    """torch's distributions without their argument checks, for the block (see :func:`reference_stepping`)."""
    previous = torch.distributions.Distribution._validate_args
    torch.distributions.Distribution.set_default_validate_args(not _FAST["on"] and previous)
    try:
        yield
    finally:
        torch.distributions.Distribution.set_default_validate_args(previous)


__all__ = ["InstructionVecEnv", "batched", "fast_stepping", "reference_stepping", "unchecked_distributions"]
