"""The Goal Exploration Process: determinism, exact budgets, coverage against random search, metrics."""

import numpy as np
import pytest

import goalmap
from goalmap import make_task
from goalmap.method.buffer import Buffer
from goalmap.method.exploration import (
    GEPConfig,
    coverage,
    diversity,
    exploration_curve,
    exploration_curves,
    explore,
    explore_for,
    random_search,
    with_phase,
)


@pytest.fixture(scope="module")
def masspoint():
    return make_task("masspoint-goal")


@pytest.fixture(scope="module", params=["masspoint-traj", "reacher-goal", "reacher-traj"])
def other_task(request):
    return make_task(request.param)


def assert_identical(a: Buffer, b: Buffer):
    assert a.config == b.config and a.steps == b.steps and a.task_name == b.task_name
    for name in ("goals", "params", "obs", "lengths", "step_counts"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


# -- determinism and the budget ----------------------------------------------------------
def test_same_seed_same_buffer(masspoint, other_task):
    for task, budget in ((masspoint, 5000), (other_task, 2000)):
        a, b = explore(task, budget, seed=3), explore(task, budget, seed=3)
        assert_identical(a, b)
        c = explore(task, budget, seed=4)
        assert not np.array_equal(a.params[: len(c)][-5:], c.params[: len(a)][-5:])
    assert_identical(random_search(masspoint, 3000, seed=1), random_search(masspoint, 3000, seed=1))


@pytest.mark.parametrize("budget", [1, 37, 1000, 4321, 10_000])
def test_budget_is_exact_and_never_exceeded(masspoint, budget):
    for buf in (explore(masspoint, budget, seed=0), random_search(masspoint, budget, seed=0)):
        assert buf.steps == int(buf.lengths.sum()) <= budget
        assert budget - buf.steps < masspoint.max_steps  # stopped at the first candidate that did not fit
        np.testing.assert_array_equal(buf.step_counts, np.cumsum(buf.lengths))
        assert buf.config["budget_steps"] == budget


def test_budget_on_reacher(other_task):
    buf = explore(other_task, 1234, seed=0)
    assert buf.steps == int(buf.lengths.sum()) <= 1234 and 1234 - buf.steps < other_task.max_steps


def test_smaller_budget_is_the_head_of_a_larger_one(masspoint):
    """A round's draws never depend on the budget: one long run holds every shorter one."""
    cfg = GEPConfig(n_bootstrap=20, batch_size=8)
    long = explore(masspoint, 8000, seed=2, config=cfg)
    for budget in (500, 3003, 7999):
        short = explore(masspoint, budget, seed=2, config=cfg)
        assert_identical(short, long.head(budget))
    assert_identical(random_search(masspoint, 2500, seed=2), random_search(masspoint, 6000, seed=2).head(2500))
    traj = make_task("masspoint-traj")  # and with goals focused on the demonstrations (explore_for)
    demos = traj.demonstrate(2, seed=0)
    assert_identical(explore_for(traj, 1500, demos, seed=0), explore_for(traj, 3000, demos, seed=0).head(1500))


def test_stored_entries_reproduce(masspoint, other_task):
    """Every stored trajectory is what its stored parameters do, and its goal is task.goals of it."""
    for task in (masspoint, other_task):
        buf = explore(task, 3000, seed=1)
        traj = task.rollout(buf.params)
        np.testing.assert_array_equal(traj.obs, buf.obs)
        np.testing.assert_array_equal(traj.lengths, buf.lengths)
        np.testing.assert_array_equal(task.goals(traj), buf.goals)
        assert buf.goals.shape == (len(buf), task.goal_dim) and buf.params.shape == (len(buf), task.param_dim)


def test_bootstrap_then_perturbed_copies(masspoint):
    """Bootstrap parameters lie in U[-1, 1]; with zero noise, every later entry copies an earlier one."""
    cfg = GEPConfig(n_bootstrap=24, batch_size=8, noise=0.0)
    buf = explore(masspoint, 4000, seed=0, config=cfg)
    assert np.abs(buf.params[:24]).max() <= 1.0
    for i in range(24, len(buf)):
        assert np.any(np.all(buf.params[:24] == buf.params[i], axis=1))
    noisy = explore(masspoint, 4000, seed=0, noise=0.5, config=cfg)
    assert noisy.config["noise"] == 0.5 and np.abs(noisy.params[24:]).max() > 1.0  # not clipped
    clipped = explore(masspoint, 4000, seed=0, config=GEPConfig(n_bootstrap=24, noise=0.5, clip=True))
    assert np.abs(clipped.params).max() <= 1.0
    rnd = random_search(masspoint, 4000, seed=0)
    assert np.abs(rnd.params).max() <= 1.0 and rnd.config["method"] == "random"


def test_gep_covers_more_than_random_search(masspoint):
    """MassPoint goal task, 10,000 steps: GEP's coverage is well above random sampling's."""
    gep = np.array([coverage(explore(masspoint, 10_000, seed=s).goals, masspoint.goal_bounds) for s in range(3)])
    rnd = np.array([coverage(random_search(masspoint, 10_000, seed=s).goals, masspoint.goal_bounds)
                    for s in range(3)])
    assert (gep > rnd + 0.04).all(), (gep, rnd)
    assert gep.mean() >= 1.3 * rnd.mean() and gep.mean() - rnd.mean() >= 0.07, (gep, rnd)


def test_argument_errors(masspoint):
    with pytest.raises(TypeError, match="budget_steps"):
        explore(masspoint, 100.0)
    with pytest.raises(ValueError, match="budget_steps"):
        explore(masspoint, 0)
    with pytest.raises(TypeError, match="config"):
        explore(masspoint, 100, config={"noise": 0.1})
    with pytest.raises(ValueError, match="noise"):
        explore(masspoint, 100, noise=-0.1)
    with pytest.raises(ValueError, match="n_bootstrap"):
        GEPConfig(n_bootstrap=0)
    with pytest.raises(TypeError, match="batch_size"):
        GEPConfig(batch_size=2.5)
    with pytest.raises(ValueError, match="param_low"):
        GEPConfig(param_low=1.0, param_high=-1.0)
    with pytest.raises(TypeError, match="noise"):
        GEPConfig(noise=float("nan"))
    with pytest.raises(ValueError, match="method"):
        exploration_curves(masspoint, 100, [50], seeds=[0], method="cma")


def test_k_nearest_and_progress(masspoint, capsys):
    buf = explore(masspoint, 2000, seed=0, config=GEPConfig(k=3), progress=True)
    assert buf.steps <= 2000 and buf.config["k"] == 3
    assert "step" in capsys.readouterr().err
    explore(masspoint, 500, seed=0)
    assert capsys.readouterr().err == ""


def test_buffer_matches_its_task(masspoint, tmp_path):
    buf = explore(masspoint, 1000, seed=0)
    assert Buffer.load(buf.save(tmp_path / "z.npz")).check_task(masspoint).steps == buf.steps
    with pytest.raises(ValueError, match="task_name"):
        buf.check_task(make_task("reacher-goal"))
    with pytest.raises(ValueError, match="param_dim"):
        buf.check_task(with_phase(masspoint))


def test_with_phase(masspoint):
    phased = with_phase(masspoint)
    assert phased.policy.phase and not masspoint.policy.phase
    assert phased.param_dim == masspoint.param_dim + masspoint.policy.hidden
    buf = explore(phased, 1500, seed=0)
    assert buf.params.shape[1] == phased.param_dim and buf.config["phase"] is True


# -- metrics -----------------------------------------------------------------------------
def test_coverage():
    bounds = (np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    centres = np.stack(np.meshgrid(np.linspace(-0.95, 0.95, 20), np.linspace(-0.95, 0.95, 20)), -1).reshape(-1, 2)
    assert coverage(centres, bounds) == 1.0
    assert coverage(centres[:37], bounds) == 37 / 400
    assert coverage(np.array([[0.01, 0.01], [0.02, 0.02]]), bounds) == 1 / 400
    assert coverage(np.array([[1.0, 1.0], [-1.0, -1.0], [1.5, 0.0]]), bounds) == 3 / 400  # edges count
    assert coverage(np.zeros((0, 2)), bounds) == 0.0
    assert coverage(centres, bounds, bins=10) == 1.0
    # 4-D goals (o_mid, o_T): the final-position half counts
    four = np.concatenate([np.zeros((400, 2)), centres], axis=1)
    bounds4 = (np.full(4, -1.0), np.full(4, 1.0))
    assert coverage(four, bounds4) == 1.0
    with pytest.raises(ValueError, match="bounds"):
        coverage(centres, bounds4)


def test_diversity():
    line = np.stack([np.arange(10.0), np.zeros(10)], axis=1)
    # interior points: neighbours at 1, 1, 2; the two ends: 1, 2, 3; the next ones: 1, 1, 2
    expected = (2 * (1 + 2 + 3) / 3 + 8 * (1 + 1 + 2) / 3) / 10
    assert diversity(line) == pytest.approx(expected)
    assert diversity(line, k=1) == pytest.approx(1.0)
    assert np.isnan(diversity(line[:3]))
    assert diversity(np.zeros((5, 4))) == 0.0


def test_exploration_curve(masspoint):
    buf = explore(masspoint, 6000, seed=0)
    at = [0, 1000, 3000, 6000]
    curve = exploration_curve(buf, masspoint.goal_bounds, at)
    np.testing.assert_array_equal(curve["steps"], at)
    assert curve["entries"][0] == 0 and curve["entries"][-1] == len(buf)
    assert (np.diff(curve["coverage"]) >= 0).all()
    assert curve["coverage"][-1] == coverage(buf.goals, masspoint.goal_bounds)
    assert curve["coverage"][2] == coverage(buf.head(3000).goals, masspoint.goal_bounds)
    curves = exploration_curves(masspoint, 3000, at[:3], seeds=(0, 1), method="random")
    assert curves["coverage"].shape == (2, 3) and curves["diversity"].shape == (2, 3)


def test_budgets():
    from goalmap.tasks.profiles import get_profile

    quick, full = get_profile("quick"), get_profile("full")
    for b in (quick, full):
        for arena in ("masspoint", "reacher"):
            at = b.at_steps(arena)
            assert at[0] == b.first_step and at[-1] == b.curve_steps(arena) and (np.diff(at) > 0).all()
    assert 10_000 in quick.at_steps("masspoint") and 10_000 in full.at_steps("masspoint")
    # chapters 3 and 4 explore with the same budgets: one per task and profile
    assert full.explore_steps("masspoint-traj") == full.explore_steps(goalmap.make_task("masspoint-traj")) == 50_000
