"""The trajectory autoencoder ``f_traj`` (``"gru-autoencoder"``), the trajectory task's default encoder.

The latent code of a GRU sequence-to-sequence autoencoder (Sutskever et al.
2014, Cho et al. 2014) trained on the buffer's trajectories. The paper
defers the autoencoder's details to a supplement that was not published, so
its architecture and training settings are ours and live in
:class:`AutoencoderConfig`: a GRU reads the valid observations of each
trajectory (its state is read after the last valid step, so the padding
after it is never seen), a linear layer maps that hidden state to the latent
code, and a second GRU, given the code and the phase ``t / T`` at every
step, writes back the whole padded trajectory (the agent stays at its last
position after the end, so the code must also hold where and when the
trajectory ended).
"""

from __future__ import annotations

import copy
import sys
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn
from tqdm import tqdm  # text bars: tqdm.auto warns in notebooks without ipywidgets

from goalmap.core.boxes import as_bounds, from_unit, to_unit
from goalmap.core.checks import check_positive_int
from goalmap.core.progress import early_stop_note
from goalmap.core.threads import torch_threads
from goalmap.core.timing import phase
from goalmap.core.trajectories import Trajectories
from goalmap.method.encoders import check_trajectories, register_encoder

__all__ = ["AutoencoderConfig", "Seq2SeqAutoencoder", "TrajectoryEncoder", "torch_threads"]


def _lengths(lengths) -> torch.Tensor:
    """Trajectory lengths as a fresh int64 tensor (buffers hand out read-only views)."""
    return torch.from_numpy(np.array(lengths, dtype=np.int64))


@dataclass(frozen=True)
class AutoencoderConfig:
    """Architecture and training of the trajectory autoencoder ``f_traj`` (all ours)."""

    latent_dim: int = 8
    """Size of the latent code ``h``."""
    hidden: int = 32
    """GRU hidden units, encoder and decoder alike."""
    epochs: int = 60
    """Largest number of passes over the training trajectories."""
    batch_size: int = 64
    """Trajectories per mini-batch."""
    lr: float = 1e-2
    """Adam learning rate."""
    holdout: float = 0.1
    """Fraction of the trajectories held out for early stopping."""
    patience: int = 10
    """Stop after this many epochs without a better held-out loss; the best weights are kept."""
    max_trajectories: int | None = 2_000
    """Train on at most this many trajectories (a seeded random subset); ``None``: all. On a
    100k-step buffer, 1,000 trajectories gave the same follower score as 20,000 within one seed's
    noise at half the fit time; 2,000 keeps a margin."""
    threads: int | None = 1
    """Torch threads while training (``None``: torch's default)."""

    def __post_init__(self):
        for name in ("latent_dim", "hidden", "epochs", "batch_size", "patience"):
            value = getattr(self, name)
            check_positive_int(value, name)
        if not self.lr > 0:
            raise ValueError(f"lr must be positive, got {self.lr!r}")
        if not 0 < self.holdout < 1:
            raise ValueError(f"holdout must lie in (0, 1), got {self.holdout!r}")
        if self.max_trajectories is not None and self.max_trajectories < 2:
            raise ValueError(f"max_trajectories must be >= 2 or None, got {self.max_trajectories!r}")

    def to_dict(self) -> dict:
        """The settings as a JSON-ready dict."""
        return asdict(self)


