"""The distance function ``Dist_phi(c, g)`` and its training (Algorithm 1 of the paper).

``Dist_phi`` tells how far a goal ``g`` is from what instruction ``c`` asks
for (paper section 3.2.2). It never sees a distance between ``c`` and ``g``
directly: it regresses the distance between the encodings of a
demonstration of ``c`` and of a buffer trajectory that reached ``g``,

    d(tau_c, tau_g) = || f(tau_c) - f(tau_g) ||_2                      (Eq. 2)
    L_phi = | Dist_phi(c, g) - d(tau_c, tau_g) |                       (Eq. 3)

with mini-batches of pairs ``(tau_c, tau_g)`` (Algorithm 1). Demonstrations
only contribute their observations, through ``f``; their actions are never
used.

``Dist_phi`` is an MLP with one hidden layer on ``concat(c, g)`` (paper:
"a one-layer fully-connected network"). Ours, in :class:`DistanceConfig`:
its width, ReLU units, goals mapped to ``[-1, 1]`` by the goal bounds, the
target divided by its mean so the network works in units of about one,
Adam, and early stopping on a held-out split of the buffer entries (their
pairs with every demonstration are never trained on).

Evaluating ``Dist_phi`` is the inner loop of the cross-entropy method and of
the enumeration over the buffer, so :meth:`DistanceFunction.objective` splits
the first layer, ``W [c; g] = W_c c + W_g g``, and computes ``W_c c`` once
per instruction rather than once per sampled goal.
"""

from __future__ import annotations

import copy
import sys
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn
from tqdm import tqdm  # text bars: tqdm.auto warns in notebooks without ipywidgets

from goalmap.core.boxes import as_bounds, to_unit
from goalmap.core.checks import check_positive_int
from goalmap.core.progress import early_stop_note
from goalmap.core.threads import torch_threads
from goalmap.core.timing import phase


@dataclass(frozen=True)
class DistanceConfig:
    """Architecture and training of ``Dist_phi`` (all ours: the paper gives none)."""

    hidden: int = 128
    """Hidden ReLU units of the one-hidden-layer MLP."""
    lr: float = 3e-3
    """Adam learning rate."""
    batch_size: int = 512
    """Pairs ``(tau_c, tau_g)`` per mini-batch (Algorithm 1, line 3)."""
    batches_per_epoch: int = 100
    """Mini-batches between two checks of the held-out loss."""
    epochs: int = 150
    """Largest number of epochs."""
    patience: int = 15
    """Stop after this many epochs without a better held-out loss; the best weights are kept."""
    holdout: float = 0.1
    """Fraction of the pairs held out to measure the held-out loss (never trained on)."""
    split: str = "pairs"
    """What is held out: ``"pairs"`` (random pairs of demo and buffer entry) or ``"goals"`` (buffer
    entries with all their pairs). ``Dist_phi`` is only ever needed at the buffer's goals (directly
    by enumeration, or through the nearest one after CEM), so what must generalise is the pairing
    with new demonstrations, which ``"pairs"`` measures."""
    max_holdout_pairs: int = 50_000
    """Held-out pairs evaluated per epoch (a fixed seeded sample when there are more)."""
    threads: int | None = 1
    """Torch threads while training (``None``: torch's default)."""

    def __post_init__(self):
        for name in ("hidden", "batch_size", "batches_per_epoch", "epochs", "patience", "max_holdout_pairs"):
            value = getattr(self, name)
            check_positive_int(value, name)
        if not self.lr > 0:
            raise ValueError(f"lr must be positive, got {self.lr!r}")
        if not 0 < self.holdout < 1:
            raise ValueError(f"holdout must lie in (0, 1), got {self.holdout!r}")
        if self.split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {self.split!r}")

    def to_dict(self) -> dict:
        """The settings as a JSON-ready dict."""
        return asdict(self)


