"""Tasks: an environment, an instruction set, a metric, a demonstrator and a batched rollout.

A :class:`Task` is what every other part of goalmap takes: exploration rolls
out its controllers, the follower and the baselines learn from its
demonstrations and are scored by its metric (the README).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import gymnasium as gym
import numpy as np

from goalmap import metrics
from goalmap.demonstrators import DEMO_CONFIGS, DemoConfig, demonstrate_one, plan_reacher
from goalmap.envs import masspoint, reacher
from goalmap.policies import MLPPolicy

TASK_NAMES = ("masspoint-goal", "masspoint-traj", "reacher-goal", "reacher-traj")
INSTRUCTION_SETS = ("onehot", "random-binary")

#: Success thresholds ``eps`` on the metric (ours).
SUCCESS_THRESHOLD = {"masspoint": 0.1, "reacher": 0.02}
#: Policy input scale so that positions span about [-1, 1] (ours).
OBS_SCALE = {"masspoint": 1.0, "reacher": 1.0 / 0.21}
#: Size of the random binary codes of the unfamiliar instruction set (ours).
RANDOM_BINARY_DIM = 8


@dataclass
class Trajectories:
    """A batch of observation trajectories, padded after each end with the last observation."""

    obs: np.ndarray
    """``(n, max_steps + 1, obs_dim)`` float32 observations ``o_0 .. o_T``."""
    lengths: np.ndarray
    """``(n,)`` steps taken per row (``T``); ``obs[i, lengths[i]]`` is the last observation."""

    def __post_init__(self):
        self.obs = np.asarray(self.obs)
        self.lengths = np.asarray(self.lengths, dtype=np.int64)
        if self.obs.ndim != 3 or self.lengths.shape != (len(self.obs),):
            raise ValueError(
                f"obs must be (n, T + 1, d) and lengths (n,), got {self.obs.shape} and {self.lengths.shape}"
            )

    def __len__(self) -> int:
        return len(self.obs)

    @property
    def steps(self) -> int:
        """Environment steps spent on all rows."""
        return int(self.lengths.sum())

    @property
    def final(self) -> np.ndarray:
        """``o_T`` of every row."""
        return metrics.final_obs(self.obs, self.lengths)

    def subset(self, idx) -> "Trajectories":
        """The rows ``idx``."""
        return Trajectories(self.obs[idx], self.lengths[idx])


@dataclass
class Demos(Trajectories):
    """Demonstrations: trajectories plus their instructions and the demonstrator's actions."""

    instruction_indices: np.ndarray = field(default=None)
    """``(n,)`` index of the instruction each row demonstrates."""
    actions: np.ndarray = field(default=None)
    """``(n, max_steps, act_dim)`` actions, zero after the end. Only behaviour cloning reads them."""

    def subset(self, idx) -> "Demos":
        return Demos(self.obs[idx], self.lengths[idx], self.instruction_indices[idx], self.actions[idx])

    def trajectories(self) -> Trajectories:
        """The observations only: what the method of the paper is given."""
        return Trajectories(self.obs, self.lengths)


def _onehot_codes(arena_kind: str, n_targets: int, n_waypoints: int) -> np.ndarray:
    if arena_kind == "goal":
        return np.eye(n_targets, dtype=np.float32)
    eye_w, eye_t = np.eye(n_waypoints), np.eye(n_targets)
    return np.array([np.concatenate([eye_w[j], eye_t[i]]) for j in range(n_waypoints)
                     for i in range(n_targets)], dtype=np.float32)


def random_binary_codes(n: int, dim: int = RANDOM_BINARY_DIM, seed: int | None = 0) -> np.ndarray:
    """``n`` distinct, non-zero random binary codes of size ``dim``, in random order."""
    if n > 2**dim - 1:
        raise ValueError(f"cannot draw {n} distinct non-zero binary codes of size {dim}")
    rng = np.random.default_rng(0 if seed is None else seed)
    ints = rng.choice(np.arange(1, 2**dim), size=n, replace=False)
    return ((ints[:, None] >> np.arange(dim)[None]) & 1).astype(np.float32)


