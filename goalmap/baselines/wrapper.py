"""The baselines' view of a task: an instruction-conditioned Gymnasium environment.

Both baselines of the paper (section 4.1.3) learn one policy for all
instructions, so the instruction must be part of what they observe. The
:class:`InstructionEnv` wraps a task's environment and observes

    ``[ position (2) | instruction code (code_dim) | phase t / T (1) ]``

(the book, chapter 5). Each episode draws its instruction from the environment's
own ``np_random`` (or takes it from ``reset(options={"instruction": k})``).

It also gives the reinforcement-learning baseline the reward it needs. The
task's environments have none; the dense reward here is ours (the book, chapter 5):

    ``r_t = -||o_t - current target||``

where the current target is the instructed waypoint until the agent has
passed within ``r_touch`` of it, then the instructed target (goal tasks: the
target throughout). This is exactly the reward engineering the paper's
method does without.

Four more choices of ours make that reward work with PPO:

- *Count the route left* (``remaining_route``): before the waypoint is
  passed, the distance is ``||o_t - waypoint|| + ||waypoint - target||``,
  the length of the route still to go. Without it the reward drops at the
  moment the waypoint is passed (from about 0 to ``-||waypoint - target||``),
  and PPO learns to circle round the waypoint without ever passing it.

- *Charge the rest of the horizon* (``charge_remaining``): when an episode
  ends early (a wall, a target, right or wrong) the last step's reward is
  multiplied by the steps left, ``T - t + 1``, as if the agent stayed where
  it stopped, which is how every trajectory is padded for the metric.
  Without it a negative per-step reward pays the agent to end episodes
  early, for instance by driving into the nearest wall.
- *Divide by the horizon* (``scale_by_horizon``): the reward is divided by
  ``T``, so that a return is minus the mean distance to the current target
  over the padded trajectory, of order one in both arenas. A constant factor
  changes no optimal policy, but unscaled returns of order ``T`` let the
  value loss dominate Stable-Baselines3's joint gradient clipping.
- *Or the metric itself* (``reward="metric"``, ours after Ng, Harada and Russell 1999): the
  episode's last step is rewarded with minus the task's own metric on the
  episode's (padded) trajectory, the number the evaluation reads, and every
  step with the potential-based shaping ``gamma * Phi(s') - Phi(s)``, ``Phi`` minus the route left
  (``0`` once the episode has ended). Shaping of that form changes no optimal
  policy, so the only thing rewarded in the end is the metric; the dense
  reward above averages the distance over the episode while the metric reads
  only its end (and, on trajectory tasks, the closest pass of the waypoint).
- *The step limit is a termination*, not a truncation: the phase ``t / T``
  is observed, so the horizon is part of the state and nothing lies beyond
  it to bootstrap from.

:func:`rollout_instructions` runs any batched actor on every instruction at
once with the same wrapper, and :func:`evaluate` scores the result with the
task's own metric: the protocol every method in this book is scored by (one
episode per instruction, the task's ``score`` on the observed trajectory).
"""

from __future__ import annotations

import math
from typing import Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from goalmap.core.checks import check_int
from goalmap.core.trajectories import Trajectories, pad_after_end
from goalmap.tasks import Task

#: ``act(obs) -> actions``: ``(n, obs_dim)`` float32 wrapper observations to ``(n, act_dim)`` actions.
Actor = Callable[[np.ndarray], np.ndarray]


def check_task(task) -> Task:
    """``task`` itself if it is a :class:`goalmap.Task`, else a clear ``TypeError``."""
    if not isinstance(task, Task):
        raise TypeError(f"task must be a goalmap.Task (see goalmap.make_task), got {type(task).__name__}")
    return task


