"""Trajectory encoders ``f``: a trajectory ``tau = (o_0, ..., o_T)`` -> a representation ``h``.

The distance function is trained to regress ``||f(tau_c) - f(tau_g)||``
(paper Eq. 2), so ``f`` decides what "close to the instruction" means
(paper section 3.2.1):

- :class:`GoalEncoder` (``"final-observation"``), ``f_goal(tau) = o_T``, the
  goal task's default;
- :class:`TrajectoryEncoder` (``"gru-autoencoder"``), ``f_traj``, the
  trajectory task's default: the latent code of a GRU sequence-to-sequence
  autoencoder (Sutskever et al. 2014, Cho et al. 2014) trained on the
  buffer's trajectories.

An encoder is one class behind a small protocol (:class:`Encoder`): a
``name``, a ``Config`` dataclass (or ``None``), ``fit``, ``encode``,
``state`` and ``from_state``. Classes are found through a registry keyed by
that name (:func:`register_encoder`, :func:`get_encoder`), which is also the
name stored in a saved follower: add an encoder by writing its class and
registering it, then name it in ``FollowerConfig(encoder=...)``.

The autoencoder ``f_traj`` is in :mod:`goalmap.method.autoencoder`.
"""

from __future__ import annotations

from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from goalmap.core.plugins import note_registration
from goalmap.core.trajectories import Trajectories

__all__ = ["ENCODERS", "Encoder", "GoalEncoder", "check_trajectories", "get_encoder", "register_encoder",
           "unregister_encoder"]


@runtime_checkable
class Encoder(Protocol):
    """What the follower needs of a trajectory encoder ``f``."""

    name: ClassVar[str]
    """Registry key, also stored in saved followers."""
    Config: ClassVar[type | None]
    """The dataclass of its settings (``None``: it has none)."""
    warm_starts: ClassVar[bool]
    """Whether its ``fit`` takes ``init=`` (an encoder of its own kind to start from); ``False`` if not
    declared (:func:`register_encoder` sets it)."""
    compares_pairs: ClassVar[bool]
    """Whether it compares trajectories its own way: then it has ``pair_distances(demos, trajectories)``,
    the ``(n_demos, n)`` distances ``Dist_phi`` regresses instead of ``||f(tau_c) - f(tau_g)||``;
    ``False`` if not declared."""

    @property
    def latent_dim(self) -> int:
        """Size of ``h = f(tau)``."""

    @classmethod
    def fit(cls, trajectories, bounds, *, config=None, seed: int = 0, progress: bool = False) -> "Encoder":
        """An encoder for trajectories like ``trajectories`` (the buffer's), observations in ``bounds``.

        An encoder that declares :attr:`warm_starts` also takes ``init=`` (an encoder of its own kind):
        :meth:`goalmap.method.follower.InstructionFollower.fit` passes ``init`` only to such encoders."""

    def encode(self, trajectories) -> np.ndarray:
        """``(n, latent_dim)`` float64 codes of ``trajectories``."""

    def state(self) -> dict:
        """A JSON-ready description, ``"name"`` included."""

    def weights(self) -> dict | None:
        """A torch state dict to save beside :meth:`state` (``None``: nothing learnt)."""

    @classmethod
    def from_state(cls, state: dict, weights: dict | None) -> "Encoder":
        """The inverse of :meth:`state` and :meth:`weights`."""


#: Encoder classes by name (:func:`register_encoder`).
ENCODERS: dict[str, type] = {}