class Task:
    """An instruction-following task (see :func:`make_task`)."""

    def __init__(self, name, *, targets=None, waypoints=None, action_space="default",
                 instruction_set="onehot", seed=None):
        if not isinstance(name, str) or name not in TASK_NAMES:
            raise ValueError(f"name must be one of {TASK_NAMES}, got {name!r}")
        self.name = name
        self.arena, self.kind = name.split("-")
        self.seed = seed
        self.action_space = action_space
        env_name = {"masspoint": "MassPoint", "reacher": "Reacher"}[self.arena]
        self.env_id = f"goalmap/{env_name}{'Goal' if self.kind == 'goal' else 'Traj'}-v0"
        self.env_kwargs = {"targets": targets, "action_space": action_space}
        if self.kind == "traj":
            self.env_kwargs["waypoints"] = waypoints
        elif waypoints is not None:
            raise ValueError(f"waypoints are only used by trajectory tasks, not {name!r}")
        probe = self.make_env().unwrapped  # validates the layout and the action space
        self.targets = probe.targets
        self.waypoints = probe.waypoints
        self.cfg = probe.cfg
        self.max_steps = probe.cfg.max_steps
        self.obs_dim = 2
        self.act_dim = probe.action_space.shape[0]
        self.success_threshold = SUCCESS_THRESHOLD[self.arena]
        half = float(probe.observation_space.high[0])
        self.goal_dim = 2 if self.kind == "goal" else 4
        self.goal_bounds = (np.full(self.goal_dim, -half), np.full(self.goal_dim, half))
        self.policy = MLPPolicy(
            obs_dim=2, act_dim=self.act_dim, act_low=(-1.0,) * self.act_dim,
            act_high=(1.0,) * self.act_dim, horizon=self.max_steps, obs_scale=OBS_SCALE[self.arena],
        )
        # instruction k -> (waypoint index or -1, target index)
        nt, nw = len(self.targets), len(self.waypoints)
        if self.kind == "goal":
            self.instruction_waypoints = np.full(nt, -1)
            self.instruction_targets = np.arange(nt)
            self.meanings = [f"reach target {i}" for i in range(nt)]
        else:
            self.instruction_waypoints = np.repeat(np.arange(nw), nt)
            self.instruction_targets = np.tile(np.arange(nt), nw)
            self.meanings = [f"pass waypoint {j}, then reach target {i}"
                             for j, i in zip(self.instruction_waypoints, self.instruction_targets)]
        self.instruction_set = instruction_set
        self.instructions = self._codes(instruction_set, seed)
        self.demo_config: DemoConfig = DEMO_CONFIGS[self.arena]

    # -- instructions -----------------------------------------------------------------
    @property
    def n_instructions(self) -> int:
        return len(self.instruction_targets)

    @property
    def code_dim(self) -> int:
        return self.instructions.shape[1]

    def _codes(self, instruction_set, seed) -> np.ndarray:
        n = self.n_instructions
        if isinstance(instruction_set, str):
            if instruction_set == "onehot":
                return _onehot_codes(self.kind, len(self.targets), len(self.waypoints))
            if instruction_set == "random-binary":
                return random_binary_codes(n, seed=seed)
            raise ValueError(
                f"instruction_set must be one of {INSTRUCTION_SETS} or an array of codes, got {instruction_set!r}"
            )
        try:
            codes = np.array(instruction_set, dtype=np.float32)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"instruction_set must be a name or an array of codes, got {instruction_set!r}") from exc
        if codes.ndim != 2 or codes.shape[0] != n or codes.shape[1] < 1:
            raise ValueError(f"instruction_set must have shape ({n}, d): one code per instruction, got {codes.shape}")
        if not np.all(np.isfinite(codes)):
            raise ValueError("instruction_set must hold finite codes")
        if len(np.unique(codes, axis=0)) != n:
            raise ValueError("instruction_set must hold distinct codes, one per instruction")
        return codes

    def with_instructions(self, instruction_set, seed=None) -> "Task":
        """The same task with another instruction set (experiment E2)."""
        return Task(self.name, targets=self.targets, waypoints=self._waypoints_arg(),
                    action_space=self.action_space, instruction_set=instruction_set, seed=seed)

    def with_action_space(self, action_space) -> "Task":
        """The same task and instructions in another action space (experiment E3)."""
        return Task(self.name, targets=self.targets, waypoints=self._waypoints_arg(),
                    action_space=action_space, instruction_set=self.instructions, seed=self.seed)

    def _waypoints_arg(self):
        return self.waypoints if self.kind == "traj" else None

    def instruction_points(self, instruction_indices):
        """``(waypoints, targets)`` positions ``(n, 2)`` for each instruction index (waypoint NaN if none)."""
        idx = np.asarray(instruction_indices)
        tgt = self.targets[self.instruction_targets[idx]]
        if self.kind == "goal":
            return np.full_like(tgt, np.nan), tgt
        return self.waypoints[self.instruction_waypoints[idx]], tgt

    # -- environment ------------------------------------------------------------------
    def make_env(self, **overrides) -> gym.Env:
        """A new Gymnasium environment of this task."""
        return gym.make(self.env_id, **{**self.env_kwargs, **overrides})

    @cached_property
    def _pool(self):
        return reacher.ReacherPool() if self.arena == "reacher" else None

    @property
    def param_dim(self) -> int:
        """Parameters of one controller."""
        return self.policy.param_dim

    def rollout(self, params, *, seed=None) -> Trajectories:
        """Roll out every row of ``params`` (``(n, param_dim)``) at once."""
        params = np.asarray(params, dtype=np.float64)
        if params.ndim != 2 or params.shape[1] != self.param_dim:
            raise ValueError(f"params must have shape (n, {self.param_dim}), got {params.shape}")
        if not np.all(np.isfinite(params)):
            raise ValueError("params must be finite")
        rng = None if seed is None else np.random.default_rng(seed)
        if len(params) == 0:
            return Trajectories(np.zeros((0, self.max_steps + 1, 2), np.float32), np.zeros(0, np.int64))
        if self.arena == "masspoint":
            obs, lengths = masspoint.rollout(self.cfg, self.targets, self.policy, params, rng)
        else:
            obs, lengths = self._pool.rollout(self.cfg, self.targets, self.policy, params, rng)
        return Trajectories(obs, lengths)

    def rollout_env(self, params, *, seed=None) -> Trajectories:
        """Reference rollout: a plain loop over the Gymnasium environment, one row at a time."""
        params = np.asarray(params, dtype=np.float64)
        env = self.make_env()
        n, T = len(params), self.max_steps
        obs = np.zeros((n, T + 1, 2), np.float32)
        lengths = np.zeros(n, np.int64)
        for i in range(n):
            w = self.policy.unpack(params[i : i + 1])
            o, _ = env.reset(seed=None if seed is None else seed + i)
            obs[i, 0] = o
            for t in range(T):
                a = self.policy.forward(w, o[None], t)[0]
                o, _, term, trunc, _ = env.step(a)
                obs[i, t + 1] = o
                if term or trunc:
                    lengths[i] = t + 1
                    break
        env.close()
        masspoint.pad_after_end(obs, lengths)
        return Trajectories(obs, lengths)

    # -- goals and metric -------------------------------------------------------------
    def goals(self, trajectories: Trajectories) -> np.ndarray:
        """Behavioural features: ``o_T`` (goal task) or ``(o_mid, o_T)``, ``mid = floor(T / 2)`` (trajectory task)."""
        final = trajectories.final.astype(np.float64)
        if self.kind == "goal":
            return final
        mid = trajectories.obs[np.arange(len(trajectories)), trajectories.lengths // 2]
        return np.concatenate([mid.astype(np.float64), final], axis=1)

    def score(self, trajectories: Trajectories, instruction_indices) -> np.ndarray:
        """The metric of each row for its instruction (lower is better)."""
        idx = np.asarray(instruction_indices)
        if idx.shape != (len(trajectories),):
            raise ValueError(
                f"instruction_indices must have shape ({len(trajectories)},), got {idx.shape}"
            )
        if idx.size and (idx.min() < 0 or idx.max() >= self.n_instructions):
            raise ValueError(f"instruction_indices must lie in [0, {self.n_instructions}), got {idx}")
        way, tgt = self.instruction_points(idx)
        if self.kind == "goal":
            return metrics.goal_score(trajectories.obs, trajectories.lengths, tgt)
        return metrics.traj_score(trajectories.obs, trajectories.lengths, way, tgt)

    def success(self, scores) -> np.ndarray:
        """Whether each score is within the success threshold."""
        return np.asarray(scores) <= self.success_threshold

    # -- demonstrations ---------------------------------------------------------------
    def demonstrate(self, n_per_instruction: int, seed: int = 0, *, config: DemoConfig | None = None) -> Demos:
        """``n_per_instruction`` scripted demonstrations of every instruction (seeded)."""
        if isinstance(n_per_instruction, bool) or not isinstance(n_per_instruction, (int, np.integer)):
            raise TypeError(f"n_per_instruction must be an int, got {n_per_instruction!r}")
        if n_per_instruction < 1:
            raise ValueError(f"n_per_instruction must be >= 1, got {n_per_instruction}")
        cfg = config or self.demo_config
        rng = np.random.default_rng(seed)
        env = self.make_env()
        n = self.n_instructions * n_per_instruction
        T = self.max_steps
        obs = np.zeros((n, T + 1, 2), np.float32)
        actions = np.zeros((n, T, self.act_dim), np.float32)
        lengths = np.zeros(n, np.int64)
        idx = np.repeat(np.arange(self.n_instructions), n_per_instruction)
        for row, k in enumerate(idx):
            way, tgt = self.instruction_points([k])
            aims = [tgt[0] + rng.uniform(-cfg.target_jitter, cfg.target_jitter, 2)]
            if self.kind == "traj":
                aims.insert(0, way[0] + rng.uniform(-cfg.waypoint_jitter, cfg.waypoint_jitter, 2))
            plan = None
            if self.arena == "reacher" and self.kind == "traj":
                # the arm has 15 steps: a planned path, tracked with feedback (see demonstrators.py)
                plan = plan_reacher(self.action_space, self.targets, way[0], tgt[0])
            o, a = demonstrate_one(env, self.arena, aims, cfg, rng, seed=int(rng.integers(2**31)), plan=plan)
            L = len(a)
            obs[row, : L + 1], actions[row, :L], lengths[row] = o, a, L
        env.close()
        masspoint.pad_after_end(obs, lengths)
        return Demos(obs, lengths, idx, actions)

    def __repr__(self) -> str:
        return (f"Task({self.name!r}, instructions={self.n_instructions}x{self.code_dim}, "
                f"action_space={self.action_space!r}, param_dim={self.param_dim})")


def make_task(name, *, targets=None, waypoints=None, action_space="default",
              instruction_set="onehot", seed=None) -> Task:
    """Build a :class:`Task` by name: ``masspoint-goal``, ``masspoint-traj``, ``reacher-goal``, ``reacher-traj``.

    ``targets`` / ``waypoints`` override the default layouts; ``action_space``
    is ``"default"`` or ``"alt"`` (the new action space); ``instruction_set``
    is ``"onehot"``, ``"random-binary"`` (8-D codes, shuffled assignment,
    drawn from ``seed``) or an array with one code per instruction.
    """
    return Task(name, targets=targets, waypoints=waypoints, action_space=action_space,
                instruction_set=instruction_set, seed=seed)