def code_slot(task: Task, code_dim: int | None = None) -> int:
    """Size of the code part of the observation: ``code_dim``, or the task's own (default).

    A slot larger than the task's codes holds them zero-padded (ours), so that
    one network can read two instruction sets of different sizes (E2).
    """
    if code_dim is None:
        return task.code_dim
    check_int(code_dim, "code_dim")
    if code_dim < task.code_dim:
        raise ValueError(f"code_dim must be >= the task's code size {task.code_dim}, got {code_dim}")
    return int(code_dim)


def observation_dim(task: Task, code_dim: int | None = None) -> int:
    """Size of the wrapper's observation (derived): position, code slot, phase."""
    return task.controller_dim + code_slot(task, code_dim) + 1


#: The rewards :class:`InstructionEnv` can give: the dense distance to the current target (ours), the
#: task's metric at the end with potential-based shaping (ours), or ``exp(-distance)``, the dense reward of
#: Gymnasium-Robotics' ``PointMaze_*Dense`` (the benchmark's own, for an arena that comes from it).
REWARDS = ("dense", "metric", "benchmark")


class EpisodeReward:
    """The reward of one episode of an :class:`InstructionEnv`, step by step (the book, chapter 5; ours).

    ``dense``: ``-||o_t - current target|| / T`` (with the route left and the
    charge for an early end, as the env's switches say). ``metric``: every step
    ``gamma * Phi(s') - Phi(s)``, ``Phi(s) = -(route left) / T`` and ``Phi = 0``
    once the episode has ended, and the last step also ``-score``, the task's
    metric on the episode's trajectory. ``benchmark``: ``exp(-d)``, ``d`` the
    distance to the current target (with the route left on a trajectory task,
    as the env's switch says), neither scaled nor charged: the dense reward of
    Gymnasium-Robotics' PointMaze, ``exp(-||achieved - desired goal||)``. :class:`InstructionEnv` and the batched
    :class:`~goalmap.baselines.vec_env.InstructionVecEnv` both step one of these per
    episode, so their rewards are the same numbers.
    """

    def __init__(self, env: "InstructionEnv"):
        self.env = env
        self.k, self.passed, self.path, self.phi = 0, False, [], 0.0

    def start(self, k: int, pos) -> None:
        """A new episode of instruction ``k`` from position ``pos``."""
        self.k, self.passed = int(k), False
        self.path = [np.array(pos[:2], dtype=np.float32)]
        self.phi = -self._route(pos) * self.env.scale

    def _route(self, pos) -> float:
        """The route left from ``pos``: to the current target, and on from the waypoint if not yet passed."""
        e = self.env
        c = e._way[self.k] if e._is_traj and not self.passed else e._tgt[self.k]
        dist = math.hypot(float(pos[0]) - c[0], float(pos[1]) - c[1])
        return dist + (e._leg[self.k] if e._is_traj and not self.passed else 0.0)

    def step(self, pos, t: int, ended: bool) -> tuple[float, float, bool]:
        """The reward of the step that reached ``pos`` at step ``t`` (ending the episode or not); returns it,
        the distance to the target current before the step, and whether the waypoint is now passed."""
        e = self.env
        c = e._way[self.k] if e._is_traj and not self.passed else e._tgt[self.k]
        dist = math.hypot(float(pos[0]) - c[0], float(pos[1]) - c[1])
        if e.reward_kind in ("dense", "benchmark"):
            to_go = dist
            if e._is_traj and not self.passed:
                if e.remaining_route:
                    to_go += e._leg[self.k]  # the route left: via the waypoint to the target
                self.passed = dist <= e._r_touch
            if e.reward_kind == "benchmark":
                return math.exp(-to_go), dist, self.passed
            reward = -to_go * e.scale
            if ended and e.charge_remaining:
                reward *= e._T - t + 1  # as if it stayed there until T (the padded trajectory)
            return reward, dist, self.passed
        if e._is_traj and not self.passed:
            self.passed = dist <= e._r_touch
        self.path.append(np.array(pos[:2], dtype=np.float32))
        phi = 0.0 if ended else -self._route(pos) * e.scale
        reward = e.gamma * phi - self.phi
        self.phi = phi
        if ended:
            reward -= float(self._score())
        return reward, dist, self.passed

    def _score(self) -> float:
        """The task's metric on this episode's trajectory, padded to the horizon as the evaluation pads it."""
        T = self.env._T
        obs = np.zeros((1, T + 1, 2), np.float32)
        n = len(self.path) - 1
        obs[0, : n + 1] = np.stack(self.path)
        lengths = np.array([n], np.int64)
        pad_after_end(obs, lengths)
        return float(self.env.task.score(Trajectories(obs, lengths), np.array([self.k]))[0])


