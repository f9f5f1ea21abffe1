"""The reinforcement-learning baseline: Stable-Baselines3 PPO on a hand-designed reward.

The paper trains "proximal policy optimization proposed by OpenAI"
(Schulman et al., 2017; section 4.1.3); we use Stable-Baselines3's PPO
(Raffin et al., 2021) on :class:`goalmap.baselines.wrapper.InstructionEnv`:
observation (position, instruction code, phase), one instruction per
episode, and the dense reward of :mod:`goalmap.baselines.wrapper` (ours). That reward is the
one thing the paper's method does not need.

Hyperparameters (:class:`PPOConfig`): Stable-Baselines3's defaults for
MassPoint, and rl-baselines3-zoo's tuned ``Reacher-v2`` entry for Reacher,
with its observation and reward normalisation (``normalize: true``).

Budgets count environment steps exactly: training stops after
``budget_steps`` steps; a rollout cut short by the budget is dropped, as
Stable-Baselines3 does when a callback stops it. The learning curve is
evaluated on the way, at the grid points, with deterministic actions and the
task's own metric, on separate environments (so evaluating changes nothing
in training): ``curve`` at ``g`` steps is what ``train(task, g)`` returns.
"""

from __future__ import annotations

import copy
import io
import json
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
from tqdm import tqdm  # text bars: tqdm.auto warns in notebooks without ipywidgets

from goalmap.baselines.lean import lean_policy
from goalmap.baselines.ppo_config import (  # noqa: F401  (re-exported: ppo.PPOConfig, ppo.eval_grid)
    EVAL_GRID,
    MASSPOINT_PPO,
    REACHER_PPO,
    PPOConfig,
    eval_grid,
    for_environment,
)
from goalmap.baselines.vec_env import (
    InstructionVecEnv,
    batched,
    fast_stepping,
    reference_stepping,
    unchecked_distributions,
)
from goalmap.baselines.wrapper import (
    InstructionEnv,
    check_task,
    code_slot,
    evaluate,
    observation_dim,
    rollout_instructions,
)
from goalmap.core.checks import check_int
from goalmap.core.io import check_digests, file_digests, write_bytes_atomic
from goalmap.core.threads import torch_threads
from goalmap.core.timing import phase
from goalmap.core.trajectories import Trajectories
from goalmap.tasks import Task

#: Version tag of the saved files.
FORMAT = "goalmap.baselines.ppo/1"

class Normalization:
    """The statistics of ``VecNormalize``, held as plain arrays (saved as NPZ, never pickled).

    ``obs_*``: running mean, variance and count of the observations, used to
    normalise them (also at evaluation); ``ret_*``: of the discounted return,
    used to scale rewards in training only (kept so that training can go on).
    """

    KEYS = ("obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count", "clip_obs", "epsilon")

    def __init__(self, obs_mean, obs_var, obs_count, ret_mean, ret_var, ret_count, clip_obs, epsilon):
        self.obs_mean = np.array(obs_mean, dtype=np.float64)
        self.obs_var = np.array(obs_var, dtype=np.float64)
        self.obs_count = float(obs_count)
        self.ret_mean = np.array(ret_mean, dtype=np.float64)
        self.ret_var = np.array(ret_var, dtype=np.float64)
        self.ret_count = float(ret_count)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)

    @classmethod
    def of(cls, venv: VecNormalize) -> "Normalization":
        """A snapshot of ``venv``'s statistics."""
        o, r = venv.obs_rms, venv.ret_rms
        return cls(o.mean, o.var, o.count, r.mean, r.var, r.count, venv.clip_obs, venv.epsilon)

    def apply_to(self, venv: VecNormalize) -> None:
        """Copy these statistics into ``venv`` (to go on training from them)."""
        if venv.obs_rms.mean.shape != self.obs_mean.shape:
            raise ValueError(f"observation statistics of shape {self.obs_mean.shape} do not fit "
                             f"observations of shape {venv.obs_rms.mean.shape}")
        venv.obs_rms.mean, venv.obs_rms.var = self.obs_mean.copy(), self.obs_var.copy()
        venv.obs_rms.count = self.obs_count
        venv.ret_rms.mean, venv.ret_rms.var = self.ret_mean.copy(), self.ret_var.copy()
        venv.ret_rms.count = self.ret_count

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        """Exactly ``VecNormalize.normalize_obs``."""
        z = np.clip((obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon), -self.clip_obs, self.clip_obs)
        return z.astype(np.float32)

    def to_npz(self) -> bytes:
        buf = io.BytesIO()
        np.savez(buf, **{k: np.asarray(getattr(self, k), dtype=np.float64) for k in self.KEYS})
        return buf.getvalue()

    @classmethod
    def from_npz(cls, path: Path) -> "Normalization":
        try:
            with np.load(path, allow_pickle=False) as z:
                return cls(*(z[k] for k in cls.KEYS))
        except (OSError, ValueError, KeyError, EOFError) as exc:
            raise ValueError(f"{path} is not a valid set of normalisation statistics: {exc}") from exc


