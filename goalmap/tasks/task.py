"""Tasks: an environment, an instruction set, a metric, a demonstrator and a batched rollout.

A :class:`Task` is what every other part of goalmap takes: exploration rolls
out its controllers, the follower and the baselines learn from its
demonstrations and are scored by its metric (the README). A task's name is
``<environment>-<kind>``: an arena registered in :mod:`goalmap.envs` and a
kind of task, ``goal`` (reach a target) or ``traj`` (pass a waypoint, then
reach a target). What differs between the kinds is in :data:`goalmap.tasks.kinds.KIND_SPECS`;
what differs between arenas is in their records.
"""

from __future__ import annotations

import dataclasses
import json

from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike

from goalmap.core import metrics
from goalmap.core.checks import check_int
from goalmap.core.policies import MLPPolicy
from goalmap.core.timing import phase
from goalmap.core.trajectories import Demos, Trajectories
from goalmap.envs import DemoConfig, get_environment, load_optional, split_task_name, task_names
from goalmap.envs.demonstrators import demonstrate, get_demonstrator
from goalmap.tasks.kinds import instruction_codes, kind_spec
from goalmap.tasks.rollouts import reference_rollout

if TYPE_CHECKING:  # the grammar is imported when a task asks for English
    from goalmap.language import EnglishInstructions

#: The last demonstrations drawn, by (task identity, count, seed, demonstrator settings): a seeded
#: draw is the same every time, and the planner of reacher-traj is slow (ours: kept in this process only; the
#: planner's plans are also kept in a sweep's fit cache, :func:`goalmap.core.fit_cache.arrays`).
_DEMOS: dict = {}
_DEMOS_KEPT = 16

