"""Closed-loop MLP controllers held as flat parameter vectors.

A population of controllers is one ``(n, param_dim)`` array, so that the
Goal Exploration Process can perturb, store and roll out many at once
(paper section 3.3.1). One hidden layer of 16 tanh units and a tanh output
scaled to the action bounds are ours (the book, chapter 2).

Layout of one parameter vector, row-major::

    [ W1 (in_dim x hidden) | b1 (hidden) | W2 (hidden x act_dim) | b2 (act_dim) ]

The input is the observation times ``obs_scale`` (so that every arena's
positions span about ``[-1, 1]``), optionally followed by the phase ``t / T``.
The forward pass runs in float32 (ours: twice as fast as float64 on a
population, and the observations are float32 anyway); parameters are kept in
float64.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


class Weights(NamedTuple):
    """A population's parameters unpacked into float32 layer arrays, laid out for the forward pass."""

    W1: np.ndarray  # (in_dim, n, hidden): W1[k] is contiguous
    b1: np.ndarray  # (n, hidden)
    W2: np.ndarray  # (n, hidden, act_dim)
    b2: np.ndarray  # (n, act_dim)

    def take(self, idx: np.ndarray) -> "Weights":
        """The sub-population at rows ``idx``."""
        return Weights(self.W1[:, idx], self.b1[idx], self.W2[idx], self.b2[idx])


@dataclass(frozen=True)
class MLPPolicy:
    """A population of ``obs -> action`` MLP controllers."""

    obs_dim: int
    """Size of the observation (2: a position)."""
    act_dim: int
    """Size of the action."""
    act_low: tuple[float, ...]
    """Lower action bounds, one per action dimension."""
    act_high: tuple[float, ...]
    """Upper action bounds, one per action dimension."""
    horizon: int
    """Episode step limit ``T``, used for the phase input ``t / T``."""
    hidden: int = 16
    """Hidden tanh units (ours)."""
    obs_scale: float = 1.0
    """Observation multiplier so that inputs span about [-1, 1] (ours)."""
    phase: bool = False
    """Append the phase ``t / T`` to the input (measured in chapter 2)."""

    @property
    def in_dim(self) -> int:
        """Input size (derived): ``obs_dim`` plus one if the phase is used."""
        return self.obs_dim + int(self.phase)

    @property
    def param_dim(self) -> int:
        """Parameters of one controller (derived)."""
        return self.in_dim * self.hidden + self.hidden + self.hidden * self.act_dim + self.act_dim

    def unpack(self, params: np.ndarray) -> Weights:
        """Split ``(n, param_dim)`` parameters into float32 layer arrays (the forward pass runs in float32)."""
        params = np.asarray(params, dtype=np.float64)
        if params.ndim != 2 or params.shape[1] != self.param_dim:
            raise ValueError(
                f"params must have shape (n, {self.param_dim}), got {params.shape}"
            )
        n, i, h, a = len(params), self.in_dim, self.hidden, self.act_dim
        o1 = i * h
        o2 = o1 + h
        o3 = o2 + h * a
        f32 = np.float32
        return Weights(
            np.ascontiguousarray(params[:, :o1].reshape(n, i, h).transpose(1, 0, 2), dtype=f32),
            np.ascontiguousarray(params[:, o1:o2], dtype=f32),
            np.ascontiguousarray(params[:, o2:o3].reshape(n, h, a), dtype=f32),
            np.ascontiguousarray(params[:, o3:], dtype=f32),
        )

    def forward(self, w: Weights, obs: np.ndarray, t: int) -> np.ndarray:
        """Actions ``(n, act_dim)`` (float32) of the population ``w`` at observations ``obs`` and step ``t``."""
        x = np.asarray(obs, dtype=np.float32)
        if self.obs_scale != 1.0:
            x = x * np.float32(self.obs_scale)
        z = w.b1 + x[:, 0, None] * w.W1[0]
        for k in range(1, self.obs_dim):  # in_dim is 2 or 3: a loop beats a batched matmul
            z += x[:, k, None] * w.W1[k]
        if self.phase:
            z += np.float32(t / self.horizon) * w.W1[self.obs_dim]
        np.tanh(z, out=z)
        out = np.einsum("nh,nha->na", z, w.W2)
        out += w.b2
        np.tanh(out, out=out)
        if self._unit_bounds:
            return out
        low = np.asarray(self.act_low, dtype=np.float32)
        high = np.asarray(self.act_high, dtype=np.float32)
        return low + (out + 1.0) * (0.5 * (high - low))

    @property
    def _unit_bounds(self) -> bool:
        return all(v == -1.0 for v in self.act_low) and all(v == 1.0 for v in self.act_high)

    def act(self, params: np.ndarray, obs: np.ndarray, t: int) -> np.ndarray:
        """Actions of flat ``params`` rows at ``obs``: ``forward(unpack(params), obs, t)``."""
        return self.forward(self.unpack(params), obs, t)

    def sample(self, n: int, rng: np.random.Generator, low: float = -1.0, high: float = 1.0):
        """``n`` parameter vectors drawn ``~ U[low, high]`` (the GEP bootstrap)."""
        return rng.uniform(low, high, size=(n, self.param_dim))