def _make_model(task: Task, config: PPOConfig, seed, code_dim: int):
    def make():
        return InstructionEnv(task, code_dim=code_dim, charge_remaining=config.charge_remaining,
                              scale_by_horizon=config.scale_by_horizon, remaining_route=config.remaining_route,
                              reward=config.reward)

    if fast_stepping() and batched(task):  # DummyVecEnv's environments, bit for bit, stepped as one (vec_env)
        venv = InstructionVecEnv(task, config.n_envs, code_dim=code_dim, charge_remaining=config.charge_remaining,
                                 scale_by_horizon=config.scale_by_horizon, remaining_route=config.remaining_route,
                                 reward=config.reward)
    else:
        venv = DummyVecEnv([make for _ in range(config.n_envs)])
    if config.normalize_obs or config.normalize_reward:
        # as the zoo does for `normalize: true`: VecNormalize with the algorithm's gamma
        venv = VecNormalize(venv, norm_obs=config.normalize_obs, norm_reward=config.normalize_reward,
                            clip_obs=config.clip_obs, gamma=config.gamma)
    model = PPO(
        "MlpPolicy", venv, n_steps=config.n_steps, batch_size=config.batch_size, n_epochs=config.n_epochs,
        learning_rate=config.learning_rate, gamma=config.gamma, gae_lambda=config.gae_lambda,
        clip_range=config.clip_range, ent_coef=config.ent_coef, vf_coef=config.vf_coef,
        max_grad_norm=config.max_grad_norm, policy_kwargs={"net_arch": list(config.net_arch)},
        seed=seed, device="cpu", verbose=0,
    )
    return model, venv


def _spec(task: Task, code_dim: int) -> dict:
    return {"task": task.name, "observation_dim": observation_dim(task, code_dim), "code_dim": code_dim,
            "act_dim": task.act_dim, "action_space": task.action_space}


def _check_fits(task: Task, spec: dict, what: str) -> Task:
    """``task`` if a policy of ``spec`` can follow it: the same task name, codes that fit its slot, its actions."""
    check_task(task)
    if task.name != spec["task"] or task.code_dim > spec["code_dim"] or task.act_dim != spec["act_dim"]:
        raise ValueError(
            f"task {task.name!r} (codes of size {task.code_dim}, {task.act_dim}-D actions) does not fit a "
            f"policy {what} {spec['task']!r} (a code slot of size {spec['code_dim']}, {spec['act_dim']}-D actions)"
        )
    return task


