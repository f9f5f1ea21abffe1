"""The imitation-learning baseline: behaviour cloning of the demonstrator's actions.

Behaviour cloning (Pomerleau, 1991; Bain and Sammut, 1995) regresses the
demonstrator's action on what the agent observes (paper section 4.1.3; the book,
chapter 5): an MLP ``(position, instruction code, phase t / T) -> action``
trained by mean squared error on every ``(observation, action)`` pair of the
demonstrations, in plain torch. It needs the action labels, which the
paper's method never reads; and it learns only where the demonstrations go.

The network (:class:`BCConfig`) is ours: two hidden layers of 128 tanh
units, a tanh output (actions live in ``[-1, 1]``), positions multiplied by
the arena's ``obs_scale`` as the exploration controllers do, Adam on
minibatches. Evaluation follows the protocol of every method in this book
(one deterministic episode per instruction, the task's metric).
"""

from __future__ import annotations

import io
import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm  # text bars: tqdm.auto warns in notebooks without ipywidgets

from goalmap.baselines.wrapper import (
    check_task,
    evaluate,
    observation_dim,
    rollout_instructions,
)
from goalmap.core.checks import check_positive_int
from goalmap.core.io import check_digests, file_digests, write_bytes_atomic
from goalmap.core.threads import torch_threads
from goalmap.core.timing import phase
from goalmap.core.trajectories import Demos, Trajectories, own_codes
from goalmap.tasks import Task


@dataclass(frozen=True)
class BCConfig:
    """Behaviour-cloning network and training (all ours)."""

    hidden: tuple = (128, 128)
    """Hidden tanh layers (128 x 128 followed MassPoint's instructions more reliably than 64 x 64
    over three seeds, at about the same cost)."""
    epochs: int = 300
    """Passes over the demonstration pairs."""
    batch_size: int = 256
    """Pairs per minibatch."""
    learning_rate: float = 1e-3
    """Adam step size."""
    weight_decay: float = 0.0
    """Adam L2 penalty."""
    torch_threads: int = 1
    """Torch CPU threads while training (one was measured faster than two on these small nets)."""

    def __post_init__(self):
        for name in ("epochs", "batch_size", "torch_threads"):
            v = getattr(self, name)
            check_positive_int(v, name)
        if not self.learning_rate > 0 or self.weight_decay < 0:
            raise ValueError(f"learning_rate must be > 0 and weight_decay >= 0, got "
                             f"{self.learning_rate!r}, {self.weight_decay!r}")
        hidden = tuple(int(h) for h in self.hidden)
        if not hidden or min(hidden) < 1:
            raise ValueError(f"hidden must be a non-empty tuple of positive sizes, got {self.hidden!r}")
        object.__setattr__(self, "hidden", hidden)

    def to_dict(self) -> dict:
        """A JSON-ready dict."""
        return {**asdict(self), "hidden": list(self.hidden)}

    @classmethod
    def from_dict(cls, d: dict) -> "BCConfig":
        """The inverse of :meth:`to_dict`; unknown keys are an error."""
        unknown = set(d) - {f.name for f in fields(cls)}
        if unknown:
            raise ValueError(f"unknown BCConfig fields {sorted(unknown)}")
        return cls(**d)


def _network(in_dim: int, hidden: tuple, act_dim: int) -> nn.Sequential:
    layers, d = [], in_dim
    for h in hidden:
        layers += [nn.Linear(d, h), nn.Tanh()]
        d = h
    layers += [nn.Linear(d, act_dim), nn.Tanh()]  # actions in [-1, 1]
    return nn.Sequential(*layers)


def pairs(task: Task, demos: Demos) -> tuple[np.ndarray, np.ndarray]:
    """The demonstrations' ``(observation, action)`` pairs: wrapper observations ``(m, d)`` and actions ``(m, a)``.

    Every step ``t < T_i`` of every demonstration ``i`` gives one pair:
    ``([o_t, code, t / T], a_t)``; the code is the demonstration's own
    (``demos.codes``: a sentence each, :func:`goalmap.language.label_demos`)
    when it carries one, else its instruction's (``task.instructions``).
    """
    T1 = demos.obs.shape[1]
    t = np.arange(T1 - 1)
    valid = t[None, :] < demos.lengths[:, None]  # (n, T)
    rows, steps = np.nonzero(valid)
    own = own_codes(demos, task.code_dim)
    codes = task.instructions[demos.instruction_indices[rows]] if own is None else own[rows]
    seen = demos.obs if getattr(demos, "observed", None) is None else demos.observed  # what the controller saw
    x = np.concatenate([seen[rows, steps], codes, (steps / task.max_steps)[:, None]], axis=1)
    return x.astype(np.float32), demos.actions[rows, steps].astype(np.float32)