class DistanceNet(nn.Module):
    """``Dist_phi``: ``concat(c, g) -> Linear -> ReLU -> Linear -> distance`` (normalised units)."""

    def __init__(self, code_dim: int, goal_dim: int, hidden: int):
        super().__init__()
        self.code_dim, self.goal_dim = code_dim, goal_dim
        self.hidden = nn.Linear(code_dim + goal_dim, hidden)
        self.out = nn.Linear(hidden, 1)

    def forward(self, codes: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
        """``(n,)`` outputs for ``codes`` ``(n, code_dim)`` and normalised ``goals`` ``(n, goal_dim)``."""
        return self.out(torch.relu(self.hidden(torch.cat([codes, goals], dim=-1))))[..., 0]


def as_2d(x, name, dim=None, *, dtype=np.float64) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a numeric array, got {type(x).__name__}") from exc
    if arr.ndim == 1 and dim is not None and arr.shape[0] == dim:
        arr = arr[None]
    if arr.ndim != 2 or (dim is not None and arr.shape[1] != dim):
        raise ValueError(f"{name} must have shape (n, {dim if dim is not None else 'd'}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


class DistanceFunction:
    """A trained ``Dist_phi(c, g)``: call it on codes and goals; build one with :func:`fit_distance`."""

    def __init__(self, net: DistanceNet, bounds, scale: float, config: DistanceConfig,
                 curve: dict | None = None):
        self.net = net.eval()
        self.bounds = as_bounds(bounds)
        self.scale = float(scale)
        """Mean training target: the network's output is ``Dist_phi / scale``."""
        self.config = config
        self.curve = curve or {"train": [], "holdout": []}
        """Per epoch: mean L1 loss (Eq. 3, in units of :attr:`scale`) on training and held-out pairs."""
        self._weights = None

    @property
    def code_dim(self) -> int:
        """Size of an instruction code."""
        return self.net.code_dim

    @property
    def goal_dim(self) -> int:
        """Size of a goal."""
        return self.net.goal_dim

    def normalise_goals(self, goals: np.ndarray) -> np.ndarray:
        """Goals mapped from the goal bounds to ``[-1, 1]`` (the network's input)."""
        return to_unit(goals, self.bounds)

    def check_codes(self, codes) -> np.ndarray:
        """``codes`` as a float64 ``(m, code_dim)`` array, or a clear error."""
        return as_2d(codes, "codes", self.code_dim)

    # -- evaluation --------------------------------------------------------------------
    def _layers(self):
        if self._weights is None:
            W1 = self.net.hidden.weight.detach().numpy().astype(np.float32)
            self._weights = (
                np.ascontiguousarray(W1[:, : self.code_dim].T),  # W_c (code_dim, H)
                np.ascontiguousarray(W1[:, self.code_dim :].T),  # W_g (goal_dim, H)
                self.net.hidden.bias.detach().numpy().astype(np.float32),
                self.net.out.weight.detach().numpy()[0].astype(np.float32),
                float(self.net.out.bias.detach().numpy()[0]),
            )
        return self._weights

    def code_features(self, codes) -> np.ndarray:
        """``W_c c + b``: the first layer's code part, ``(m, hidden)``, computed once per instruction."""
        Wc, _, b1, _, _ = self._layers()
        return self.check_codes(codes).astype(np.float32) @ Wc + b1

    def goal_features(self, goals) -> np.ndarray:
        """``W_g g``: the first layer's goal part, ``(..., hidden)``."""
        _, Wg, _, _, _ = self._layers()
        return self.normalise_goals(np.asarray(goals, dtype=np.float64)).astype(np.float32) @ Wg

    def from_features(self, code_feats: np.ndarray, goal_feats: np.ndarray) -> np.ndarray:
        """``Dist_phi`` from :meth:`code_features` and :meth:`goal_features` (broadcast over leading axes)."""
        _, _, _, w2, b2 = self._layers()
        pre = code_feats + goal_feats
        np.maximum(pre, 0.0, out=pre)
        return (pre @ w2 + b2).astype(np.float64) * self.scale

    def objective(self, codes, *, chunk: int = 2**21):
        """A function ``goals (m, N, goal_dim) -> (m, N)`` of ``Dist_phi(c_i, g)``, row ``i`` for code ``i``.

        This is what the cross-entropy method minimises. Rows are evaluated
        in blocks of at most ``chunk`` hidden activations, to bound memory.
        """
        feats = self.code_features(codes)

        def dist(goals):
            goals = np.asarray(goals)
            out = np.empty(goals.shape[:2])
            step = max(1, chunk // max(1, goals.shape[1] * feats.shape[1]))
            for r in range(0, len(goals), step):
                out[r : r + step] = self.from_features(feats[r : r + step, None, :],
                                                       self.goal_features(goals[r : r + step]))
            return out

        return dist

    def __call__(self, codes, goals) -> np.ndarray:
        """``Dist_phi(c_i, g_i)`` row by row: ``codes`` ``(n, code_dim)``, ``goals`` ``(n, goal_dim)`` -> ``(n,)``."""
        codes = self.check_codes(codes)
        goals = as_2d(goals, "goals", self.goal_dim)
        if len(codes) != len(goals):
            raise ValueError(f"codes and goals must have the same number of rows, got {len(codes)} and {len(goals)}")
        return self.from_features(self.code_features(codes), self.goal_features(goals))

    def pairwise(self, codes, goals, *, chunk: int = 2**22) -> np.ndarray:
        """``(m, n)`` ``Dist_phi`` of every code with every goal (memory bounded by ``chunk`` floats)."""
        feats = self.code_features(codes)
        gfeats = self.goal_features(as_2d(goals, "goals", self.goal_dim))
        out = np.empty((len(feats), len(gfeats)))
        step = max(1, chunk // max(1, len(gfeats) * feats.shape[1]))
        for i in range(0, len(feats), step):
            out[i : i + step] = self.from_features(feats[i : i + step, None, :], gfeats[None])
        return out

    @torch.no_grad()
    def torch_forward(self, codes, goals) -> np.ndarray:
        """The same as :meth:`__call__` through the torch module (reference for the fast path)."""
        codes = torch.as_tensor(self.check_codes(codes), dtype=torch.float32)
        goals = torch.as_tensor(self.normalise_goals(as_2d(goals, "goals", self.goal_dim)), dtype=torch.float32)
        return self.net(codes, goals).numpy().astype(np.float64) * self.scale

    # -- saving ------------------------------------------------------------------------
    def state(self) -> dict:
        """JSON-ready description: sizes, bounds, scale, config and curve (weights: :attr:`net`)."""
        return {"code_dim": self.code_dim, "goal_dim": self.goal_dim, "hidden": self.config.hidden,
                "bounds": [b.tolist() for b in self.bounds], "scale": self.scale,
                "config": self.config.to_dict(), "curve": self.curve}

    @classmethod
    def from_state(cls, state: dict, state_dict: dict) -> "DistanceFunction":
        """Rebuild from :meth:`state` and the network's ``state_dict``."""
        config = DistanceConfig(**state["config"])
        net = DistanceNet(int(state["code_dim"]), int(state["goal_dim"]), config.hidden)
        net.load_state_dict(state_dict)
        return cls(net, tuple(np.asarray(b) for b in state["bounds"]), state["scale"], config, state["curve"])


SPLITS = ("pairs", "goals")


def _mix(x: np.ndarray) -> np.ndarray:
    """SplitMix64 finaliser: a fixed pseudo-random ``uint64`` per ``uint64`` input."""
    x = x.astype(np.uint64)
    with np.errstate(over="ignore"):
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return x ^ (x >> np.uint64(31))


def _holdout_rule(config: "DistanceConfig", n_goals: int, seed: int, rng):
    """``held(i, j) -> bool array``: whether the pair (demo ``i``, buffer entry ``j``) is held out."""
    if config.split == "goals":
        mask = np.zeros(n_goals, dtype=bool)
        mask[rng.permutation(n_goals)[: max(1, int(round(config.holdout * n_goals)))]] = True
        return lambda i, j: mask[j]
    # "pairs": a seeded hash of the pair, so that no table of pairs is ever built
    salt = _mix(np.array([seed], dtype=np.uint64))[0]
    cut = np.uint64(int(config.holdout * 2.0**64) - 1)
    return lambda i, j: _mix((np.asarray(i, np.uint64) * np.uint64(n_goals) + np.asarray(j, np.uint64)) ^ salt) < cut


def _holdout_sample(held, n_demos: int, n_goals: int, limit: int, rng):
    """Up to ``limit`` held-out pairs ``(i, j)``: all of them, or a seeded sample when there are more."""
    n_pairs = n_demos * n_goals
    if n_pairs <= 4 * limit:
        flat = np.arange(n_pairs)
    else:
        flat = rng.choice(n_pairs, 4 * limit, replace=False)
    i, j = flat // n_goals, flat % n_goals
    keep = held(i, j)
    i, j = i[keep][:limit], j[keep][:limit]
    return i, j


@phase("Dist_phi fit")
def fit_distance(demo_codes, demo_embeddings, goals, goal_embeddings, bounds, *,
                 config: DistanceConfig | None = None, seed: int = 0, progress: bool = False,
                 init: DistanceFunction | None = None, targets=None) -> DistanceFunction:
    """Train ``Dist_phi`` by Algorithm 1 and return it.

    ``demo_codes`` ``(n_demos, code_dim)``: the code of the instruction each
    demonstration follows; ``demo_embeddings`` ``(n_demos, h)``: ``f(tau_c)``.
    ``goals`` ``(n_goals, goal_dim)``: the buffer's goals; ``goal_embeddings``
    ``(n_goals, h)``: ``f(tau_g)`` of the same entries. ``bounds``: the goal
    bounds ``(low, high)``. Every pair (demonstration, buffer entry) is a
    training example with target ``||f(tau_c) - f(tau_g)||`` (Eq. 2).

    ``init`` (ours, optional): a ``Dist_phi`` of the same sizes whose weights
    start the training (a warm start, e.g. from the fit on a smaller budget
    of the same buffer); training, early stopping and the held-out split are
    as without it.

    ``targets`` (optional): ``(n_demos, n_goals)``, the trajectory distance to
    regress for every pair, for an encoder that compares trajectories its own
    way (:meth:`goalmap.method.keypoints.KeyPointEncoder.pair_distances`); ``None``
    regresses Eq. (2) on the embeddings.
    """
    config = config or DistanceConfig()
    demo_codes = as_2d(demo_codes, "demo_codes")
    demo_h = as_2d(demo_embeddings, "demo_embeddings")
    goals = as_2d(goals, "goals")
    goal_h = as_2d(goal_embeddings, "goal_embeddings", demo_h.shape[1])
    if len(demo_codes) != len(demo_h):
        raise ValueError(f"demo_codes and demo_embeddings must have the same rows, got {len(demo_codes)} "
                         f"and {len(demo_h)}")
    if len(goals) != len(goal_h):
        raise ValueError(f"goals and goal_embeddings must have the same rows, got {len(goals)} and {len(goal_h)}")
    if len(demo_codes) < 1:
        raise ValueError("need at least one demonstration to train Dist_phi")
    if len(goals) < 2:
        raise ValueError(f"need at least 2 buffer entries to train Dist_phi (one held out), got {len(goals)}")
    if targets is not None:
        targets = np.asarray(targets, dtype=np.float64)
        if targets.shape != (len(demo_h), len(goals)) or not np.all(np.isfinite(targets)):
            raise ValueError(f"targets must be a finite ({len(demo_h)}, {len(goals)}) array (demos x buffer entries), "
                             f"got shape {targets.shape}")
    low, high = as_bounds(bounds)
    if low.shape != (goals.shape[1],) or high.shape != low.shape or not np.all(high > low):
        raise ValueError(f"bounds must be two arrays of shape ({goals.shape[1]},) with high > low")

    rng = np.random.default_rng(seed)
    held = _holdout_rule(config, len(goals), seed, rng)
    hi, hj = _holdout_sample(held, len(demo_h), len(goals), config.max_holdout_pairs, rng)
    if len(hi) == 0:
        raise ValueError(f"no pair is held out: {len(demo_h)} demos x {len(goals)} buffer entries are too few "
                         f"for holdout={config.holdout}")
    # the output scale (ours): the mean of Eq. (2) over a seeded sample of pairs
    si, sj = rng.integers(len(demo_h), size=20_000), rng.integers(len(goals), size=20_000)
    if targets is None:
        scale = float(np.linalg.norm(demo_h[si] - goal_h[sj], axis=-1).mean()) or 1.0
    else:
        scale = float(targets[si, sj].mean()) or 1.0

    torch.manual_seed(seed)
    net = DistanceNet(demo_codes.shape[1], goals.shape[1], config.hidden)
    if init is not None:
        if not isinstance(init, DistanceFunction):
            raise TypeError(f"init must be a DistanceFunction or None, got {type(init).__name__}")
        if (init.code_dim, init.goal_dim, init.config.hidden) != (demo_codes.shape[1], goals.shape[1], config.hidden):
            raise ValueError(f"init has codes, goals and hidden units {(init.code_dim, init.goal_dim, init.config.hidden)}"
                             f", this fit {(demo_codes.shape[1], goals.shape[1], config.hidden)}")
        net.load_state_dict(init.net.state_dict())
    dist = DistanceFunction(net, (low, high), scale, config)
    C = torch.as_tensor(demo_codes, dtype=torch.float32)
    Hc = torch.as_tensor(demo_h, dtype=torch.float32)
    G = torch.as_tensor(dist.normalise_goals(goals), dtype=torch.float32)
    Hg = torch.as_tensor(goal_h, dtype=torch.float32)
    hi_t, hj_t = torch.as_tensor(hi), torch.as_tensor(hj)
    D = None if targets is None else torch.as_tensor(targets / scale, dtype=torch.float32)

    def target(i, j):  # what Dist_phi regresses for the pairs (i, j): Eq. (2), or the encoder's own distance
        return torch.linalg.vector_norm(Hc[i] - Hg[j], dim=1) / scale if D is None else D[i, j]

    d_hold = target(hi_t, hj_t)

    opt = torch.optim.Adam(net.parameters(), lr=config.lr)
    best, best_state, since = np.inf, copy.deepcopy(net.state_dict()), 0
    curve = {"train": [], "holdout": []}
    with torch_threads(config.threads):
        bar = tqdm(range(config.epochs), desc="Dist_phi (Algorithm 1)", disable=not progress, leave=False)
        for epoch in bar:  # Algorithm 1, line 2: while not converged
            net.train()
            total = 0.0
            for _ in range(config.batches_per_epoch):
                # line 3: a mini-batch of pairs (demonstration of c, buffer trajectory with goal g)
                i = rng.integers(len(demo_h), size=config.batch_size)
                j = rng.integers(len(goals), size=config.batch_size)
                keep = ~held(i, j)
                i, j = torch.as_tensor(i[keep]), torch.as_tensor(j[keep])
                d = target(i, j)  # Eq. (2)
                loss = torch.mean(torch.abs(net(C[i], G[j]) - d))  # Eq. (3), line 4
                opt.zero_grad()
                loss.backward()
                opt.step()  # line 5
                total += loss.item()
            net.eval()
            with torch.no_grad():
                hold = torch.mean(torch.abs(net(C[hi_t], G[hj_t]) - d_hold)).item()
            curve["train"].append(total / config.batches_per_epoch)
            curve["holdout"].append(hold)
            bar.set_postfix(train=f"{curve['train'][-1]:.3f}", holdout=f"{hold:.3f}")
            if hold < best:
                best, best_state, since = hold, copy.deepcopy(net.state_dict()), 0
            else:
                since += 1
                if since >= config.patience:
                    if progress:  # a bar that stops short, said as such
                        bar.write(early_stop_note("Dist_phi", epoch + 1, config.epochs, config.patience,
                                                  int(np.argmin(curve["holdout"])) + 1), file=sys.stderr)
                    break
    net.load_state_dict(best_state)
    dist.net = net.eval()
    dist.curve = curve
    dist._weights = None
    return dist