class Seq2SeqAutoencoder(nn.Module):
    """GRU encoder -> latent code -> GRU decoder, over padded variable-length trajectories."""

    def __init__(self, obs_dim: int, horizon: int, latent_dim: int, hidden: int):
        super().__init__()
        self.obs_dim, self.horizon = obs_dim, horizon
        self.encoder = nn.GRU(obs_dim, hidden, batch_first=True)
        self.to_latent = nn.Linear(hidden, latent_dim)
        self.from_latent = nn.Linear(latent_dim, hidden)
        self.decoder = nn.GRU(latent_dim + 1, hidden, batch_first=True)
        self.readout = nn.Linear(hidden, obs_dim)
        self.register_buffer("phase", torch.linspace(0.0, 1.0, horizon + 1))

    def encode(self, x: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        """Codes ``(n, latent_dim)`` of ``x`` ``(n, T + 1, obs_dim)`` with ``lengths + 1`` valid steps.

        The GRU runs over the padded rows and each row's state is read after its last valid step: a
        forward GRU's state there does not depend on the padding after it, so this is the state a packed
        sequence would give (equal in the forward pass; training agrees to float rounding, about 1e-7
        after a few epochs), at up to 2.5 times less time on MassPoint's 50-step trajectories."""
        out, _ = self.encoder(x)
        return self.to_latent(out[torch.arange(len(x)), lengths])

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """The padded trajectories ``(n, T + 1, obs_dim)`` that codes ``z`` stand for."""
        n, steps = len(z), self.horizon + 1
        inputs = torch.cat([z[:, None, :].expand(n, steps, z.shape[1]),
                            self.phase[None, :, None].expand(n, steps, 1)], dim=2)
        h0 = torch.tanh(self.from_latent(z))[None]
        out, _ = self.decoder(inputs, h0)
        return self.readout(out)

    def forward(self, x, lengths):
        """Reconstruction of ``x``."""
        return self.decode(self.encode(x, lengths))


@register_encoder
class TrajectoryEncoder:
    """``f_traj``: the latent code of a GRU seq2seq autoencoder of trajectories.

    Build one with :meth:`fit`. Observations are mapped to about ``[-1, 1]``
    with ``bounds`` (the arena) before they reach the network.
    """

    name = "gru-autoencoder"
    warm_starts = True  # fit(init=...) starts from another fit's weights
    Config = AutoencoderConfig

    def __init__(self, model: Seq2SeqAutoencoder, bounds, config: AutoencoderConfig,
                 loss_curve: dict | None = None):
        self.model = model.eval()
        self.bounds = as_bounds(bounds)
        self.config = config
        self.loss_curve = loss_curve or {"train": [], "holdout": []}
        """Per epoch: mean reconstruction MSE (normalised units) on the training and held-out trajectories."""

    @property
    def latent_dim(self) -> int:
        """Size of ``h``."""
        return self.config.latent_dim

    @property
    def horizon(self) -> int:
        """``T``: trajectories have ``T + 1`` observations."""
        return self.model.horizon

    # -- normalisation -----------------------------------------------------------------
    def _to_net(self, obs: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(to_unit(obs, self.bounds).astype(np.float32))

    def _from_net(self, x: torch.Tensor) -> np.ndarray:
        return from_unit(x.numpy().astype(np.float64), self.bounds)

    def _check(self, trajectories) -> Trajectories:
        tr = check_trajectories(trajectories)
        if tr.obs.shape[1:] != (self.horizon + 1, len(self.bounds[0])):
            raise ValueError(f"trajectories.obs must be (n, {self.horizon + 1}, {len(self.bounds[0])}), "
                             f"got {tr.obs.shape}")
        return tr

    # -- use ---------------------------------------------------------------------------
    @torch.no_grad()
    @phase("encoding")
    def encode(self, trajectories, batch_size: int = 4096) -> np.ndarray:
        """``(n, latent_dim)`` float64 latent codes ``h = f_traj(tau)``."""
        tr = self._check(trajectories)
        out = [self.model.encode(self._to_net(tr.obs[i : i + batch_size]), _lengths(tr.lengths[i : i + batch_size]))
               for i in range(0, len(tr), batch_size)]
        if not out:
            return np.zeros((0, self.latent_dim))
        return torch.cat(out).numpy().astype(np.float64)

    @torch.no_grad()
    def reconstruct(self, trajectories) -> np.ndarray:
        """``(n, T + 1, obs_dim)`` the autoencoder's reconstruction of each trajectory, in arena units."""
        tr = self._check(trajectories)
        return self._from_net(self.model(self._to_net(tr.obs), _lengths(tr.lengths)))

    def reconstruction_error(self, trajectories) -> np.ndarray:
        """``(n,)`` mean distance between each trajectory's observations and their reconstruction."""
        tr = self._check(trajectories)
        return np.linalg.norm(self.reconstruct(tr) - tr.obs, axis=-1).mean(axis=1)

    # -- training ----------------------------------------------------------------------
    @classmethod
    @phase("encoder fit")
    def fit(cls, trajectories, bounds, *, config: AutoencoderConfig | None = None, seed: int = 0,
            progress: bool = False, init: "TrajectoryEncoder | None" = None) -> "TrajectoryEncoder":
        """Train the autoencoder on ``trajectories`` (the buffer's) and return the encoder.

        ``bounds`` is the observation box ``(low, high)``. Mini-batch Adam on
        the mean squared reconstruction error of the padded trajectories,
        with early stopping on a held-out split (ours). ``init`` (optional):
        an encoder of the same architecture whose weights start the training
        (a warm start, e.g. from the fit on a smaller budget of the same buffer).
        """
        config = config or AutoencoderConfig()
        tr = check_trajectories(trajectories)
        if len(tr) < 2:
            raise ValueError(f"trajectories must hold at least 2 trajectories to train f_traj, got {len(tr)}")
        low, high = as_bounds(bounds)
        if low.shape != (tr.obs.shape[2],) or high.shape != low.shape:
            raise ValueError(f"bounds must be two arrays of shape ({tr.obs.shape[2]},)")
        rng = np.random.default_rng(seed)
        idx = rng.permutation(len(tr))
        if config.max_trajectories is not None:
            idx = idx[: config.max_trajectories]
        n_hold = max(1, int(round(config.holdout * len(idx))))
        hold_idx, train_idx = idx[:n_hold], idx[n_hold:]
        torch.manual_seed(seed)
        gen = torch.Generator().manual_seed(seed)
        model = Seq2SeqAutoencoder(tr.obs.shape[2], tr.obs.shape[1] - 1, config.latent_dim, config.hidden)
        if init is not None:
            if not isinstance(init, cls):
                raise TypeError(f"init must be a {cls.__name__} or None, got {type(init).__name__}")
            if (init.config.latent_dim, init.config.hidden, init.horizon) != (config.latent_dim, config.hidden,
                                                                                tr.obs.shape[1] - 1):
                raise ValueError("init must have the same latent size, hidden units and horizon as this fit")
            model.load_state_dict(init.model.state_dict())
        enc = cls(model, (low, high), config)
        x_all = enc._to_net(tr.obs)
        l_all = _lengths(tr.lengths)
        x_tr, l_tr = x_all[train_idx], l_all[train_idx]
        x_ho, l_ho = x_all[hold_idx], l_all[hold_idx]
        with torch_threads(config.threads):
            curve = enc._train(x_tr, l_tr, x_ho, l_ho, gen, progress)
        enc.loss_curve = curve
        return enc

    def _train(self, x_tr, l_tr, x_ho, l_ho, gen, progress) -> dict:
        config, model = self.config, self.model
        opt = torch.optim.Adam(model.parameters(), lr=config.lr)
        best, best_state, since = np.inf, copy.deepcopy(model.state_dict()), 0
        curve = {"train": [], "holdout": []}
        bar = tqdm(range(config.epochs), desc="f_traj autoencoder", disable=not progress, leave=False)
        for epoch in bar:
            model.train()
            perm = torch.randperm(len(x_tr), generator=gen)
            total = 0.0
            for start in range(0, len(perm), config.batch_size):
                b = perm[start : start + config.batch_size]
                loss = torch.mean((model(x_tr[b], l_tr[b]) - x_tr[b]) ** 2)
                opt.zero_grad()
                loss.backward()
                opt.step()
                total += loss.item() * len(b)
            model.eval()
            with torch.no_grad():
                hold = torch.mean((model(x_ho, l_ho) - x_ho) ** 2).item()
            curve["train"].append(total / max(len(x_tr), 1))
            curve["holdout"].append(hold)
            bar.set_postfix(train=f"{curve['train'][-1]:.2e}", holdout=f"{hold:.2e}")
            if hold < best:
                best, best_state, since = hold, copy.deepcopy(model.state_dict()), 0
            else:
                since += 1
                if since >= config.patience:
                    if progress:  # a bar that stops short, said as such
                        bar.write(early_stop_note("f_traj autoencoder", epoch + 1, config.epochs, config.patience,
                                                  int(np.argmin(curve["holdout"])) + 1), file=sys.stderr)
                    break
        model.load_state_dict(best_state)
        self.model = model.eval()
        return curve

    # -- saving ------------------------------------------------------------------------
    def state(self) -> dict:
        """JSON-ready description: config, bounds, horizon and loss curve (weights: :attr:`model`)."""
        return {"name": self.name, "config": self.config.to_dict(), "horizon": self.horizon,
                "obs_dim": self.model.obs_dim, "bounds": [b.tolist() for b in self.bounds],
                "loss_curve": self.loss_curve}

    def weights(self) -> dict:
        """The autoencoder's state dict."""
        return self.model.state_dict()

    @classmethod
    def from_state(cls, state: dict, state_dict: dict) -> "TrajectoryEncoder":
        """Rebuild an encoder from :meth:`state` and the model's ``state_dict``."""
        if state_dict is None:
            raise ValueError(f"encoder {cls.name!r} needs its saved weights")
        config = AutoencoderConfig(**state["config"])
        model = Seq2SeqAutoencoder(int(state["obs_dim"]), int(state["horizon"]), config.latent_dim, config.hidden)
        model.load_state_dict(state_dict)
        return cls(model, tuple(np.asarray(b) for b in state["bounds"]), config, state["loss_curve"])