def register_encoder(cls: type, *, replace: bool = False) -> type:
    """Add an encoder class (see :class:`Encoder`) under ``cls.name``; returns it (a class decorator)."""
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name:
        raise TypeError(f"an encoder class needs a str attribute 'name', got {name!r}")
    missing = [m for m in ("fit", "encode", "state", "weights", "from_state", "Config") if not hasattr(cls, m)]
    if missing:
        raise TypeError(f"encoder {name!r} lacks {missing} (see goalmap.method.encoders.Encoder)")
    if name in ENCODERS and ENCODERS[name] is not cls and not replace:
        raise ValueError(f"an encoder named {name!r} is already registered")
    for flag in ("warm_starts", "compares_pairs"):
        value = getattr(cls, flag, False)
        if not isinstance(value, bool):
            raise TypeError(f"{flag} of encoder {name!r} must be a bool, got {value!r}")
        setattr(cls, flag, value)
    if cls.compares_pairs and not callable(getattr(cls, "pair_distances", None)):
        raise TypeError(f"encoder {name!r} declares compares_pairs but has no pair_distances method")
    ENCODERS[name] = cls
    note_registration()  # the module that registered it: a sweep's workers import it
    return cls


def unregister_encoder(name: str) -> type:
    """Remove the encoder ``name`` from the registry; returns its class."""
    return ENCODERS.pop(get_encoder(name).name)


def get_encoder(name: str) -> type:
    """The encoder class registered as ``name``."""
    if name not in ENCODERS:
        raise ValueError(f"encoder must be one of {tuple(ENCODERS)}, got {name!r}")
    return ENCODERS[name]


def check_trajectories(trajectories, name="trajectories") -> Trajectories:
    """``trajectories`` as a :class:`Trajectories`, checked (shapes, lengths, finite): ``TypeError`` or
    ``ValueError`` naming ``name`` otherwise."""
    obs = getattr(trajectories, "obs", None)
    lengths = getattr(trajectories, "lengths", None)
    if obs is None or lengths is None:
        raise TypeError(f"{name} must have .obs and .lengths (a Trajectories), got {type(trajectories).__name__}")
    obs = np.asarray(obs)
    lengths = np.asarray(lengths)
    if obs.ndim != 3 or lengths.shape != (len(obs),):
        raise ValueError(f"{name}.obs must be (n, T + 1, d) and .lengths (n,), got {obs.shape} and {lengths.shape}")
    if len(obs) and (lengths.min() < 0 or lengths.max() > obs.shape[1] - 1):
        raise ValueError(f"{name}.lengths must lie in [0, {obs.shape[1] - 1}]")
    if not np.all(np.isfinite(obs)):
        raise ValueError(f"{name}.obs must be finite")
    return Trajectories(obs, lengths)


@register_encoder
class GoalEncoder:
    """``f_goal(tau) = o_T``: the final observation (the goal task's encoder)."""

    name = "final-observation"
    Config = None

    def __init__(self, obs_dim: int = 2):
        self.obs_dim = int(obs_dim)

    @classmethod
    def fit(cls, trajectories, bounds=None, *, config=None, seed: int = 0, progress: bool = False) -> "GoalEncoder":
        """Nothing to learn: the encoder of ``trajectories``' observations."""
        if config is not None:
            raise ValueError(f"encoder {cls.name!r} has no settings, got config={config!r}")
        return cls(check_trajectories(trajectories).obs.shape[2])

    @property
    def latent_dim(self) -> int:
        """Size of ``h`` (derived): the observation size."""
        return self.obs_dim

    def encode(self, trajectories) -> np.ndarray:
        """``(n, obs_dim)`` float64 final observations."""
        tr = check_trajectories(trajectories)
        if tr.obs.shape[2] != self.obs_dim:
            raise ValueError(f"trajectories must have obs_dim {self.obs_dim}, got {tr.obs.shape[2]}")
        return tr.final.astype(np.float64)

    def state(self) -> dict:
        """JSON-ready description (there is nothing to learn)."""
        return {"name": self.name, "obs_dim": self.obs_dim}

    def weights(self) -> None:
        """Nothing learnt, nothing to save."""
        return None

    @classmethod
    def from_state(cls, state: dict, weights=None) -> "GoalEncoder":
        """The inverse of :meth:`state`."""
        return cls(int(state["obs_dim"]))
