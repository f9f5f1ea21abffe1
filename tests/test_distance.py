"""Dist_phi (Algorithm 1): learns a known distance, fast path = torch path, determinism, errors, state."""

import numpy as np
import pytest
import torch

from goalmap.method.cem import cem
from goalmap.method.distance import DistanceConfig, DistanceFunction, _holdout_rule, fit_distance
from goalmap.method.goal_index import GoalIndex

BOUNDS = (np.full(2, -1.0), np.full(2, 1.0))
FAST = DistanceConfig(batches_per_epoch=50, batch_size=256)


@pytest.fixture(scope="module")
def known():
    """Five instructions whose demos end near a point each; buffer goals uniform; f = identity (f_goal)."""
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.7, 0.7, (5, 2))
    codes = np.eye(5)
    idx = np.repeat(np.arange(5), 5)
    demo_h = points[idx] + rng.normal(0.0, 0.01, (25, 2))
    goals = rng.uniform(-1, 1, (600, 2))
    dist = fit_distance(codes[idx], demo_h, goals, goals, BOUNDS, config=FAST, seed=0)
    return points, codes, idx, demo_h, goals, dist


def test_learns_a_known_distance(known):
    points, codes, _, _, _, dist = known
    xs = np.linspace(-1, 1, 41)
    grid = np.stack(np.meshgrid(xs, xs), -1).reshape(-1, 2)
    pred = dist.pairwise(codes, grid)
    true = np.linalg.norm(grid[None] - points[:, None], axis=-1)
    # Measured: mean absolute error 0.005-0.007 over the arena (distances span 0-2.4) with 300 to
    # 1000 buffer goals and either training budget; the demos' own spread is 0.01. Bound: twice that.
    assert np.abs(pred - true).mean() < 0.015
    # The minimum is where it should be: measured within 0.01-0.04 of each point; bound 0.05, half
    # of MassPoint's success threshold.
    res = cem(dist.objective(codes), 5, BOUNDS, seed=0)
    assert np.linalg.norm(res.goals - points, axis=1).max() < 0.05


def test_curves_recorded_and_holdout_decreases(known):
    dist = known[-1]
    assert len(dist.curve["train"]) == len(dist.curve["holdout"]) >= 2
    assert min(dist.curve["holdout"]) < dist.curve["holdout"][0] / 3


def test_fast_path_equals_the_torch_module(known):
    _, codes, idx, _, goals, dist = known
    a = dist(codes[idx], goals[:25])
    b = dist.torch_forward(codes[idx], goals[:25])
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-5)
    pw = dist.pairwise(codes, goals[:30])
    np.testing.assert_allclose(pw[2], dist(np.repeat(codes[2:3], 30, 0), goals[:30]), rtol=1e-6, atol=1e-6)
    X = np.stack([goals[:7]] * 5)
    np.testing.assert_allclose(dist.objective(codes)(X), pw[:, :7], rtol=1e-6, atol=1e-6)


def test_seeded_determinism(known):
    points, codes, idx, demo_h, goals, dist = known
    again = fit_distance(codes[idx], demo_h, goals, goals, BOUNDS, config=FAST, seed=0)
    other = fit_distance(codes[idx], demo_h, goals, goals, BOUNDS, config=FAST, seed=1)
    for k, v in dist.net.state_dict().items():
        assert torch.equal(v, again.net.state_dict()[k])
    assert not torch.equal(dist.net.hidden.weight, other.net.hidden.weight)
    assert dist.curve == again.curve


def test_state_round_trip(known):
    _, codes, _, _, goals, dist = known
    state = dist.state()
    copy = DistanceFunction.from_state(state, dist.net.state_dict())
    np.testing.assert_array_equal(copy.pairwise(codes, goals), dist.pairwise(codes, goals))
    assert copy.scale == dist.scale and copy.curve == dist.curve


@pytest.mark.parametrize("split", ["pairs", "goals"])
def test_holdout_rule(split):
    config = DistanceConfig(split=split, holdout=0.2)
    held = _holdout_rule(config, 500, 3, np.random.default_rng(3))
    i, j = np.meshgrid(np.arange(40), np.arange(500), indexing="ij")
    mask = held(i.ravel(), j.ravel()).reshape(40, 500)
    assert abs(mask.mean() - 0.2) < 0.02
    if split == "goals":  # a held-out entry is held out with every demo
        assert np.all(mask == mask[:1])
    else:  # the same pair is always held out (a rule, not a draw); an entry's other pairs are trained on
        np.testing.assert_array_equal(held(i.ravel(), j.ravel()).reshape(40, 500), mask)
        assert (mask.any(axis=0) & ~mask.all(axis=0)).mean() > 0.9


def test_bad_input(known):
    _, codes, idx, demo_h, goals, dist = known
    with pytest.raises(ValueError, match="codes must have shape"):
        dist(np.ones((3, 4)), goals[:3])
    with pytest.raises(ValueError, match="codes must be finite"):
        dist(np.full((1, 5), np.nan), goals[:1])
    with pytest.raises(ValueError, match="same number of rows"):
        dist(codes, goals[:4])
    with pytest.raises(ValueError, match="goals must have shape"):
        dist.pairwise(codes, np.zeros((3, 4)))
    with pytest.raises(ValueError, match="same rows"):
        fit_distance(codes[idx][:-1], demo_h, goals, goals, BOUNDS)
    with pytest.raises(ValueError, match="at least 2 buffer entries"):
        fit_distance(codes[idx], demo_h, goals[:1], goals[:1], BOUNDS)
    with pytest.raises(ValueError, match="goal_embeddings"):
        fit_distance(codes[idx], demo_h, goals, np.zeros((len(goals), 3)), BOUNDS)
    with pytest.raises(ValueError, match="bounds"):
        fit_distance(codes[idx], demo_h, goals, goals, (np.ones(2), np.zeros(2)))
    with pytest.raises(ValueError, match="split"):
        DistanceConfig(split="demos")
    with pytest.raises(ValueError, match="holdout"):
        DistanceConfig(holdout=1.0)


@pytest.mark.parametrize("goal_dim", [2, 4])
def test_goal_index_is_exact_enumeration(goal_dim):
    rng = np.random.default_rng(goal_dim)
    bounds = (np.full(goal_dim, -1.0), np.full(goal_dim, 1.0))
    codes = np.eye(3)
    idx = np.repeat(np.arange(3), 4)
    targets = rng.uniform(-0.6, 0.6, (3, goal_dim))
    goals = rng.uniform(-1, 1, (3000, goal_dim))
    goals[2500:] = goals[:500]  # exact duplicates: ties must go to the lower index
    dist = fit_distance(codes[idx], targets[idx], goals, goals, bounds, config=FAST, seed=0)
    index = GoalIndex(dist, goals, leaf_size=64)
    queries = np.concatenate([codes, rng.normal(size=(20, 3))])
    got, value = index.argmin(queries)
    brute = dist.pairwise(queries, goals)
    np.testing.assert_array_equal(got, brute.argmin(axis=1))
    np.testing.assert_array_equal(value, brute.min(axis=1))
    assert index.last_visited < index.n_leaves  # it did prune
    lower = index.lower_bounds(codes)
    for leaf in range(index.n_leaves):  # every bound is below every score of its box
        rows = index.order[index.starts[leaf]: index.ends[leaf]]
        assert np.all(lower[:, leaf] * dist.scale <= brute[:3, rows].min(axis=1) + 1e-5)
