"""How a check of a claim is judged from curves over seeds: passes, fails or inconclusive (ours).

A *curve* is :func:`goalmap.experiments.summary.mean_curve`'s dict: the
grid ``x``, the per-seed scores ``ys`` ``(seeds, points)`` and success
rates ``success_ys``, their means ``mean`` and ``success``, and 95%
intervals ``low``/``high`` (score) and ``success_low``/``success_high``.

**Intervals.** Every interval is the percentile bootstrap of the mean over
seeds (:func:`bootstrap_bounds`): with at most :data:`EXACT_UP_TO` seeds,
exactly, over all ``n**n`` resamples; with more, over :data:`DRAWS` resamples
drawn from a fixed seed. It stays inside the range the values can take (a
mean of scores is never below 0, a rate never above 1), and it is
*monotone*: making any seed's value larger never lowers either edge (each
resample's mean grows with it). Student's t interval has neither property:
over 5 skewed scores it can reach below zero, and raising one seed's value
can narrow it. The price: with 5 seeds a percentile bootstrap is a little
narrower than a 95% interval should be. Where two curves share their
seeds' data (D1's ours and BC share demonstrations; E4's noise levels share
seeds) the comparison is on per-seed differences (``paired=True``).

**Doing the task.** The paper's claims are about doing the task, so a curve
*does the task* at a budget when its mean score is at or below the task's
threshold **and** at least :data:`SUCCESS_RATE` of the instructions are
followed (each within the threshold), on average over the seeds. *Surely*
does it: the score interval's upper edge is at or below the threshold and
the success interval's lower edge at or above the rate; *could*: the score's
lower edge and the success rate's upper edge. A record without success
rates is judged on its score alone.

Every rule below compares two quantities through their intervals: it
**passes** when they separate in the direction the claim states, **fails**
when they separate the other way, and is **inconclusive** when they overlap.
No rule reads the means alone, and no rule rewards a worse curve
(``tests/test_judging.py`` checks that over many random pairs of curves).

- :func:`reaches_by`: "reaches the threshold by budget x" means the curve
  *stays* at it from x on (a dip that comes back up is not a reach).
- :func:`quicker`: ``a`` reaches it quicker than ``b`` when ``a`` surely does
  the task from an earlier budget than the first from which ``b`` could;
  when neither can be said to, it is inconclusive (a rule that then read
  the final scores would reward a curve for getting worse).
- :func:`lower`: ``a``'s value is below ``b``'s.
- :func:`similar`: two values differ by less than a stated margin.
- :func:`rebounds`: the last budget is more than ``margin`` above the best
  budget up to ``until``, on per-seed differences.
- :func:`verdict_of`: a claim's label from its checks' counts (:data:`LABEL_RULE`).
"""

from __future__ import annotations

import functools
import math

import numpy as np

PASSES, FAILS, INCONCLUSIVE = "passes", "fails", "inconclusive"
OUTCOMES = (PASSES, FAILS, INCONCLUSIVE)

#: The share of instructions a curve must follow, on average over seeds, to *do the task* at a budget.
SUCCESS_RATE = 0.8
#: The level of every interval.
LEVEL = 0.95
#: Up to this many seeds the bootstrap is exact (all ``n**n`` resamples); above it, :data:`DRAWS` draws.
EXACT_UP_TO = 6
#: Resamples drawn (from a fixed seed) above :data:`EXACT_UP_TO` seeds, and for unpaired differences.
DRAWS = 10_000

#: A claim's labels, best first, then the two that say nothing either way.
LABELS = ("holds", "mostly holds", "partly", "not reproduced", "inconclusive", "not yet measured")
#: How :func:`verdict_of` labels a claim from its counted checks: ``p`` pass, ``f`` fail, ``i`` inconclusive.
LABEL_RULE = ("of the n counted checks, p pass, f fail and i are inconclusive: **not yet measured** if n = 0; "
              "**holds** if p = n; **inconclusive** if fewer than a third are decided (p + f < n/3); "
              "**not reproduced** if f > p; **mostly holds** if f = 0 and p >= 2n/3; **partly** otherwise")

__all__ = ["DRAWS", "EXACT_UP_TO", "FAILS", "INCONCLUSIVE", "LABELS", "LABEL_RULE", "LEVEL", "OUTCOMES", "PASSES",
           "SUCCESS_RATE", "bootstrap_bounds", "counts", "difference_interval", "does_task", "interval", "lower",
           "paired_ys", "quicker", "reach_bounds", "reaches_by", "rebounds", "separate", "similar",
           "verdict_of"]


# -- intervals -----------------------------------------------------------------------------------

