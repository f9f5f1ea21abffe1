"""The judging rules on small synthetic curves whose right answer is known."""

import math

import numpy as np
import pytest

from goalmap.experiments.judging import (
    FAILS,
    INCONCLUSIVE,
    PASSES,
    interval,
    lower,
    quicker,
    reach_bounds,
    reaches_by,
    rebounds,
    verdict_of,
)
from goalmap.experiments.summary import mean_curve, steps_to_threshold

X = [1_000, 10_000, 100_000]


def _curve(mean, half, x=X):
    mean, half = np.asarray(mean, float), np.broadcast_to(np.asarray(half, float), (len(mean),))
    return {"x": np.asarray(x, float), "mean": mean, "low": mean - half, "high": mean + half}


def _records(rows, x=X):
    """Records with per-seed scores ``rows[seed][point]``."""
    return [{"curve": [{"steps": xi, "score": y, "success": float(y <= 0.1)} for xi, y in zip(x, r)]}
            for r in rows]


def test_a_dip_that_comes_back_is_not_a_reach():
    assert reaches_by(X, [0.05, 0.2, 0.05], 0.1) == 100_000
    assert reaches_by(X, [0.05, 0.05, 0.2], 0.1) is None
    assert reaches_by(X, [0.05, 0.05, 0.05], 0.1) == 1_000
    c = mean_curve(_records([[0.05, 0.2, 0.3]] * 3))
    assert steps_to_threshold(c, 0.1) is None  # a first crossing would have said 1,000


def test_reach_bounds_read_the_interval_edges():
    c = _curve([0.3, 0.09, 0.05], 0.02)  # upper edge 0.11 at 10k: surely below only from 100k
    assert reach_bounds(c, 0.1) == (10_000, 100_000)
    assert reach_bounds(_curve([0.3, 0.3, 0.3], 0.01), 0.1) == (math.inf, math.inf)


def test_quicker_passes_fails_or_is_inconclusive_by_the_intervals():
    fast, slow = _curve([0.05, 0.05, 0.05], 0.01), _curve([0.3, 0.3, 0.05], 0.01)
    assert quicker(fast, slow, 0.1) == PASSES
    assert quicker(slow, fast, 0.1) == FAILS
    wide = _curve([0.3, 0.09, 0.05], 0.05)  # could be below from 10k, surely only from 100k
    mid = _curve([0.3, 0.05, 0.05], 0.01)  # surely below from 10k
    assert quicker(mid, wide, 0.1) == INCONCLUSIVE and quicker(wide, mid, 0.1) == INCONCLUSIVE
    # neither reaches: the final scores decide, by intervals
    assert quicker(_curve([0.5, 0.4, 0.2], 0.01), _curve([0.5, 0.4, 0.3], 0.01), 0.1) == PASSES
    assert quicker(_curve([0.5, 0.4, 0.2], 0.2), _curve([0.5, 0.4, 0.3], 0.2), 0.1) == INCONCLUSIVE


def test_lower_compares_two_points_by_intervals():
    a, b = _curve([0.1, 0.2, 0.3], 0.01), _curve([0.3, 0.2, 0.1], 0.01)
    assert lower(a, b, 0) == PASSES and lower(a, b, 2) == FAILS and lower(a, b, 1) == INCONCLUSIVE
    assert lower(a, b, 0, 2) == INCONCLUSIVE  # 0.1 against 0.1


def test_a_rebound_is_judged_on_per_seed_excess_over_the_best_budget():
    x = [10_000, 100_000, 200_000]
    up = mean_curve(_records([[0.3, 0.05, 0.2], [0.3, 0.06, 0.25], [0.3, 0.04, 0.22]], x))
    flat = mean_curve(_records([[0.3, 0.05, 0.03], [0.3, 0.06, 0.04], [0.3, 0.04, 0.03]], x))  # still falling
    noisy = mean_curve(_records([[0.3, 0.05, 0.02], [0.3, 0.06, 0.12], [0.3, 0.04, 0.05]], x))
    assert rebounds(up)[0] == PASSES
    assert rebounds(flat)[0] == FAILS
    assert rebounds(noisy)[0] == INCONCLUSIVE
    outcome, best, last, at = rebounds(up)
    assert at == 100_000 and best == pytest.approx(0.05) and last == pytest.approx(0.67 / 3)


def test_a_verdict_needs_all_its_checks_to_agree():
    assert verdict_of([PASSES, PASSES]) == "holds"
    assert verdict_of([FAILS, FAILS]) == "does not hold"
    assert verdict_of([INCONCLUSIVE] * 3) == "inconclusive"
    assert verdict_of([PASSES, INCONCLUSIVE]) == "partly"
    assert verdict_of([]) == "not yet measured"


def test_interval_is_students_t_over_seeds():
    m, lo, hi = interval([1.0, 2.0, 3.0])
    assert m == 2.0 and hi - m == pytest.approx(4.302653 * 1.0 / math.sqrt(3), rel=1e-5)
    assert interval([5.0]) == (5.0, 5.0, 5.0)
    c = mean_curve(_records([[0.05, 0.2, 0.3]] * 2))
    assert c["ys"].shape == (2, 3) and list(c["success"]) == [1.0, 0.0, 0.0]