class PPOFollower:
    """A trained PPO policy that follows every instruction of its task.

    ``model`` is the Stable-Baselines3 ``PPO``; ``normalization`` its frozen
    ``VecNormalize`` statistics (or ``None``); ``curve`` the learning curve, a
    list of ``{"steps", "score", "scores"}`` (mean and per-instruction scores);
    ``spec`` the task it was trained on and the sizes of its spaces.
    """

    learns_from = "rewards"  # the follower protocol (goalmap.method.protocol)
    warm_starts = True  # train(init=...)

    def __init__(self, model: PPO, config: PPOConfig, spec: dict, normalization: Normalization | None,
                 curve: list):
        self.model = model
        self.config = config
        self.spec = spec
        self.normalization = normalization
        self.curve = curve

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions for a batch of wrapper observations ``(n, observation_dim)``."""
        obs = np.asarray(obs, dtype=np.float32)
        if self.config.normalize_obs:
            obs = self.normalization.normalize_obs(obs)
        actions, _ = self.model.predict(obs, deterministic=True)
        return actions

    def rollout(self, task: Task) -> Trajectories:
        """The followed trajectories, one per instruction of ``task``."""
        _check_fits(task, self.spec, "trained on")
        with torch_threads(self.config.torch_threads):  # as in training: the same numbers on any machine
            return rollout_instructions(task, self.act, code_dim=self.spec["code_dim"])

    def evaluate(self, task: Task, *, seed: int = 0) -> np.ndarray:
        """Per-instruction scores ``(n_instructions,)``: one deterministic episode each, ``task.score``.

        Run with the config's torch threads, as the learning curve's evaluations are (a policy's matrix
        products can round differently on another number of threads). ``seed`` is unused (the policy and
        the start are deterministic): it is the follower protocol's (:mod:`goalmap.method.protocol`)."""
        _check_fits(task, self.spec, "trained on")
        with torch_threads(self.config.torch_threads):
            return evaluate(task, self.act, code_dim=self.spec["code_dim"])

    def follow(self, task: Task, *, seed: int = 0) -> tuple[np.ndarray, Trajectories]:
        """``(scores, trajectories)``: every instruction of ``task`` followed once (:meth:`evaluate`'s scores)."""
        traj = self.rollout(task)
        return task.score(traj, np.arange(task.n_instructions)), traj

    @classmethod
    def fit(cls, task: Task, budget_steps: int, **options) -> "PPOFollower":
        """PPO trained on ``task`` for ``budget_steps`` environment steps (:func:`train`, its options)."""
        return train(task, budget_steps, **options)

    def save(self, path) -> Path:
        """Write the directory ``path``: ``model.zip`` (SB3's own), ``vecnormalize.npz`` (if any), ``ppo.json``
        (returns ``path``).

        Each file is written atomically; :meth:`load` never unpickles anything.
        """
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        buf = io.BytesIO()
        self.model.save(buf)
        write_bytes_atomic(path / "model.zip", buf.getvalue())
        if self.normalization is not None:
            write_bytes_atomic(path / "vecnormalize.npz", self.normalization.to_npz())
        names = ["model.zip"] + (["vecnormalize.npz"] if self.normalization is not None else [])
        meta = {"format": FORMAT, "config": self.config.to_dict(), "spec": self.spec, "curve": self.curve,
                "files": file_digests(path, names)}
        write_bytes_atomic(path / "ppo.json", json.dumps(meta, indent=1).encode())
        return path

    @classmethod
    def load(cls, path, task: Task | None = None) -> "PPOFollower":
        """Read a follower written by :meth:`save`; ``task`` must fit its spaces (default: the task of its
        name, in its action space).

        The model's parameters are read from SB3's zip with
        ``set_parameters`` (state dicts, ``weights_only=True``), into a model
        built afresh for ``task`` from the saved configuration.
        """
        path = Path(path)
        meta_path = path / "ppo.json"
        if not meta_path.is_file():
            raise FileNotFoundError(f"no saved PPO follower at {path} (missing ppo.json)")
        try:
            meta = json.loads(meta_path.read_text())
            config = PPOConfig.from_dict(meta["config"])
            spec, curve = meta["spec"], meta["curve"]
            missing = {"task", "observation_dim", "code_dim", "act_dim"} - set(spec)
            if missing:
                raise KeyError(f"spec lacks {sorted(missing)}")
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ValueError(f"{meta_path} is not a saved PPO follower: {exc}") from exc
        if meta.get("format") != FORMAT:
            raise ValueError(f"{meta_path} has an unknown format {meta.get('format')!r}")
        if task is None:
            from goalmap.tasks import make_task

            task = make_task(spec["task"], action_space=spec.get("action_space", "default"))
        _check_fits(task, spec, "saved from")
        check_digests(path, meta.get("files") or {})
        zip_path = path / "model.zip"
        if not zip_path.is_file():
            raise FileNotFoundError(f"{zip_path} is missing")
        normalization = None
        if config.normalize_obs or config.normalize_reward:
            npz = path / "vecnormalize.npz"
            if not npz.is_file():
                raise FileNotFoundError(f"{npz} is missing (the follower was trained with VecNormalize)")
            normalization = Normalization.from_npz(npz)
            if normalization.obs_mean.shape != (spec["observation_dim"],):
                raise ValueError(f"{npz} holds statistics of shape {normalization.obs_mean.shape}, "
                                 f"expected ({spec['observation_dim']},)")
        model, _ = _make_model(task, config, seed=None, code_dim=spec["code_dim"])
        try:
            # parameters only (state dicts, read with weights_only=True): no pickled data
            model.set_parameters(str(zip_path), exact_match=True, device="cpu")
        except Exception as exc:  # a truncated or foreign zip
            raise ValueError(f"{zip_path} is not a valid Stable-Baselines3 PPO model: {exc}") from exc
        if not all(bool(torch.isfinite(p).all()) for p in model.policy.parameters()):
            raise ValueError(f"{zip_path} is corrupted: its weights are not finite")
        return cls(model, config, spec, normalization, curve)