def __getattr__(name):
    if name == "TASK_NAMES":  # the registered tasks, at the time of asking
        return task_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class Task:
    """An instruction-following task: an arena, a kind of task and an instruction set (see :func:`make_task`).

    Instructions are numbered ``0 .. n_instructions - 1``; everything per instruction is in that order.

    Attributes:
        name: ``"<arena>-<kind>"`` (``"masspoint-goal"``); ``arena`` and ``kind`` (``"goal"``, ``"traj"``).
        instructions: ``(n_instructions, code_dim)`` float32, the code ``c`` of each instruction, what the
            follower is given (one-hot by default; ``instruction_set`` of :func:`make_task`).
        meanings: what each instruction asks, in words (``"reach target 2"``, ``"pass waypoint 0, then reach
            target 1"``), a list of ``n_instructions`` strings; ``instruction_targets`` and
            ``instruction_waypoints`` (``-1``: none) are its target and waypoint as row numbers.
        targets, waypoints: ``(k, 2)`` and ``(m, 2)`` their positions (``m = 0`` on goal tasks).
        language: an English task's sentences and their codes (:class:`goalmap.language.TaskLanguage`), else
            ``None``.
        max_steps: ``T``, the step limit of an episode (one ends sooner on touching a target, or a wall).
        goal_dim, goal_bounds: a goal's size (2: ``o_T``; 4: ``(o_mid, o_T)``, :meth:`goals`) and box.
        policy: the controllers (:class:`goalmap.MLPPolicy`; :attr:`param_dim` parameters each).
        success_threshold: an instruction is followed when its score is at most this (:meth:`success`).
        environment, demonstrator: the arena's record and who demonstrates its instructions.
    """

    def __init__(self, name: str, *, targets: ArrayLike | None = None, waypoints: ArrayLike | None = None,
                 action_space: str = "default", instruction_set: str | ArrayLike | EnglishInstructions = "onehot",
                 seed: int | None = None, start_noise: float = 0.0, demonstrator: str | None = None):
        if isinstance(name, str):
            load_optional(name)  # an arena goalmap registers once asked for (goalmap.envs.OPTIONAL_ENVIRONMENTS)
        if not isinstance(name, str) or name not in task_names(optional=True):
            raise ValueError(f"name must be one of {task_names(optional=True)}, got {name!r}")
        self.name = name
        self.arena, self.kind = split_task_name(name)
        self.environment = get_environment(self.arena)
        """The arena's record (:class:`goalmap.envs.Environment`)."""
        self.seed = seed
        self.action_space = action_space
        self.env_id = self.environment.env_ids[self.kind]
        self.env_kwargs = {"targets": targets, "action_space": action_space}
        if self.kind == "traj":
            self.env_kwargs["waypoints"] = waypoints
        elif waypoints is not None:
            raise ValueError(f"waypoints are only used by trajectory tasks, not {name!r}")
        if isinstance(start_noise, bool) or not isinstance(start_noise, (int, float)) \
                or not np.isfinite(start_noise) or start_noise < 0:
            raise ValueError(f"start_noise must be a finite number >= 0, got {start_noise!r}")
        if start_noise:
            self.env_kwargs["start_noise"] = float(start_noise)
        probe = self.make_env().unwrapped  # validates the layout and the action space
        self.targets = probe.targets
        self.waypoints = probe.waypoints
        self.cfg = probe.cfg
        self.max_steps = probe.cfg.max_steps
        self.obs_dim = 2
        """Size of a trajectory's observations: positions (:attr:`goalmap.envs.Environment.position`)."""
        self.controller_dim = int(probe.observation_space.shape[0])
        """Size of what a controller observes (the arena's observation; the position, or more)."""
        self.act_dim = probe.action_space.shape[0]
        self.success_threshold = self.environment.success_threshold
        self.strict_threshold = self.environment.strict_threshold
        """A stricter threshold reported beside :attr:`success_threshold` (``None``: the arena has none)."""
        spec = kind_spec(self.kind)
        self.goal_dim = spec.goal_dim
        if self.environment.bounds is None:  # the square of the observation space
            half = float(probe.observation_space.high[0])
            low, high = np.full(self.obs_dim, -half), np.full(self.obs_dim, half)
        else:
            low, high = (np.asarray(b, dtype=np.float64).reshape(self.obs_dim) for b in self.environment.bounds)
        halves = self.goal_dim // self.obs_dim
        self.goal_bounds = (np.tile(low, halves), np.tile(high, halves))
        self.obs_bounds = (low, high)
        """The positions' box ``(low, high)``."""
        self.encoder = spec.encoder
        """Name of the follower's default trajectory encoder for this task."""
        self.obs_scale = self.environment.obs_scale
        self.policy = MLPPolicy(
            obs_dim=self.controller_dim, act_dim=self.act_dim, act_low=(-1.0,) * self.act_dim,
            act_high=(1.0,) * self.act_dim, horizon=self.max_steps, obs_scale=self.obs_scale,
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
        self.instructions, self.language = instruction_codes(self, instruction_set, seed)
        self.demonstrator = get_demonstrator(self.arena if demonstrator is None else demonstrator)
        """Who demonstrates its instructions (:class:`goalmap.envs.demonstrators.Demonstrator`; default the
        arena's own)."""
        if self.demonstrator.arena != self.arena:
            raise ValueError(f"demonstrator {self.demonstrator.name!r} demonstrates in "
                             f"{self.demonstrator.arena!r}, not in {self.arena!r}")
        self.demo_config: DemoConfig = self.demonstrator.config_for(self.kind)

    @property
    def demonstrator_identity(self) -> dict:
        """What a run records of the demonstrator (its imperfection and constants; its name if not the arena's)."""
        return self.demonstrator.identity(self.kind)

    # -- instructions -----------------------------------------------------------------
    @property
    def n_instructions(self) -> int:
        return len(self.instruction_targets)

    @property
    def code_dim(self) -> int:
        return self.instructions.shape[1]

    @property
    def sentences(self) -> list[tuple[str, int]] | None:
        """The training sentences of an English instruction set, ``[(sentence, instruction_index), ...]``
        (``None`` for any other instruction set); the held-out splits are in :attr:`sentence_splits`."""
        return None if self.language is None else self.language.split("train")

    @property
    def sentence_splits(self) -> dict | None:
        """Every split of an English instruction set, ``split -> [(sentence, instruction_index), ...]``
        (``"train"``, ``"paraphrase"``, ``"new-words"`` and, for trajectory tasks, ``"composition"``)."""
        return None if self.language is None else {k: list(v) for k, v in self.language.splits.items()}

    def encode_sentences(self, sentences) -> np.ndarray:
        """The codes ``(n, code_dim)`` of ``sentences`` by this task's sentence encoder (English tasks only)."""
        if self.language is None:
            raise ValueError(f"task {self.name!r} has no English instruction set: make it with "
                             f"make_task({self.name!r}, instruction_set='english')")
        return self.language.encode(sentences)

    def _instruction_set_arg(self):
        """What rebuilds these instructions: the English spec (same sentences and codes), else the codes."""
        if self.language is None:
            return self.instructions
        return dataclasses.replace(self.language.spec, seed=self.language.seed)

    def with_instructions(self, instruction_set, seed=None) -> "Task":
        """The same task with another instruction set (experiment E2)."""
        return Task(self.name, targets=self.targets, waypoints=self._waypoints_arg(),
                    action_space=self.action_space, instruction_set=instruction_set, seed=seed,
                    demonstrator=self.demonstrator.name)

    def with_action_space(self, action_space) -> "Task":
        """The same task and instructions in another action space (experiment E3)."""
        return Task(self.name, targets=self.targets, waypoints=self._waypoints_arg(),
                    action_space=action_space, instruction_set=self._instruction_set_arg(), seed=self.seed,
                    demonstrator=self.demonstrator.name)

    def with_start_noise(self, start_noise: float) -> "Task":
        """The same task and instructions, started with uniform noise of half-width ``start_noise`` on the
        arena's start (MassPoint: position and heading; Reacher: the joint angles). A rollout of it
        needs a ``seed`` (the robust evaluation, :mod:`goalmap.experiments.catalog.robustness`)."""
        return Task(self.name, targets=self.targets, waypoints=self._waypoints_arg(),
                    action_space=self.action_space, instruction_set=self._instruction_set_arg(), seed=self.seed,
                    start_noise=start_noise, demonstrator=self.demonstrator.name)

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

    @property
    def param_dim(self) -> int:
        """Parameters of one controller."""
        return self.policy.param_dim

    @phase("rollouts")
    def rollout(self, params, *, seed=None) -> Trajectories:
        """Roll out every row of ``params`` (``(n, param_dim)``) at once."""
        params = np.asarray(params, dtype=np.float64)
        if params.ndim != 2 or params.shape[1] != self.param_dim:
            raise ValueError(f"params must have shape (n, {self.param_dim}), got {params.shape}")
        if not np.all(np.isfinite(params)):
            raise ValueError("params must be finite")
        if params.size and np.abs(params).max() > np.finfo(np.float32).max:
            raise ValueError(f"params must fit in float32 (the forward pass runs in float32): |params| reaches "
                             f"{np.abs(params).max():.3g}")
        rng = None if seed is None else np.random.default_rng(seed)
        if len(params) == 0:
            return Trajectories(np.zeros((0, self.max_steps + 1, 2), np.float32), np.zeros(0, np.int64))
        obs, lengths = self.environment.rollout(self.cfg, self.targets, self.policy, params, rng)
        return Trajectories(obs, lengths)

    def rollout_env(self, params, *, seed=None, return_ends: bool = False):
        """Reference rollout: a plain loop over the Gymnasium environment, one row at a time.

        With ``return_ends``, also how each episode ended, read from the
        environment's last ``info``: ``"target"`` (a target was touched),
        ``"wall"`` (a wall was, in an arena that reports ``hit_wall``) or
        ``"limit"`` (the step limit).
        """
        return reference_rollout(self, params, seed=seed, return_ends=return_ends)

    def sample_goals(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``(n, goal_dim)`` goals for GEP: uniform in :attr:`goal_bounds`, or where the arena says the agent can
        be (:attr:`goalmap.envs.Environment.sample_goals`, each half of a trajectory goal drawn so)."""
        sample = self.environment.sample_goals
        if sample is None:
            low, high = (np.asarray(b, dtype=np.float64) for b in self.goal_bounds)
            return rng.uniform(low, high, size=(n, self.goal_dim))
        return np.concatenate([np.asarray(sample(rng, n), dtype=np.float64).reshape(n, self.obs_dim)
                               for _ in range(self.goal_dim // self.obs_dim)], axis=1)

    def position_of(self, obs) -> np.ndarray:
        """The positions of the arena's observations ``obs`` (:meth:`goalmap.envs.Environment.position_of`)."""
        return self.environment.position_of(obs)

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
        if idx.size and not np.issubdtype(idx.dtype, np.integer):
            raise TypeError(f"instruction_indices must be integers, got dtype {idx.dtype}")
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

    def success(self, scores, threshold: float | None = None) -> np.ndarray:
        """Whether each score is within ``threshold`` (default the success threshold; :attr:`strict_threshold`, say)."""
        return np.asarray(scores) <= (self.success_threshold if threshold is None else threshold)

    # -- demonstrations ---------------------------------------------------------------
    @phase("demonstrations")
    def demonstrate(self, demos_per_instruction: int | None = None, seed: int = 0, *,
                    config: DemoConfig | None = None, n_per_instruction: int | None = None) -> Demos:
        """``demos_per_instruction`` scripted demonstrations of every instruction (seeded).

        Rows are laid out instruction by instruction (:mod:`goalmap.envs.demonstrators`).
        ``n_per_instruction`` is an older name of the same count, still accepted.
        """
        if n_per_instruction is not None:
            if demos_per_instruction is not None:
                raise TypeError("give demos_per_instruction or n_per_instruction (its older name), not both")
            demos_per_instruction = n_per_instruction
        if demos_per_instruction is None:
            raise TypeError("demonstrate() needs demos_per_instruction")
        n = check_int(demos_per_instruction, "demos_per_instruction", 1)
        cfg = config or self.demo_config
        key = (json.dumps(self.identity(), sort_keys=True), n, int(seed), repr(cfg), self.demonstrator.name)
        if key in _DEMOS:  # the same seeded draw again (a sweep's runs share their demonstrations): a copy
            return _copy_demos(_DEMOS[key])
        rng = np.random.default_rng(seed)
        env = self.make_env()
        idx = np.repeat(np.arange(self.n_instructions), n)
        way, tgt = self.instruction_points(idx)
        rows = [(int(k), None if self.kind == "goal" else way[r], tgt[r]) for r, k in enumerate(idx)]
        demos = demonstrate(self.demonstrator, env, self.kind, rows, cfg, rng, max_steps=self.max_steps,
                            act_dim=self.act_dim, position=self.environment.position)
        env.close()
        while len(_DEMOS) >= _DEMOS_KEPT:
            _DEMOS.pop(next(iter(_DEMOS)))
        _DEMOS[key] = _copy_demos(demos)
        return demos

    # -- identity -----------------------------------------------------------------------
    def identity(self) -> dict:
        """What makes this task this task, JSON-ready: name, layout, action space, physics, instructions.

        Saved followers store it and check it against the task they are asked
        to follow (:meth:`check_same`); result files hash it into their run id.
        """
        from dataclasses import asdict

        return {
            "name": self.name, "targets": self.targets.tolist(), "waypoints": self.waypoints.tolist(),
            "action_space": self.action_space, "env": {k: (list(v) if isinstance(v, tuple) else v)
                                                       for k, v in asdict(self.cfg).items()},
            "instructions": np.asarray(self.instructions, dtype=np.float64).tolist(),
            "success_threshold": float(self.success_threshold),
        }

    def check_same(self, identity: dict, what: str = "this follower") -> "Task":
        """Raise ``ValueError`` naming the first difference unless :meth:`identity` equals ``identity``."""
        mine = json.loads(json.dumps(self.identity()))
        for key in mine:
            if key not in identity:
                continue  # an older file that does not record it
            if mine[key] != identity[key]:
                raise ValueError(f"task {self.name!r} differs from the one {what} was made for: its {key} is "
                                 f"{mine[key]!r}, not {identity[key]!r}")
        return self

    def __repr__(self) -> str:
        return (f"Task({self.name!r}, instructions={self.n_instructions}x{self.code_dim}, "
                f"action_space={self.action_space!r}, param_dim={self.param_dim})")


def make_task(name: str, *, targets: ArrayLike | None = None, waypoints: ArrayLike | None = None,
              action_space: str = "default", instruction_set: str | ArrayLike | EnglishInstructions = "onehot",
              seed: int | None = None, demonstrator: str | None = None) -> Task:
    """Build a :class:`Task` by name: ``masspoint-goal``, ``masspoint-traj``, ``reacher-goal``, ``reacher-traj``.

    ``targets`` / ``waypoints`` override the default layouts; ``action_space``
    is ``"default"`` or ``"alt"`` (the new action space); ``instruction_set``
    is ``"onehot"``, ``"random-binary"`` (8-D codes, shuffled assignment,
    drawn from ``seed``), ``"english"`` (sentences of a grammar drawn from
    ``seed``, encoded by a sentence encoder: :mod:`goalmap.language`, which
    needs the ``[language]`` extra, ``pip install -e '.[language]'`` in a clone; an
    :class:`goalmap.language.EnglishInstructions` chooses the encoder and the
    sizes) or an array with one code per instruction; ``demonstrator`` names who demonstrates
    (:func:`goalmap.envs.demonstrators.get_demonstrator`; default the arena's own).
    """
    return Task(name, targets=targets, waypoints=waypoints, action_space=action_space,
                instruction_set=instruction_set, seed=seed, demonstrator=demonstrator)


def _copy_demos(d: Demos) -> Demos:
    copy = lambda a: None if a is None else a.copy()  # noqa: E731
    return Demos(d.obs.copy(), d.lengths.copy(), d.instruction_indices.copy(), d.actions.copy(),
                 observed=copy(d.observed), tries=copy(d.tries))
