"""The cross-entropy method (Algorithm 2 of the paper), batched over many problems.

Given an instruction ``c``, the follower looks for the goal
``g* = argmin_g Dist_phi(c, g)`` (paper section 3.3.2). The paper does this
with the cross-entropy method (CEM, Rubinstein and Kroese 2004): sample ``N``
goals from a Gaussian ``N(mu, sigma^2)``, keep the ``Ne`` best (the elites),
refit ``mu`` and ``sigma`` to them, and repeat until ``sigma`` has converged,
``maxits`` iterations have run, or the time budget ``T_S`` is spent.

Here one call solves ``m`` such problems at once (one per instruction): the
objective takes goals of shape ``(m, N, goal_dim)`` and returns ``(m, N)``
values, so that a thousand instructions cost one batched evaluation per
iteration rather than a thousand. Samples are clipped to the goal bounds.

The paper leaves every constant open; the defaults of :class:`CEMConfig` are
ours, and so are three details named there: the start distribution (centre
of the bounds, ``sigma`` a fraction of their width), the convergence test
(``sigma`` below a fraction of the width in every dimension) and returning
the best sample seen over all iterations rather than that of the last one.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from goalmap.core.boxes import as_bounds
from goalmap.core.checks import check_positive_int


@dataclass(frozen=True)
class CEMConfig:
    """Settings of the cross-entropy method (all ours: the paper gives none)."""

    n_samples: int = 128
    """``N``: goals sampled per iteration and per problem."""
    n_elites: int = 12
    """``Ne``: best samples that refit ``mu`` and ``sigma``."""
    maxits: int = 30
    """Largest number of iterations."""
    init_sigma: float = 0.5
    """Start ``sigma``, as a fraction of the width of the goal bounds in each dimension."""
    sigma_tol: float = 2e-3
    """Converged once ``sigma`` is below this fraction of the width in every dimension."""
    smoothing: float = 1.0
    """``alpha`` in ``mu <- alpha * mean(elites) + (1 - alpha) * mu`` (and the same for ``sigma``);
    1 is Algorithm 2 as written, smaller values slow the collapse of ``sigma``."""
    min_sigma: float = 0.0
    """Floor on ``sigma`` (fraction of the width), kept to go on exploring; 0 disables it."""
    time_budget: float | None = None
    """``T_S``: wall-clock seconds after which the search stops (``None``: no limit)."""

    def __post_init__(self):
        for name in ("n_samples", "n_elites", "maxits"):
            value = getattr(self, name)
            check_positive_int(value, name)
        if self.n_elites > self.n_samples:
            raise ValueError(f"n_elites ({self.n_elites}) must be at most n_samples ({self.n_samples})")
        if not 0 < self.smoothing <= 1:
            raise ValueError(f"smoothing must lie in (0, 1], got {self.smoothing!r}")
        if not self.init_sigma > 0:
            raise ValueError(f"init_sigma must be positive, got {self.init_sigma!r}")
        if not self.sigma_tol >= 0 or not self.min_sigma >= 0:
            raise ValueError(f"sigma_tol and min_sigma must be >= 0, got {self.sigma_tol!r}, {self.min_sigma!r}")
        if self.min_sigma > 0 and self.min_sigma >= self.sigma_tol:
            raise ValueError(f"min_sigma ({self.min_sigma}) must be below sigma_tol ({self.sigma_tol}) or 0: "
                             "the search could never converge")
        if self.time_budget is not None and not self.time_budget > 0:
            raise ValueError(f"time_budget must be positive or None, got {self.time_budget!r}")

    def to_dict(self) -> dict:
        """The settings as a JSON-ready dict."""
        return asdict(self)


@dataclass
class CEMResult:
    """What :func:`cem` found, one row per problem."""

    goals: np.ndarray
    """``(m, goal_dim)`` best goal found (``z`` of Algorithm 2)."""
    objective: np.ndarray
    """``(m,)`` objective at ``goals``."""
    mu: np.ndarray
    """``(m, goal_dim)`` final mean."""
    sigma: np.ndarray
    """``(m, goal_dim)`` final standard deviation."""
    iterations: int
    """Iterations run (the most any problem needed)."""
    stop_reason: str
    """``"converged"``, ``"maxits"`` or ``"time"``."""
    history: dict | None = None
    """With ``record=True``, lists with one array per iteration: ``mu`` and ``sigma`` after the update
    ``(m, goal_dim)``, ``samples`` ``(m, N, goal_dim)``, ``elites`` ``(m, Ne, goal_dim)`` and
    ``elite_objective`` ``(m, Ne)``."""
    problem_iterations: np.ndarray | None = None
    """``(m,)`` iterations each problem ran before its own ``sigma`` converged (it is then frozen,
    so that its answer does not depend on the problems solved alongside it)."""


def _bounds(bounds, goal_dim=None):
    low, high = as_bounds(bounds)
    if low.ndim != 1 or low.shape != high.shape or (goal_dim is not None and low.shape != (goal_dim,)):
        raise ValueError(f"bounds must be two arrays of shape ({goal_dim or 'd'},), got {low.shape} and {high.shape}")
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(high > low)):
        raise ValueError(f"bounds must be finite with high > low, got {low.tolist()} and {high.tolist()}")
    return low, high


def cem(objective: Callable[[np.ndarray], np.ndarray], n_problems: int, bounds, *,
        config: CEMConfig | None = None, seed=0, init_mu=None, record: bool = False,
        progress: bool = False) -> CEMResult:
    """Minimise ``n_problems`` objectives at once with the cross-entropy method (Algorithm 2).

    ``objective(X)`` takes goals ``X`` of shape ``(n_problems, N, goal_dim)``
    and returns ``(n_problems, N)`` values to minimise, row ``i`` for problem
    ``i``. ``bounds`` is ``(low, high)``; every sample is clipped to it.
    ``init_mu`` (``(n_problems, goal_dim)``) overrides the start mean (default:
    the centre of the bounds). ``seed`` seeds the only random draws: one int
    (or ``SeedSequence``) for all the problems, or a sequence of
    ``n_problems`` of them, one stream per problem, so that each problem's
    answer does not depend on the others solved with it. ``progress`` shows
    a bar over the iterations, which says why it stopped when that is before
    ``maxits`` (every goal converged, or the time budget).
    """
    config = config or CEMConfig()
    low, high = _bounds(bounds)
    if isinstance(n_problems, bool) or not isinstance(n_problems, (int, np.integer)) or n_problems < 0:
        raise ValueError(f"n_problems must be a non-negative integer, got {n_problems!r}")
    m, d = int(n_problems), len(low)
    width = high - low
    if isinstance(seed, (list, tuple, np.ndarray)):
        if len(seed) != m:
            raise ValueError(f"seed must be one seed or {m} seeds (one per problem), got {len(seed)}")
        streams = [np.random.default_rng(s) for s in seed]

        def normal(shape):
            return np.stack([g.standard_normal(shape[1:]) for g in streams]) if m else np.zeros(shape)
    else:
        rng = np.random.default_rng(seed)
        normal = rng.standard_normal
    start = time.perf_counter()
    # Algorithm 2, lines 1-5: start distribution (ours: centre of the bounds, wide sigma)
    if init_mu is None:
        mu = np.tile((low + high) / 2, (m, 1))
    else:
        mu = np.asarray(init_mu, dtype=np.float64)
        if mu.shape != (m, d):
            raise ValueError(f"init_mu must have shape ({m}, {d}), got {mu.shape}")
        mu = np.clip(mu, low, high)
    sigma = np.tile(config.init_sigma * width, (m, 1))
    best_x = mu.copy()
    best_f = np.full(m, np.inf)
    history = {"mu": [], "sigma": [], "samples": [], "elites": [], "elite_objective": []} if record else None
    N, Ne = config.n_samples, config.n_elites
    rows = np.arange(m)[:, None]
    t, reason = 0, "maxits"
    active = np.ones(m, dtype=bool)  # problems whose sigma has not converged yet
    its = np.zeros(m, dtype=np.int64)
    if m == 0:
        return CEMResult(np.zeros((0, d)), np.zeros(0), mu, sigma, 0, "converged", history, its)
    from tqdm import tqdm  # text bars: tqdm.auto warns in notebooks without ipywidgets

    bar = tqdm(total=config.maxits, desc=f"CEM (Algorithm 2), {m} goal{'s' if m != 1 else ''}", unit="it",
               disable=not progress, leave=False)
    try:
        # Algorithm 2, line 7: until converged, maxits or T_S
        while t < config.maxits:
            # line 8: N samples per problem from N(mu, sigma^2), clipped to the goal bounds
            X = mu[:, None, :] + sigma[:, None, :] * normal((m, N, d))
            np.clip(X, low, high, out=X)
            # line 10: R = Dist_phi(c, X)
            R = np.asarray(objective(X), dtype=np.float64)
            if R.shape != (m, N):
                raise ValueError(f"objective must return shape ({m}, {N}), got {R.shape}")
            R = np.where(np.isfinite(R), R, np.inf)
            # line 11: sort X by R; the first Ne are the elites
            order = np.argsort(R, axis=1)[:, :Ne]
            elites = X[rows, order]
            # line 9: z = argmin_x Dist_phi(c, x) (ours: best over all iterations)
            f0 = R[rows[:, 0], order[:, 0]]
            better = active & (f0 < best_f)
            best_f = np.where(better, f0, best_f)
            best_x[better] = elites[better, 0]
            # lines 12-13: refit mu and sigma to the elites (with optional smoothing, ours);
            # a problem that has converged keeps its state while the others go on
            a = config.smoothing
            new_mu = a * elites.mean(axis=1) + (1 - a) * mu
            new_sigma = np.maximum(a * elites.std(axis=1) + (1 - a) * sigma, config.min_sigma * width)
            mu = np.where(active[:, None], new_mu, mu)
            sigma = np.where(active[:, None], new_sigma, sigma)
            t += 1  # line 14
            its += active
            if record:
                history["mu"].append(mu.copy())
                history["sigma"].append(sigma.copy())
                history["samples"].append(X.copy())
                history["elites"].append(elites.copy())
                history["elite_objective"].append(R[rows, order].copy())
            bar.update(1)
            active &= ~np.all(sigma <= config.sigma_tol * width, axis=1)
            if not active.any():
                reason = "converged"
                break
            if config.time_budget is not None and time.perf_counter() - start >= config.time_budget:
                reason = "time"
                break
        if reason != "maxits":  # said, not left as a bar that stops short
            bar.total = t
            bar.set_postfix_str("converged" if reason == "converged" else "time budget spent")
    finally:
        bar.close()
    return CEMResult(best_x, best_f, mu, sigma, t, reason, history, its)
