"""An arena made from outside the library: Gymnasium-Robotics' PointMaze through the public adapter
(tests/umaze_arena.py; goalmap's own PointMaze arenas are tested in tests/test_pointmaze.py).

The controllers see the ball's velocity as well as its position; trajectories, goals and the metric are
positions; GEP draws its goals where the ball can be; the experiments' budgets are sized to its long
episodes; and a sweep's spawned workers know the arena because they import the module that registered it.
"""

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium_robotics", reason="the test extra installs gymnasium-robotics")

import goalmap  # noqa: E402
from goalmap.baselines.wrapper import random_scores  # noqa: E402
from goalmap.envs import unregister_environment  # noqa: E402
from goalmap.experiments import load_results_file, plan_runs, run_sweep  # noqa: E402
from goalmap.experiments.runner import execute  # noqa: E402
from goalmap.method.pipeline import follow_task  # noqa: E402


@pytest.fixture(scope="module")
def umaze_arena():
    """The arena's module, imported (which registers the arena) for these tests only: other tests that run over
    every registered task in this process must not meet it."""
    import importlib
    import sys

    module = (importlib.reload(sys.modules["umaze_arena"]) if "umaze_arena" in sys.modules
              else importlib.import_module("umaze_arena"))
    yield module
    unregister_environment("umaze")


def test_the_arena_is_one_small_file_of_the_public_api(umaze_arena):
    source = Path(umaze_arena.__file__).read_text()
    assert len(source.splitlines()) <= 80
    assert "from goalmap.envs.adapter import from_gymnasium" in source and "goalmap._" not in source


def test_controllers_see_the_velocity_and_trajectories_are_positions(umaze_arena):
    task = goalmap.make_task("umaze-goal")
    assert (task.controller_dim, task.obs_dim, task.policy.obs_dim) == (4, 2, 4)
    params = task.policy.sample(3, np.random.default_rng(0))
    batched, reference = task.rollout(params), task.rollout_env(params)
    assert batched.obs.shape == (3, task.max_steps + 1, 2)
    np.testing.assert_array_equal(batched.obs, reference.obs)  # the adapter's batched rollout is the plain loop's
    assert not np.allclose(batched.obs[:, 1], batched.obs[:, -1])  # the ball moves


def test_goals_are_drawn_where_the_ball_can_be(umaze_arena):
    task = goalmap.make_task("umaze-traj")
    goals = task.sample_goals(np.random.default_rng(0), 500)
    assert goals.shape == (500, 4)
    cells = {umaze_arena.cell_of(g) for g in goals.reshape(-1, 2)}
    assert cells <= set(umaze_arena.FREE) and len(cells) == len(umaze_arena.FREE)  # never inside a wall


def test_the_method_explores_fits_and_follows_in_the_maze(umaze_arena):
    task = goalmap.make_task("umaze-goal")
    demos = task.demonstrate(3, seed=0)
    assert task.success(task.score(demos, demos.instruction_indices)).all()  # the corridor demonstrator
    run = follow_task(task, 6_000, 3, seed=0)
    assert run.buffer.steps <= 6_000 and len(run.buffer) == 6_000 // task.max_steps
    assert run.scores.mean() <= 0.4 * random_scores(task, 5).mean()  # far better than chance
    np.testing.assert_array_equal(follow_task(task, 6_000, 3, seed=0).scores, run.scores)  # seeded


@pytest.mark.slow
def test_a_quick_sweep_runs_on_spawned_workers(umaze_arena, tmp_path):
    runs = plan_runs("data-efficiency", "quick", tasks=["umaze-goal"], methods=["ours", "bc"], seeds=[0])
    assert all(r.config["grid"] == [1_000, 2_000, 4_000] for r in runs)  # the quick grid, sized to 150-step episodes
    paths = run_sweep(runs, execute, results_dir=tmp_path, jobs=2, start_method="spawn", progress=False)
    records = [load_results_file(p) for p in paths]
    assert {r["method"] for r in records} == {"ours", "bc"}
    ours = next(r for r in records if r["method"] == "ours")
    assert [p["steps"] for p in ours["curve"]] == [1_000, 2_000, 4_000]
    assert all(np.isfinite(p["score"]) for r in records for p in r["curve"])