class InstructionEnv(gym.Env):
    """
    ## Description
    A task's environment conditioned on an instruction, for the baselines.
    Each episode follows one instruction of ``task``, drawn uniformly from the
    environment's ``np_random`` at reset unless ``options={"instruction": k}``
    names it.

    ## Action Space
    The task environment's: ``Box(-1, 1, (act_dim,), float32)``, in the
    default or the ``"alt"`` action space.

    ## Observation Space
    ``Box(low, high, (controller_dim + code_dim + 1,), float32)``: what the
    task's controllers observe (the position, or more: a ball's velocity),
    the instruction's code (zero-padded to ``code_dim``), and the phase
    ``t / T`` in ``[0, 1]``.

    ## Rewards
    ``-||o_t - current target|| / T`` (ours; the book, chapter 5): the current
    target is the waypoint until it has been passed within ``r_touch``, then
    the target. With ``remaining_route`` (default), before the waypoint is
    passed ``||waypoint - target||`` is added to the distance (the length of
    the route left). With ``charge_remaining`` (default), a step that ends the
    episode early is charged for every step left in the horizon; with
    ``scale_by_horizon`` (default) the reward is divided by ``T``.

    ## Starting State
    The task environment's.

    ## Episode End
    - Termination: the task environment's own ends (wall, target), and the
      step limit ``T`` (the phase is observed, so the horizon is part of the
      state).
    - Truncation: never.

    ## Info
    The task environment's, plus ``instruction`` (index), ``passed_waypoint``
    and ``dist_current`` (distance to the current target).

    ## Arguments
    | Parameter | Default | Description |
    |---|---|---|
    | `task` | required | a `goalmap.Task` |
    | `code_dim` | `None` | size of the code slot (codes zero-padded to it); `None`: the task's |
    | `charge_remaining` | `True` | charge an early end for the rest of the horizon |
    | `scale_by_horizon` | `True` | divide the reward by `T` |
    | `remaining_route` | `True` | add `||waypoint - target||` before the waypoint is passed |
    | `reward` | `"dense"` | `"dense"` (above), `"metric"`: minus the task's metric at the end, plus potential-based shaping, or `"benchmark"`: PointMaze's `exp(-distance)` |
    | `gamma` | `0.99` | the learner's discount, for the shaping of `reward="metric"` |
    """

    metadata = {"render_modes": []}

    def __init__(self, task: Task, *, code_dim: int | None = None, charge_remaining: bool = True,
                 scale_by_horizon: bool = True, remaining_route: bool = True, reward: str = "dense",
                 gamma: float = 0.99):
        self.task = check_task(task)
        if reward not in REWARDS:
            raise ValueError(f"reward must be one of {REWARDS}, got {reward!r}")
        if not 0 < gamma <= 1:
            raise ValueError(f"gamma must lie in (0, 1], got {gamma!r}")
        self.reward_kind, self.gamma = reward, float(gamma)
        self.code_dim = code_slot(task, code_dim)
        self.charge_remaining = bool(charge_remaining)
        self.remaining_route = bool(remaining_route)
        self.scale = 1.0 / task.max_steps if scale_by_horizon else 1.0
        # The bare environment: the checker wrappers of gym.make add a cost per step.
        self.env = task.make_env().unwrapped
        self.action_space = self.env.action_space
        codes = np.zeros((task.n_instructions, self.code_dim), np.float32)
        codes[:, : task.code_dim] = task.instructions
        inner = self.env.observation_space
        low = np.concatenate([inner.low, codes.min(axis=0), [0.0]]).astype(np.float32)
        code_high = np.where(codes.max(axis=0) > codes.min(axis=0), codes.max(axis=0), codes.min(axis=0) + 1.0)
        high = np.concatenate([inner.high, code_high, [1.0]]).astype(np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.instruction = 0
        self._t = 0
        self._passed = False
        way, tgt = task.instruction_points(np.arange(task.n_instructions))
        self._way = way
        self._tgt = tgt
        self._codes = codes
        self._T = task.max_steps
        self._is_traj = task.kind == "traj"
        self._r_touch = float(task.cfg.r_touch)
        # the rest of the route once at the waypoint: ||waypoint - target|| (0 for goal tasks)
        self._leg = np.linalg.norm(way - tgt, axis=1) if self._is_traj else np.zeros(len(tgt))
        self._cd = task.controller_dim
        self._position = task.environment.position  # None: the observation is the position
        self._buf = np.zeros(self.observation_space.shape, np.float32)  # [observation | code | phase]
        self._rule = EpisodeReward(self)

    # The current target: the waypoint until passed, then the target.
    def _current(self) -> np.ndarray:
        if self._is_traj and not self._passed:
            return self._way[self.instruction]
        return self._tgt[self.instruction]

    def _obs(self, observed) -> np.ndarray:
        obs = self._buf.copy()
        obs[: self._cd] = observed
        obs[-1] = self._t / self._T
        return obs

    def reset(self, *, seed=None, options=None):
        """Start an episode; ``options={"instruction": k}`` fixes its instruction, and ``"code"`` (a
        ``(code_dim,)`` vector: a sentence's, say) the code observed instead of the instruction's."""
        super().reset(seed=seed)
        k = None if options is None else options.get("instruction")
        if k is None:
            k = int(self.np_random.integers(self.task.n_instructions))
        elif not (isinstance(k, (int, np.integer)) and 0 <= k < self.task.n_instructions):
            raise ValueError(f"options['instruction'] must be an index in [0, {self.task.n_instructions}), got {k!r}")
        self.instruction = int(k)
        code = None if options is None else options.get("code")
        cd = self._cd
        if code is None:
            self._buf[cd:-1] = self._codes[self.instruction]
        else:
            code = np.asarray(code, dtype=np.float32)
            if code.shape != (self.task.code_dim,) or not np.all(np.isfinite(code)):
                raise ValueError(f"options['code'] must be a finite vector of shape ({self.task.code_dim},), got "
                                 f"shape {code.shape}")
            self._buf[cd:-1] = 0.0
            self._buf[cd:cd + len(code)] = code
        self._t = 0
        self._passed = False
        observed, info = self.env.reset(seed=seed)
        pos = observed if self._position is None else self._position(observed)
        self._rule.start(self.instruction, pos)
        c = self._current()
        info.update(instruction=self.instruction, passed_waypoint=False,
                    dist_current=math.hypot(float(pos[0]) - c[0], float(pos[1]) - c[1]))
        return self._obs(observed), info

    def step(self, action):
        observed, _, terminated, truncated, info = self.env.step(action)
        pos = observed if self._position is None else self._position(observed)
        self._t += 1
        ended = bool(terminated or truncated or self._t >= self._T)
        reward, dist, self._passed = self._rule.step(pos, self._t, ended)
        info.update(instruction=self.instruction, passed_waypoint=self._passed, dist_current=dist)
        return self._obs(observed), reward, ended, False, info

    def close(self):
        self.env.close()


def rollout_instructions(task: Task, act: Actor, instruction_indices=None, *,
                         code_dim: int | None = None, seeds=None, codes=None) -> Trajectories:
    """One episode per instruction (all of them by default), every episode stepped together.

    ``act`` maps a batch of wrapper observations ``(n, observation_dim)``
    (codes zero-padded to ``code_dim``) to
    actions ``(n, act_dim)``; it is called once per step on the episodes
    still running. Returns their observed positions as padded
    :class:`goalmap.Trajectories`, rows in the order of ``instruction_indices``.
    ``seeds``: each episode's reset seed (default 0 for all: the fixed start
    needs none; a task with start noise draws its start from it).
    ``codes``: ``(n, task.code_dim)``, the code each episode observes instead of
    its instruction's (a sentence's code, meant as that instruction).
    """
    task = check_task(task)
    idx = np.arange(task.n_instructions) if instruction_indices is None else np.asarray(instruction_indices)
    n, T = len(idx), task.max_steps
    if codes is not None:
        codes = np.asarray(codes, dtype=np.float32)
        if codes.shape != (n, task.code_dim):
            raise ValueError(f"codes must have shape ({n}, {task.code_dim}): one code per episode, got "
                             f"{codes.shape}")
    envs = [InstructionEnv(task, code_dim=code_dim) for _ in range(n)]
    obs = np.zeros((n, T + 1, task.obs_dim), np.float32)
    lengths = np.full(n, T, np.int64)
    seeds = np.zeros(n, np.int64) if seeds is None else np.asarray(seeds, dtype=np.int64)
    if seeds.shape != (n,):
        raise ValueError(f"seeds must hold one seed per episode ({n}), got shape {seeds.shape}")
    current = np.stack([e.reset(seed=int(s), options={"instruction": int(k),
                                                      **({} if codes is None else {"code": codes[r]})})[0]
                        for r, (e, k, s) in enumerate(zip(envs, idx, seeds))])
    cd = task.controller_dim
    obs[:, 0] = task.position_of(current[:, :cd])
    running = np.arange(n)
    for t in range(T):
        actions = np.asarray(act(current[running]), dtype=np.float32).reshape(len(running), task.act_dim)
        still, nxt = [], []
        for row, a in zip(running, actions):
            o, _, term, trunc, _ = envs[row].step(a)
            obs[row, t + 1] = task.position_of(o[:cd])
            if term or trunc:
                lengths[row] = t + 1
            else:
                still.append(row)
                nxt.append(o)
        if not still:
            break
        running = np.asarray(still)
        current = np.zeros((n, observation_dim(task, code_dim)), np.float32)
        current[running] = np.stack(nxt)
    for e in envs:
        e.close()
    pad_after_end(obs, lengths)
    return Trajectories(obs, lengths)


def evaluate(task: Task, act: Actor, *, code_dim: int | None = None) -> np.ndarray:
    """Per-instruction scores ``(n_instructions,)`` of ``act``: one episode each, the task's metric."""
    traj = rollout_instructions(task, act, code_dim=code_dim)
    return task.score(traj, np.arange(task.n_instructions))


def random_scores(task: Task, n_per_instruction: int = 20, seed: int = 0) -> np.ndarray:
    """Scores ``(n_instructions, n_per_instruction)`` of uniformly random actions: the floor to beat."""
    task = check_task(task)
    if isinstance(n_per_instruction, bool) or not isinstance(n_per_instruction, (int, np.integer)) \
            or n_per_instruction < 1:
        raise ValueError(f"n_per_instruction must be a positive int, got {n_per_instruction!r}")
    rng = np.random.default_rng(seed)
    idx = np.repeat(np.arange(task.n_instructions), n_per_instruction)
    traj = rollout_instructions(task, lambda o: rng.uniform(-1.0, 1.0, (len(o), task.act_dim)), idx)
    return task.score(traj, idx).reshape(task.n_instructions, n_per_instruction)