@functools.lru_cache(maxsize=32)
def _resamples(n: int, draws: int = DRAWS, seed: int = 0) -> np.ndarray:
    """Indices ``(B, n)`` of the bootstrap's resamples of ``n`` seeds: all ``n**n`` of them up to
    :data:`EXACT_UP_TO`, else ``draws`` drawn from ``seed``."""
    if n <= EXACT_UP_TO:
        grids = np.meshgrid(*[np.arange(n)] * n, indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1)
    return np.random.default_rng(seed).integers(0, n, size=(draws, n))


def bootstrap_bounds(values, level: float = LEVEL) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)``: the percentile bootstrap interval of the mean over the first axis of ``values``
    (one row per seed; any shape after it), exact up to :data:`EXACT_UP_TO` seeds. Zero width for one seed."""
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 0 or len(v) == 0:
        raise ValueError(f"values must hold at least one seed, got shape {v.shape}")
    if len(v) == 1:
        return v[0].copy(), v[0].copy()
    means = v[_resamples(len(v))].mean(axis=1)
    q = (1.0 - level) / 2.0
    return np.quantile(means, q, axis=0), np.quantile(means, 1.0 - q, axis=0)


def interval(values) -> tuple[float, float, float]:
    """``(mean, low, high)``: the mean of ``values`` (one per seed) and its 95% bootstrap interval."""
    v = np.asarray(values, dtype=np.float64)
    low, high = bootstrap_bounds(v)
    return float(v.mean()), float(low), float(high)


def difference_interval(a, b) -> tuple[float, float, float]:
    """``(mean, low, high)`` of ``mean(a) - mean(b)`` for two unpaired sets of seeds: independent
    resamples of each (:data:`DRAWS`, fixed seeds), 95% percentile interval."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    ra = np.random.default_rng(1).integers(0, len(a), size=(DRAWS, len(a)))
    rb = np.random.default_rng(2).integers(0, len(b), size=(DRAWS, len(b)))
    d = a[ra].mean(axis=1) - b[rb].mean(axis=1)
    q = (1.0 - LEVEL) / 2.0
    return float(a.mean() - b.mean()), float(np.quantile(d, q)), float(np.quantile(d, 1.0 - q))


def paired_ys(a: dict, b: dict, i: int, j: int) -> np.ndarray:
    """Per-seed ``a[i] - b[j]`` of two curves over the same seeds (matched by seed), for a paired comparison."""
    sa, sb = list(a.get("seeds") or []), list(b.get("seeds") or [])
    if not sa or sorted(sa) != sorted(sb):
        raise ValueError(f"a paired comparison needs the same seeds on both curves, got {sa} and {sb}")
    order = [sb.index(s) for s in sa]
    return np.asarray(a["ys"])[:, i] - np.asarray(b["ys"])[order, j]


# -- doing the task ----------------------------------------------------------------------------------

def does_task(curve: dict, threshold: float, edge: str = "mean") -> np.ndarray:
    """Per budget, whether ``curve`` does the task: score at or below ``threshold`` and at least
    :data:`SUCCESS_RATE` of instructions followed, read at ``edge``: ``"mean"``, ``"surely"`` (the score's
    upper edge, the success rate's lower edge) or ``"could"`` (the score's lower edge, the rate's upper)."""
    keys = {"mean": ("mean", "success"), "surely": ("high", "success_low"), "could": ("low", "success_high")}
    if edge not in keys:
        raise ValueError(f"edge must be one of {tuple(keys)}, got {edge!r}")
    score_key, rate_key = keys[edge]
    ok = np.asarray(curve[score_key], dtype=np.float64) <= threshold
    rate = curve.get(rate_key)
    if rate is not None:
        rate = np.asarray(rate, dtype=np.float64)
        ok &= np.where(np.isfinite(rate), rate >= SUCCESS_RATE, True)
    return ok


def reaches_by(x, values, threshold: float | None = None):
    """The first ``x`` from which the curve stays reached at every later point; ``None`` if none.

    ``values`` are scores compared with ``threshold`` (at or below), or, with ``threshold=None``, a boolean per
    point (:func:`does_task`)."""
    below = np.asarray(values, dtype=bool) if threshold is None else np.asarray(values) <= threshold
    if len(below) == 0 or not below[-1]:
        return None
    i = len(below) - int(np.argmin(below[::-1])) if not below.all() else 0  # start of the last run of "below"
    return float(np.asarray(x)[i])


def reach_bounds(curve: dict, threshold: float) -> tuple[float, float]:
    """``(soonest, surely)``: the budgets from which ``curve`` could and surely does the task at every later one."""
    soon = reaches_by(curve["x"], does_task(curve, threshold, "could"))
    sure = reaches_by(curve["x"], does_task(curve, threshold, "surely"))
    return (math.inf if soon is None else soon), (math.inf if sure is None else sure)


