"""The judging rules on synthetic curves whose right answer is known, and their properties over many random
pairs of curves (Hypothesis): like units, monotone outcomes, labels by their written rule."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from goalmap.experiments.judging import (
    FAILS,
    INCONCLUSIVE,
    PASSES,
    SUCCESS_RATE,
    bootstrap_bounds,
    does_task,
    interval,
    lower,
    quicker,
    reach_bounds,
    reaches_by,
    rebounds,
    similar,
    verdict_of,
)
from goalmap.experiments.summary import curve_of, mean_curve, steps_to_threshold

X = [1_000, 10_000, 100_000]
RANK = {FAILS: 0, INCONCLUSIVE: 1, PASSES: 2}


def _curve(mean, half, x=X, success=None):
    mean, half = np.asarray(mean, float), np.broadcast_to(np.asarray(half, float), (len(mean),))
    out = {"x": np.asarray(x, float), "mean": mean, "low": mean - half, "high": mean + half}
    if success is not None:
        s = np.asarray(success, float)
        out.update(success=s, success_low=s, success_high=s)
    return out


def _records(rows, x=X, success=None):
    """Records with per-seed scores ``rows[seed][point]`` (success: ``score <= 0.1`` unless given)."""
    success = success or [[float(y <= 0.1) for y in r] for r in rows]
    return [{"seed": k, "curve": [{"steps": xi, "score": y, "success": s} for xi, y, s in zip(x, r, sr)]}
            for k, (r, sr) in enumerate(zip(rows, success))]


def test_a_dip_that_comes_back_is_not_a_reach():
    assert reaches_by(X, [0.05, 0.2, 0.05], 0.1) == 100_000
    assert reaches_by(X, [0.05, 0.05, 0.2], 0.1) is None
    assert reaches_by(X, [0.05, 0.05, 0.05], 0.1) == 1_000
    c = mean_curve(_records([[0.05, 0.2, 0.3]] * 3))
    assert steps_to_threshold(c, 0.1) is None  # a first crossing would have said 1,000


def test_a_reach_needs_most_instructions_followed_not_the_mean_alone():
    # mean score below the threshold at every budget, but only 60% of the instructions followed at 10k
    rows = [[0.09, 0.08, 0.05]] * 3
    c = mean_curve(_records(rows, success=[[0.5, 0.6, 1.0]] * 3))
    assert steps_to_threshold(c, 0.1) == 100_000
    assert list(does_task(c, 0.1)) == [False, False, True]
    assert SUCCESS_RATE == 0.8
    # records with no success rate are judged on their score
    bare = mean_curve([{"seed": 0, "curve": [{"steps": x, "score": 0.05} for x in X]}])
    assert steps_to_threshold(bare, 0.1) == 1_000


def test_reach_bounds_read_the_interval_edges():
    c = _curve([0.3, 0.09, 0.05], 0.02)  # upper edge 0.11 at 10k: surely below only from 100k
    assert reach_bounds(c, 0.1) == (10_000, 100_000)
    assert reach_bounds(_curve([0.3, 0.3, 0.3], 0.01), 0.1) == (math.inf, math.inf)
    # the success interval's edges count too: surely doing the task needs its lower edge at the rate
    assert reach_bounds(_curve([0.05] * 3, 0.01, success=[0.7, 0.9, 0.9]), 0.1) == (10_000, 10_000)


def test_quicker_passes_fails_or_is_inconclusive_by_the_intervals():
    fast, slow = _curve([0.05, 0.05, 0.05], 0.01), _curve([0.3, 0.3, 0.05], 0.01)
    assert quicker(fast, slow, 0.1) == PASSES
    assert quicker(slow, fast, 0.1) == FAILS
    wide = _curve([0.3, 0.09, 0.05], 0.05)  # could be below from 10k, surely only from 100k
    mid = _curve([0.3, 0.05, 0.05], 0.01)  # surely below from 10k
    assert quicker(mid, wide, 0.1) == INCONCLUSIVE and quicker(wide, mid, 0.1) == INCONCLUSIVE
    # neither reaches: inconclusive, whatever the final scores (reading them would reward a worse curve)
    assert quicker(_curve([0.5, 0.4, 0.2], 0.01), _curve([0.5, 0.4, 0.3], 0.01), 0.1) == INCONCLUSIVE


def test_the_case_that_rewarded_a_worse_curve_no_longer_does():
    # ours could reach the threshold at the end, PPO never: inconclusive; ours made 0.03 worse everywhere
    # (it no longer could) used to pass on its lower final score
    ours, ppo = _curve([0.3, 0.2, 0.09], 0.02), _curve([0.6, 0.5, 0.4], 0.02)
    worse = _curve([0.33, 0.23, 0.12], 0.02)
    assert quicker(ours, ppo, 0.1) == INCONCLUSIVE
    assert RANK[quicker(worse, ppo, 0.1)] <= RANK[quicker(ours, ppo, 0.1)]


def test_lower_compares_two_points_by_intervals_or_per_seed_differences():
    a, b = _curve([0.1, 0.2, 0.3], 0.01), _curve([0.3, 0.2, 0.1], 0.01)
    assert lower(a, b, 0) == PASSES and lower(a, b, 2) == FAILS and lower(a, b, 1) == INCONCLUSIVE
    assert lower(a, b, 0, 2) == INCONCLUSIVE  # 0.1 against 0.1
    # seeds that share their data: the spread between seeds cancels in the differences
    base = np.array([[0.1], [0.3], [0.5], [0.7], [0.9]])
    a, b = curve_of([1], base, seeds=[0, 1, 2, 3, 4]), curve_of([1], base + 0.01, seeds=[0, 1, 2, 3, 4])
    assert lower(a, b) == INCONCLUSIVE and lower(a, b, paired=True) == PASSES
    with pytest.raises(ValueError, match="same seeds"):
        lower(a, curve_of([1], base, seeds=[5, 6, 7, 8, 9]), paired=True)


def test_the_interval_is_an_exact_bootstrap_that_keeps_to_the_scores_range():
    m, lo, hi = interval([0.0, 0.0, 0.0, 0.0, 1.0])  # one bad seed of five: t would reach below 0
    assert m == 0.2 and lo == 0.0 and 0.2 < hi <= 1.0
    assert interval([5.0]) == (5.0, 5.0, 5.0)
    # exact: the same values give the same bounds, and the order of the seeds does not matter
    assert interval([0.3, 0.1, 0.2]) == interval([0.1, 0.2, 0.3])
    low, high = bootstrap_bounds(np.array([[1.0, 2.0], [3.0, 4.0]]))
    assert np.all(low >= [1.0, 2.0]) and np.all(low < [2.0, 3.0]) and np.all(high <= [3.0, 4.0])  # per point
    c = mean_curve(_records([[0.05, 0.2, 0.3]] * 2))
    assert c["ys"].shape == (2, 3) and list(c["success"]) == [1.0, 0.0, 0.0] and c["seeds"] == [0, 1]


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


def test_similar_is_an_equivalence_within_a_margin():
    assert similar((0.0, -0.01, 0.01), 0.05) == PASSES
    assert similar((0.2, 0.1, 0.3), 0.05) == FAILS
    assert similar((0.04, 0.0, 0.08), 0.05) == INCONCLUSIVE
    with pytest.raises(ValueError, match="margin"):
        similar((0.0, 0.0, 0.0), 0.0)


# -- labels -------------------------------------------------------------------------------------------

def _label(p, f, i):
    return verdict_of([PASSES] * p + [FAILS] * f + [INCONCLUSIVE] * i)


def test_each_label_follows_its_written_rule():
    assert _label(0, 0, 0) == "not yet measured"
    assert _label(3, 0, 0) == "holds"
    assert _label(3, 0, 17) == "inconclusive"  # claim 5 before: "partly" on 3 passes of 20
    assert _label(2, 0, 1) == "mostly holds"
    assert _label(4, 0, 4) == "partly"
    assert _label(1, 2, 1) == "not reproduced" and _label(0, 3, 0) == "not reproduced"
    assert _label(2, 1, 1) == "partly"
    assert _label(2, 2, 0) == "partly"  # as many fail as pass
    with pytest.raises(ValueError, match="outcomes"):
        verdict_of(["maybe"])


@given(st.integers(0, 12), st.integers(0, 12), st.integers(0, 12))
def test_a_label_never_improves_when_a_check_turns_from_passing_to_failing(p, f, i):
    order = {"not reproduced": 0, "partly": 1, "mostly holds": 2, "holds": 3}
    if p == 0:
        return
    before, after = _label(p, f, i), _label(p - 1, f + 1, i)
    if before in order and after in order:
        assert order[after] <= order[before]
    assert after != "holds"


# -- monotone: a worse curve never gets a better outcome ------------------------------------------------

SEEDS = st.integers(2, 5)


@st.composite
def _pair_of_curves(draw):
    """Two random curves over the same grid (per-seed scores and success rates), and a worsening of the
    first: every seed's score at every budget raised, its success rate lowered, by non-negative amounts."""
    n_points = draw(st.integers(2, 5))
    x = np.cumsum(draw(st.lists(st.integers(1, 50_000), min_size=n_points, max_size=n_points))).astype(float)
    unit = st.floats(0.0, 0.4, allow_nan=False)

    def ys(n):
        return np.array(draw(st.lists(st.lists(unit, min_size=n_points, max_size=n_points), min_size=n, max_size=n)))

    def rates(n):
        return np.array(draw(st.lists(st.lists(st.sampled_from([0.0, 0.5, 0.8, 0.9, 1.0]), min_size=n_points,
                                               max_size=n_points), min_size=n, max_size=n)))

    n_a, n_b = draw(SEEDS), draw(SEEDS)
    ya, sa, yb, sb = ys(n_a), rates(n_a), ys(n_b), rates(n_b)
    up, down = ys(n_a) / 4, rates(n_a) / 4
    return (x, ya, sa), (x, yb, sb), (x, ya + up, np.clip(sa - down, 0.0, 1.0))


