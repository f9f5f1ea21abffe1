"""The cross-entropy method (Algorithm 2): known minima, stopping rules, bounds, determinism."""

import time

import numpy as np
import pytest

from goalmap.method.cem import CEMConfig, cem


def sphere(centres):
    centres = np.asarray(centres, dtype=np.float64)
    return lambda X: ((X - centres[:, None, :]) ** 2).sum(-1)


def himmelblau(X):
    x, y = X[..., 0], X[..., 1]
    return (x**2 + y - 11) ** 2 + (x + y**2 - 7) ** 2


HIMMELBLAU_MINIMA = np.array([(3.0, 2.0), (-2.805118, 3.131312), (-3.779310, -3.283186), (3.584428, -1.848126)])


def rastrigin(shift):
    return lambda X: 10 * X.shape[-1] + ((X - shift) ** 2 - 10 * np.cos(2 * np.pi * (X - shift))).sum(-1)


def booth(X):  # a rotated, elongated bowl; minimum 0 at (1, 3)
    x, y = X[..., 0], X[..., 1]
    return (x + 2 * y - 7) ** 2 + (2 * x + y - 5) ** 2


@pytest.mark.parametrize("dim", [2, 4])
def test_sphere_minima_batched(dim):
    rng = np.random.default_rng(0)
    centres = rng.uniform(-0.8, 0.8, size=(50, dim))
    bounds = (np.full(dim, -1.0), np.full(dim, 1.0))
    res = cem(sphere(centres), len(centres), bounds, seed=0)
    assert res.stop_reason == "converged"
    assert res.goals.shape == (50, dim) and res.objective.shape == (50,)
    # sigma_tol = 2e-3 of a width of 2: converged to within a few 1e-3
    assert np.abs(res.goals - centres).max() < 0.02
    np.testing.assert_allclose(res.objective, sphere(centres)(res.goals[:, None, :])[:, 0])


def test_himmelblau_finds_one_of_its_four_minima():
    bounds = (np.full(2, -5.0), np.full(2, 5.0))
    res = cem(himmelblau, 20, bounds, seed=1)
    gap = np.linalg.norm(res.goals[:, None, :] - HIMMELBLAU_MINIMA[None], axis=-1).min(axis=1)
    # measured over seeds 0-19: median gap about 0.005, worst 0.09
    assert np.median(gap) < 0.01 and gap.max() < 0.15


def test_rastrigin_global_minimum_among_many_local_ones():
    bounds = (np.full(2, -5.0), np.full(2, 5.0))
    config = CEMConfig(n_samples=256, n_elites=25)
    res = cem(rastrigin(np.array([0.5, -1.5])), 20, bounds, config=config, seed=0)
    # local minima are 1 apart with value >= 1; measured over seeds 0-19: 1 problem in 20 ends in one
    err = np.abs(res.goals - [0.5, -1.5]).max(axis=1)
    assert (err < 0.05).mean() >= 0.9


def test_booth_elongated_valley():
    bounds = (np.full(2, -10.0), np.full(2, 10.0))
    res = cem(booth, 20, bounds, config=CEMConfig(smoothing=0.7), seed=0)
    assert np.abs(res.goals - [1.0, 3.0]).max() < 0.05


def test_minimum_outside_the_bounds_lands_on_the_bound_and_samples_stay_inside():
    bounds = (np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    res = cem(sphere([[2.0, 0.3], [-3.0, -4.0]]), 2, bounds, seed=0, record=True)
    np.testing.assert_allclose(res.goals, [[1.0, 0.3], [-1.0, -1.0]], atol=0.01)
    for X in res.history["samples"]:
        assert X.min() >= -1.0 and X.max() <= 1.0


def test_maxits_stops_the_search():
    bounds = (np.full(2, -1.0), np.full(2, 1.0))
    res = cem(sphere([[0.1, 0.2]]), 1, bounds, config=CEMConfig(maxits=3), seed=0, record=True)
    assert res.iterations == 3 and res.stop_reason == "maxits"
    assert len(res.history["mu"]) == 3


def test_time_budget_stops_the_search():
    def slow(X):
        time.sleep(0.03)
        return (X**2).sum(-1)

    bounds = (np.full(2, -1.0), np.full(2, 1.0))
    t0 = time.perf_counter()
    res = cem(slow, 1, bounds, config=CEMConfig(time_budget=0.05, maxits=1000), seed=0)
    assert res.stop_reason == "time"
    assert 1 <= res.iterations <= 3
    assert time.perf_counter() - t0 < 0.5


def test_sigma_shrinks_and_best_is_monotone():
    bounds = (np.full(2, -1.0), np.full(2, 1.0))
    res = cem(sphere([[0.3, -0.4]]), 1, bounds, seed=0, record=True)
    widths = [s.max() for s in res.history["sigma"]]
    assert widths[-1] < widths[0] / 100
    assert res.objective[0] <= min(e[0, 0] for e in res.history["elite_objective"])


def test_seeded_determinism():
    bounds = (np.full(4, -1.0), np.full(4, 1.0))
    f = sphere(np.zeros((3, 4)) + 0.25)
    a = cem(f, 3, bounds, seed=7, record=True)
    b = cem(f, 3, bounds, seed=7, record=True)
    c = cem(f, 3, bounds, seed=8, record=True)
    np.testing.assert_array_equal(a.goals, b.goals)
    np.testing.assert_array_equal(a.history["samples"][0], b.history["samples"][0])
    assert not np.array_equal(a.history["samples"][0], c.history["samples"][0])


def test_init_mu_and_zero_problems():
    bounds = (np.full(2, -1.0), np.full(2, 1.0))
    res = cem(sphere([[0.9, 0.9]]), 1, bounds, init_mu=[[0.8, 0.8]], config=CEMConfig(init_sigma=0.05), seed=0)
    assert np.abs(res.goals - 0.9).max() < 0.01
    empty = cem(lambda X: X.sum(-1), 0, bounds)
    assert empty.goals.shape == (0, 2)


def test_bad_input():
    bounds = (np.full(2, -1.0), np.full(2, 1.0))
    with pytest.raises(ValueError, match="objective must return shape"):
        cem(lambda X: X.sum(), 2, bounds)
    with pytest.raises(ValueError, match="bounds"):
        cem(lambda X: X.sum(-1), 1, (np.ones(2), np.zeros(2)))
    with pytest.raises(ValueError, match="init_mu"):
        cem(lambda X: X.sum(-1), 2, bounds, init_mu=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="n_problems"):
        cem(lambda X: X.sum(-1), -1, bounds)
    with pytest.raises(ValueError, match="n_elites"):
        CEMConfig(n_samples=10, n_elites=20)
    with pytest.raises(ValueError, match="maxits"):
        CEMConfig(maxits=0)
    with pytest.raises(ValueError, match="time_budget"):
        CEMConfig(time_budget=0)
    with pytest.raises(ValueError, match="smoothing"):
        CEMConfig(smoothing=0)
    with pytest.raises(ValueError, match="min_sigma"):
        CEMConfig(min_sigma=0.1, sigma_tol=0.01)