# -- comparisons ---------------------------------------------------------------------------------------

def separate(a: tuple, b: tuple) -> str:
    """``a`` and ``b`` are ``(mean, low, high)``: passes if ``a`` is surely lower, fails if surely higher."""
    if a[2] < b[1]:
        return PASSES
    if b[2] < a[1]:
        return FAILS
    return INCONCLUSIVE


def _sign(d: tuple) -> str:
    """An interval ``(mean, low, high)`` of a difference ``a - b``: passes below 0, fails above 0."""
    return PASSES if d[2] < 0 else (FAILS if d[1] > 0 else INCONCLUSIVE)


def lower(a: dict, b: dict, i: int = -1, j: int | None = None, *, paired: bool = False) -> str:
    """Whether curve ``a`` at point ``i`` is below curve ``b`` at point ``j`` (default ``i``).

    Unpaired: by the two intervals (:func:`separate`). ``paired=True``: by the interval of the per-seed
    differences (the curves must share their seeds)."""
    j = i if j is None else j
    if paired:
        return _sign(interval(paired_ys(a, b, i, j)))
    return separate((a["mean"][i], a["low"][i], a["high"][i]), (b["mean"][j], b["low"][j], b["high"][j]))


def quicker(a: dict, b: dict, threshold: float) -> str:
    """Whether ``a`` reaches ``threshold`` (does the task) quicker than ``b``, on each curve's own ``x``.

    Passes when ``a`` surely does the task from an earlier budget than the first from which ``b`` could;
    fails the other way round; inconclusive otherwise, and when neither can be said to reach it.
    """
    a_soon, a_sure = reach_bounds(a, threshold)
    b_soon, b_sure = reach_bounds(b, threshold)
    if a_sure < b_soon:
        return PASSES
    if b_sure < a_soon:
        return FAILS
    return INCONCLUSIVE


def similar(d: tuple, margin: float) -> str:
    """Whether a difference ``d = (mean, low, high)`` is within ``margin`` of zero: passes when its interval
    lies inside ``(-margin, margin)``, fails when it lies wholly outside, inconclusive otherwise."""
    if margin <= 0:
        raise ValueError(f"margin must be positive, got {margin}")
    if -margin < d[1] and d[2] < margin:
        return PASSES
    if d[1] >= margin or d[2] <= -margin:
        return FAILS
    return INCONCLUSIVE


def rebounds(curve: dict, *, until: float = 100_000, margin: float = 0.1) -> tuple[str, float, float, float]:
    """Whether the score at the last budget is more than ``margin`` above its best up to ``until``.

    The best budget ``b*`` is the one of least mean score with ``x <= until``;
    per seed, ``d = score(last) - (1 + margin) score(b*)``. Passes (it
    rebounds) when the 95% interval of ``d`` lies above 0, fails (no rebound)
    when it lies below 0, inconclusive otherwise. Returns the outcome, the
    mean score at ``b*``, at the last budget, and ``x`` of ``b*``.
    """
    early = np.flatnonzero(np.asarray(curve["x"]) <= until)
    best = int(early[np.argmin(np.asarray(curve["mean"])[early])])
    ys = np.asarray(curve["ys"], dtype=np.float64)
    d = ys[:, -1] - (1.0 + margin) * ys[:, best]
    m, lo, hi = interval(d)
    outcome = PASSES if lo > 0 else (FAILS if hi < 0 else INCONCLUSIVE)
    return outcome, float(curve["mean"][best]), float(curve["mean"][-1]), float(curve["x"][best])


# -- labels --------------------------------------------------------------------------------------------

def counts(outcomes) -> tuple[int, int, int]:
    """``(passes, fails, inconclusive)`` among ``outcomes``."""
    outcomes = list(outcomes)
    bad = [o for o in outcomes if o not in OUTCOMES]
    if bad:
        raise ValueError(f"outcomes must each be one of {OUTCOMES}, got {bad[0]!r}")
    return outcomes.count(PASSES), outcomes.count(FAILS), outcomes.count(INCONCLUSIVE)


def verdict_of(outcomes) -> str:
    """A claim's label from its counted checks' outcomes, by :data:`LABEL_RULE`."""
    p, f, i = counts(outcomes)
    n = p + f + i
    if n == 0:
        return "not yet measured"
    if p == n:
        return "holds"
    if 3 * (p + f) < n:
        return "inconclusive"
    if f > p:
        return "not reproduced"
    if f == 0 and 3 * p >= 2 * n:
        return "mostly holds"
    return "partly"
