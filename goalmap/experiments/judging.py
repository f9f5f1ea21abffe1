"""How a check of a claim is judged from curves over seeds: passes, fails or inconclusive (ours).

A *curve* is :func:`goalmap.experiments.summary.mean_curve`'s dict: the
grid ``x``, the per-seed scores ``ys`` ``(seeds, points)``, their ``mean``
and the 95% interval ``low``/``high`` (Student's t over seeds). Every rule
below compares two quantities through their intervals: it **passes** when
the intervals separate in the direction the claim states, **fails** when
they separate the other way, and is **inconclusive** when they overlap. No
rule reads the means alone.

- :func:`reaches_by`: "reaches the threshold by budget x" means the curve
  *stays* at or below it from x on (a dip that comes back up is not a
  reach). Applied to the interval's upper edge it gives the budget from
  which the curve is surely below; to its lower edge, the first budget from
  which it could be.
- :func:`quicker`: ``a`` reaches the threshold quicker than ``b`` when
  ``a`` is surely below before ``b`` could be.
- :func:`lower`: ``a``'s value is below ``b``'s (intervals separate).
- :func:`rebounds`: the last budget is more than ``margin`` above the
  best budget up to ``until``, on per-seed differences.
"""

from __future__ import annotations

import math

import numpy as np

PASSES, FAILS, INCONCLUSIVE = "passes", "fails", "inconclusive"
OUTCOMES = (PASSES, FAILS, INCONCLUSIVE)

__all__ = ["FAILS", "INCONCLUSIVE", "OUTCOMES", "PASSES", "interval", "lower", "quicker", "reach_bounds",
           "reaches_by", "rebounds", "separate", "verdict_of"]


def interval(values) -> tuple[float, float, float]:
    """``(mean, low, high)``: the mean of ``values`` (one per seed) and its 95% Student's t interval."""
    from scipy import stats

    v = np.asarray(values, dtype=np.float64)
    m = float(v.mean())
    if len(v) < 2:
        return m, m, m
    half = float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))
    return m, m - half, m + half


def reaches_by(x, values, threshold: float):
    """The first ``x`` from which ``values`` stay at or below ``threshold`` at every later point; ``None`` if none."""
    below = np.asarray(values) <= threshold
    if not below[-1]:
        return None
    i = len(below) - int(np.argmin(below[::-1])) if not below.all() else 0  # start of the last run of "below"
    return float(np.asarray(x)[i])


def reach_bounds(curve: dict, threshold: float) -> tuple[float, float]:
    """``(soonest, surely)``: the budgets from which the interval's lower and upper edges stay at or below."""
    soon = reaches_by(curve["x"], curve["low"], threshold)
    sure = reaches_by(curve["x"], curve["high"], threshold)
    return (math.inf if soon is None else soon), (math.inf if sure is None else sure)


def separate(a: tuple, b: tuple) -> str:
    """``a`` and ``b`` are ``(mean, low, high)``: passes if ``a`` is surely lower, fails if surely higher."""
    if a[2] < b[1]:
        return PASSES
    if b[2] < a[1]:
        return FAILS
    return INCONCLUSIVE


def lower(a: dict, b: dict, i: int = -1, j: int | None = None) -> str:
    """Whether curve ``a`` at point ``i`` is below curve ``b`` at point ``j`` (default ``i``), by intervals."""
    j = i if j is None else j
    return separate((a["mean"][i], a["low"][i], a["high"][i]), (b["mean"][j], b["low"][j], b["high"][j]))


def quicker(a: dict, b: dict, threshold: float) -> str:
    """Whether ``a`` reaches ``threshold`` quicker than ``b`` (on each curve's own ``x``).

    Passes when ``a`` is surely below from an earlier budget than the first
    from which ``b`` could be; fails the other way round. When neither can be
    said to reach it, their final scores decide (:func:`lower` at the last point).
    """
    a_soon, a_sure = reach_bounds(a, threshold)
    b_soon, b_sure = reach_bounds(b, threshold)
    if a_sure < b_soon:
        return PASSES
    if b_sure < a_soon:
        return FAILS
    if math.isinf(a_soon) and math.isinf(b_soon):
        return lower(a, b)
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


def verdict_of(outcomes) -> str:
    """A claim's verdict from its checks' outcomes.

    ``holds`` (every check passes), ``does not hold`` (every check fails),
    ``inconclusive`` (every check is), ``partly`` (a mix), ``not yet
    measured`` (no check).
    """
    outcomes = list(outcomes)
    if not outcomes:
        return "not yet measured"
    for outcome, word in ((PASSES, "holds"), (FAILS, "does not hold"), (INCONCLUSIVE, "inconclusive")):
        if all(o == outcome for o in outcomes):
            return word
    return "partly"