def _check_demos(task: Task, demos) -> Demos:
    if not isinstance(demos, Demos):
        raise TypeError(f"demos must be goalmap.Demos with actions (from task.demonstrate), got "
                        f"{type(demos).__name__}")
    if demos.actions is None or demos.instruction_indices is None:
        raise ValueError("demos must carry actions and instruction_indices (behaviour cloning reads the actions)")
    if len(demos) == 0:
        raise ValueError("demos is empty")
    if demos.obs.shape[1] != task.max_steps + 1 or demos.actions.shape[1:] != (task.max_steps, task.act_dim):
        raise ValueError(
            f"demos do not fit task {task.name!r} ({task.max_steps} steps, {task.act_dim}-D actions): obs "
            f"{demos.obs.shape}, actions {demos.actions.shape}"
        )
    idx = demos.instruction_indices
    if idx.min() < 0 or idx.max() >= task.n_instructions:
        raise ValueError(f"demos.instruction_indices must lie in [0, {task.n_instructions})")
    return demos


class BCFollower:
    """A behaviour-cloned policy. ``loss_curve``: the mean training loss of each epoch."""

    learns_from = "actions"  # the follower protocol (goalmap.method.protocol)
    warm_starts = False

    def __init__(self, net: nn.Sequential, config: BCConfig, spec: dict, loss_curve: list):
        self.net = net
        self.config = config
        self.spec = spec
        self.loss_curve = loss_curve

    @staticmethod
    def _spec(task: Task, demos: Demos | None = None) -> dict:
        spec = {"task": task.name, "observation_dim": observation_dim(task), "code_dim": task.code_dim,
                "act_dim": task.act_dim, "action_space": task.action_space, "obs_dim": task.obs_dim,
                "obs_scale": task.obs_scale}
        if demos is not None:
            spec.update(n_demos=len(demos), demo_steps=demos.steps)
        return spec

    def _check(self, task: Task) -> Task:
        check_task(task)
        mine = self.spec
        if observation_dim(task) != mine["observation_dim"] or task.act_dim != mine["act_dim"]:
            raise ValueError(
                f"task {task.name!r} (codes of size {task.code_dim}, {task.act_dim}-D actions) does not fit a "
                f"policy cloned on {mine['task']!r} (codes of size {mine['code_dim']}, {mine['act_dim']}-D actions)"
            )
        return task

    def _inputs(self, obs: np.ndarray) -> torch.Tensor:
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32)).clone()
        x[:, : self.spec["obs_dim"]] *= self.spec["obs_scale"]
        return x

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Actions for a batch of wrapper observations ``(n, observation_dim)``, with the config's torch
        threads, as in training (a network's matrix products can round differently on another number)."""
        with torch.no_grad(), torch_threads(self.config.torch_threads):
            return self.net(self._inputs(obs)).numpy()

    def rollout(self, task: Task) -> Trajectories:
        """The followed trajectories, one per instruction of ``task``."""
        return rollout_instructions(self._check(task), self.act)

    def evaluate(self, task: Task, *, seed: int = 0) -> np.ndarray:
        """Per-instruction scores ``(n_instructions,)``: one episode each, ``task.score`` (``seed`` is unused:
        the policy and the start are deterministic; it is the follower protocol's)."""
        return evaluate(self._check(task), self.act)

    def follow(self, task: Task, *, seed: int = 0) -> tuple[np.ndarray, Trajectories]:
        """``(scores, trajectories)``: every instruction of ``task`` followed once (:meth:`evaluate`'s scores)."""
        traj = self.rollout(task)
        return task.score(traj, np.arange(task.n_instructions)), traj

    @classmethod
    def fit(cls, task: Task, demos: Demos, **options) -> "BCFollower":
        """BC cloned from ``demos`` of ``task`` (:func:`train`, its options)."""
        return train(task, demos, **options)

    def follow_codes(self, task: Task, codes, instruction_indices) -> tuple[np.ndarray, Trajectories]:
        """One episode per code ``(m, code_dim)`` (a typed sentence's, say), meant as ``instruction_indices``
        ``(m,)``: ``(scores (m,), trajectories)`` by ``task``'s metric."""
        idx = np.asarray(instruction_indices)
        traj = rollout_instructions(self._check(task), self.act, idx, codes=codes)
        return task.score(traj, idx), traj

    def save(self, path) -> Path:
        """Write ``path/``: ``weights.pt`` (a torch state dict) and ``bc.json``, each atomically; returns it."""
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        buf = io.BytesIO()
        torch.save(self.net.state_dict(), buf)
        write_bytes_atomic(path / "weights.pt", buf.getvalue())
        meta = {"format": "goalmap.baselines.bc/1", "config": self.config.to_dict(), "spec": self.spec,
                "loss_curve": self.loss_curve, "files": file_digests(path, ["weights.pt"])}
        write_bytes_atomic(path / "bc.json", json.dumps(meta, indent=1).encode())
        return path

    @classmethod
    def load(cls, path, task: Task | None = None) -> "BCFollower":
        """Read a follower written by :meth:`save` (the state dict with ``weights_only=True``); with ``task``,
        checked to fit it."""
        path = Path(path)
        meta_path, w_path = path / "bc.json", path / "weights.pt"
        for p in (meta_path, w_path):
            if not p.is_file():
                raise FileNotFoundError(f"no saved BC follower at {path} (missing {p.name})")
        try:
            meta = json.loads(meta_path.read_text())
            config = BCConfig.from_dict(meta["config"])
            spec, loss_curve = meta["spec"], meta["loss_curve"]
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ValueError(f"{meta_path} is not a saved BC follower: {exc}") from exc
        if meta.get("format") != "goalmap.baselines.bc/1":
            raise ValueError(f"{meta_path} has an unknown format {meta.get('format')!r}")
        check_digests(path, meta.get("files") or {})
        net = _network(spec["observation_dim"], config.hidden, spec["act_dim"])
        try:
            state = torch.load(w_path, map_location="cpu", weights_only=True)
            net.load_state_dict(state)
        except Exception as exc:  # truncated file, or weights of another shape
            raise ValueError(f"{w_path} does not hold the weights of this network: {exc}") from exc
        if not all(bool(torch.isfinite(p).all()) for p in net.parameters()):
            raise ValueError(f"{w_path} is corrupted: its weights are not finite")
        follower = cls(net, config, spec, loss_curve)
        if task is not None:
            follower._check(task)
        return follower


@phase("BC fit")
def train(task: Task, demos: Demos, *, seed: int = 0, config: BCConfig | None = None,
          progress: bool = False) -> BCFollower:
    """Clone the demonstrator: MSE between the network's and the demonstrated actions.

    Same ``seed``: the same weights (CPU).
    """
    task = check_task(task)
    demos = _check_demos(task, demos)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    config = BCConfig() if config is None else config
    if not isinstance(config, BCConfig):
        raise TypeError(f"config must be a BCConfig, got {type(config).__name__}")
    x_np, y_np = pairs(task, demos)
    spec = BCFollower._spec(task, demos)
    with torch_threads(config.torch_threads):
        torch.manual_seed(seed)
        gen = torch.Generator().manual_seed(seed)
        net = _network(spec["observation_dim"], config.hidden, task.act_dim)
        follower = BCFollower(net, config, spec, [])
        x, y = follower._inputs(x_np), torch.as_tensor(y_np)
        opt = torch.optim.Adam(net.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)
        m = len(x)
        for _ in tqdm(range(config.epochs), desc=f"BC {task.name}", disable=not progress, leave=False):
            perm = torch.randperm(m, generator=gen)
            total = 0.0
            for start in range(0, m, config.batch_size):
                b = perm[start : start + config.batch_size]
                loss = ((net(x[b]) - y[b]) ** 2).mean()  # MSE on the demonstrator's actions
                opt.zero_grad()
                loss.backward()
                opt.step()
                total += float(loss.detach()) * len(b)
            follower.loss_curve.append(total / m)
        net.eval()
        return follower


def demo_curve(task: Task, n_demos_grid, *, seed: int = 0, config: BCConfig | None = None,
               progress: bool = False, return_last: bool = False):
    """BC's score against the number of demonstrations per instruction.

    Draws ``max(n_demos_grid)`` demonstrations per instruction once (seeded)
    and clones the first ``n`` of each for every ``n`` of the grid, so the
    sets are nested. Returns ``[{"demos": n, "steps": demo env steps,
    "score": mean score, "scores": per instruction}, ...]``; with ``return_last``, also the
    follower cloned from the most demonstrations: ``(curve, follower)``.
    """
    task = check_task(task)
    grid = list(n_demos_grid)
    if not grid or any(isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1 for n in grid):
        raise ValueError(f"n_demos_grid must hold positive ints, got {grid!r}")
    top = int(max(grid))
    demos = task.demonstrate(top, seed)
    rank = np.arange(len(demos)) % top  # demonstrate() lays rows out instruction by instruction
    out = []
    for n in tqdm(sorted(set(int(g) for g in grid)), desc="BC demo curve", disable=not progress, leave=False):
        sub = demos.subset(np.nonzero(rank < n)[0])
        last = train(task, sub, seed=seed, config=config)
        scores = last.evaluate(task)
        out.append({"demos": n, "steps": sub.steps, "score": float(scores.mean()), "scores": scores.tolist()})
    return (out, last) if return_last else out


__all__ = ["BCConfig", "BCFollower", "demo_curve", "pairs", "train"]
