"""The data types every layer shares: batches of trajectories and of demonstrations.

A trajectory is ``o_0 .. o_T``, padded after its end ``T`` (a wall, a
target, the step limit) with its last observation, so that a batch is one
array. Nothing here knows an environment: :mod:`goalmap.method.buffer`,
:mod:`goalmap.method.encoders` and the metrics read these without MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from goalmap.core import metrics


def pad_after_end(obs: np.ndarray, lengths: np.ndarray) -> None:
    """In place: ``obs[i, t] = obs[i, lengths[i]]`` for every ``t > lengths[i]``."""
    T1 = obs.shape[1]
    after = np.arange(T1)[None, :] > lengths[:, None]
    if after.any():
        last = obs[np.arange(len(obs)), lengths]
        obs[after] = np.broadcast_to(last[:, None, :], obs.shape)[after]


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
        if len(self.lengths) and (self.lengths.min() < 0 or self.lengths.max() > self.obs.shape[1] - 1):
            raise ValueError(f"lengths must lie in [0, {self.obs.shape[1] - 1}] (the steps of each row), got "
                             f"{self.lengths.min()} to {self.lengths.max()}")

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

    def _summary(self) -> str:
        span = f"{self.lengths.min()} to {self.lengths.max()}" if len(self) else "none"
        return f"n={len(self)}, obs={_shape(self.obs)} {self.obs.dtype}, lengths {span}, steps={self.steps:,}"

    def __repr__(self) -> str:  # sizes only: a batch holds thousands of observations
        return f"{type(self).__name__}({self._summary()})"


@dataclass(repr=False)  # the sizes of Trajectories' repr, and those of the fields it has
class Demos(Trajectories):
    """Demonstrations: trajectories plus their instructions and the demonstrator's actions."""

    instruction_indices: np.ndarray = field(default=None)
    """``(n,)`` index of the instruction each row demonstrates."""
    actions: np.ndarray = field(default=None)
    """``(n, max_steps, act_dim)`` actions, zero after the end. Only behaviour cloning reads them."""
    codes: np.ndarray | None = field(default=None)
    """Optional ``(n, code_dim)``: the code of each row's own instruction, when demonstrations of one
    instruction are labelled differently (an English sentence each, :func:`goalmap.language.label_demos`);
    the follower then trains ``Dist_phi`` on these instead of the task's instruction codes."""
    sentences: np.ndarray | None = field(default=None)
    """Optional ``(n,)``: the sentence each row was labelled with (``codes`` are their embeddings)."""
    observed: np.ndarray | None = field(default=None)
    """Optional ``(n, max_steps + 1, controller_dim)``: what the demonstrator's controller observed, in an
    arena whose observations hold more than the position (:attr:`goalmap.envs.Environment.position`); ``obs``
    are the positions. Only behaviour cloning reads them."""
    tries: np.ndarray | None = field(default=None)
    """Optional ``(n,)``: how many tries each row took (a demonstrator that redoes a missed demonstration)."""

    def subset(self, idx) -> "Demos":
        extra = {name: None if getattr(self, name) is None else np.asarray(getattr(self, name))[idx]
                 for name in ("codes", "sentences", "observed", "tries")}
        return Demos(self.obs[idx], self.lengths[idx], self.instruction_indices[idx], self.actions[idx], **extra)

    def trajectories(self) -> Trajectories:
        """The observations only: what the method of the paper is given."""
        return Trajectories(self.obs, self.lengths)

    def __repr__(self) -> str:
        parts = [self._summary()]
        if self.instruction_indices is not None:
            parts.append(f"instructions={len(np.unique(self.instruction_indices))}")
        optional = ("actions", "codes", "sentences", "observed", "tries")
        parts += [f"{name}={_shape(getattr(self, name))}" for name in optional if getattr(self, name) is not None]
        return f"Demos({', '.join(parts)})"


def _shape(a) -> str:
    return "x".join(str(d) for d in np.shape(a)) or "()"


def own_codes(demos, code_dim: int) -> np.ndarray | None:
    """``demos.codes`` as a checked float64 ``(n, code_dim)`` array, or ``None`` when the demos carry none."""
    codes = getattr(demos, "codes", None)
    if codes is None:
        return None
    try:
        codes = np.asarray(codes, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"demos.codes must be a numeric array of shape (n, {code_dim})") from exc
    n = len(np.asarray(demos.obs))
    if codes.shape != (n, code_dim):
        raise ValueError(f"demos.codes must have shape ({n}, {code_dim}): one code per demonstration, of the "
                         f"task's code size, got {codes.shape}")
    if not np.all(np.isfinite(codes)):
        raise ValueError("demos.codes must be finite (no NaN or inf)")
    return codes