def _c(spec):
    x, ys, s = spec
    return curve_of(x, ys, s)


@settings(max_examples=300, deadline=None)
@given(_pair_of_curves(), st.sampled_from([0.05, 0.1, 0.2]))
def test_quicker_never_rewards_a_worse_curve(pair, threshold):
    a, b, worse = pair
    assert RANK[quicker(_c(worse), _c(b), threshold)] <= RANK[quicker(_c(a), _c(b), threshold)]
    # and a worse baseline never makes ours look worse
    assert RANK[quicker(_c(b), _c(worse), threshold)] >= RANK[quicker(_c(b), _c(a), threshold)]


@settings(max_examples=300, deadline=None)
@given(_pair_of_curves(), st.integers(0, 4))
def test_lower_never_rewards_a_worse_curve(pair, i):
    a, b, worse = pair
    i = min(i, len(a[0]) - 1)
    assert RANK[lower(_c(worse), _c(b), i)] <= RANK[lower(_c(a), _c(b), i)]
    paired = curve_of(b[0], b[1][:len(a[1])] if len(b[1]) >= len(a[1]) else np.resize(b[1], a[1].shape))
    assert RANK[lower(_c(worse), paired, i, paired=True)] <= RANK[lower(_c(a), paired, i, paired=True)]


@settings(max_examples=200, deadline=None)
@given(_pair_of_curves(), st.sampled_from([0.05, 0.1, 0.2]))
def test_the_bounds_of_a_worse_curve_are_no_better(pair, threshold):
    a, _, worse = pair
    ca, cw = _c(a), _c(worse)
    assert np.all(cw["low"] >= ca["low"] - 1e-12) and np.all(cw["high"] >= ca["high"] - 1e-12)
    soon, sure = reach_bounds(ca, threshold)
    soon_w, sure_w = reach_bounds(cw, threshold)
    assert soon_w >= soon and sure_w >= sure