class _Evaluate(BaseCallback):
    """Evaluates at the grid, stops at the budget exactly, and drives the progress bar."""

    def __init__(self, task, budget, grid, follower_now, start, progress):
        super().__init__()
        self.task, self.budget, self.grid = task, budget, list(grid)
        self.follower_now, self.start = follower_now, start
        self.curve: list[dict] = []
        self.pending = None
        self.bar = tqdm(total=budget, desc=f"PPO {task.name}", disable=not progress, leave=False)

    def _eval(self, steps, follower=None):
        scores = (follower or self.follower_now()).evaluate(self.task)
        self.curve.append({"steps": int(steps), "score": float(scores.mean()), "scores": scores.tolist()})
        self.bar.set_postfix(score=f"{scores.mean():.3f}")

    def _flush(self):
        if self.pending is not None:
            self._eval(self.pending)
            self.pending = None

    def _on_training_start(self):
        if self.grid and self.grid[0] == 0:
            self._eval(0, self.start)
            self.grid.pop(0)

    def _on_rollout_start(self):
        self._flush()  # a grid point that ended the previous rollout, now that it has been trained on

    def _on_step(self) -> bool:
        steps = self.num_timesteps
        self.bar.update(self.training_env.num_envs)
        completes = self.locals["n_steps"] + 1 >= self.locals["n_rollout_steps"]
        while self.grid and self.grid[0] <= steps:
            g = self.grid.pop(0)
            if completes:
                self.pending = g  # evaluate after the update on this rollout
            else:
                self._eval(g)
        # the budget counts environment steps exactly: stop in the middle of a rollout
        return not (steps >= self.budget and not completes)

    def _on_training_end(self):
        self._flush()
        self.bar.close()


@phase("PPO training")
def train(task: Task, budget_steps: int, *, seed: int = 0, eval_every: int | None = None,
          eval_at=None, config: PPOConfig | None = None, progress: bool = False,
          code_dim: int | None = None, init: PPOFollower | None = None) -> PPOFollower:
    """Train PPO on ``task`` for exactly ``budget_steps`` environment steps.

    ``config`` defaults to :meth:`PPOConfig.for_task` (or ``init``'s). The
    learning curve is evaluated at :func:`eval_grid` (``eval_every`` /
    ``eval_at``), always ending at the budget. Same ``seed`` on CPU: the
    same parameters.

    ``code_dim`` sizes the code slot of the observation (codes zero-padded to
    it; default the task's). ``init`` goes on training a follower (its
    parameters, optimiser state and normalisation statistics) on ``task``,
    which may have other codes of at most its code slot (experiment E2); the
    new curve counts steps from 0.
    """
    task = check_task(task)
    budget_steps = check_int(budget_steps, "budget_steps", 1)
    seed = check_int(seed, "seed", 0)
    if init is not None:
        if not isinstance(init, PPOFollower):
            raise TypeError(f"init must be a PPOFollower, got {type(init).__name__}")
        _check_fits(task, init.spec, "trained on")
        if code_dim is not None and code_dim != init.spec["code_dim"]:
            raise ValueError(f"code_dim={code_dim} differs from init's code slot {init.spec['code_dim']}")
        code_dim = init.spec["code_dim"]
        config = init.config if config is None else config
    code_dim = code_slot(task, code_dim)
    config = PPOConfig.for_task(task) if config is None else config
    if not isinstance(config, PPOConfig):
        raise TypeError(f"config must be a PPOConfig, got {type(config).__name__}")
    grid = eval_grid(budget_steps, eval_every, eval_at)
    with torch_threads(config.torch_threads):
        model, venv = _make_model(task, config, seed, code_dim)
        if init is not None:
            # a deep copy: the optimiser would otherwise share its state tensors with init's
            model.set_parameters(copy.deepcopy(init.model.get_parameters()), exact_match=True, device="cpu")
            if isinstance(venv, VecNormalize):
                if init.normalization is None:
                    raise ValueError("config normalises but init was trained without VecNormalize")
                init.normalization.apply_to(venv)
        spec = _spec(task, code_dim)

        def follower_now():
            norm = Normalization.of(venv) if isinstance(venv, VecNormalize) else None
            return PPOFollower(model, config, spec, norm, [])

        # step 0 is scored before learn()'s first reset updates VecNormalize's statistics
        cb = _Evaluate(task, budget_steps, grid, follower_now, follower_now(), progress)
        with unchecked_distributions(), lean_policy(model.policy, fast_stepping()):
            model.learn(total_timesteps=budget_steps, callback=cb)
        follower = follower_now()
        follower.curve = cb.curve
        return follower


__all__ = ["EVAL_GRID", "MASSPOINT_PPO", "REACHER_PPO", "Normalization", "PPOConfig", "PPOFollower",
           "eval_grid", "reference_stepping", "train"]
