"""The library's pipeline (goalmap.method.pipeline.follow_task): what `goalmap follow` runs, the method's own
exploration and fit, seeded, with clear errors for bad input."""

import json

import numpy as np
import pytest

import goalmap
from goalmap.method.exploration import explore_for
from goalmap.method.follower import InstructionFollower
from goalmap.method.pipeline import FollowRun, follow_task


@pytest.fixture(scope="module")
def task():
    return goalmap.make_task("masspoint-goal")


@pytest.fixture(scope="module")
def run(task):
    return follow_task(task, 1_000, 2, seed=3)


def test_it_is_the_method_step_by_step(task, run):
    demos = task.demonstrate(2, seed=3)
    buffer = explore_for(task, 1_000, demos, seed=3)
    follower = InstructionFollower().fit(task, buffer, demos, seed=3)
    scores, _ = follower.follow(task, seed=3)
    assert isinstance(run, FollowRun)
    np.testing.assert_array_equal(run.buffer.params, buffer.params)
    np.testing.assert_array_equal(run.scores, scores)
    assert run.search == "cem" and run.demos_per_instruction == 2 and run.splits is None
    assert run.scores.shape == (task.n_instructions,) and run.success.dtype == bool
    assert set(run.seconds) == {"explore", "fit"}


def test_two_seeded_runs_agree_and_another_seed_differs(task, run):
    again = follow_task(task, 1_000, 2, seed=3)
    np.testing.assert_array_equal(again.scores, run.scores)
    other = follow_task(task, 1_000, 2, seed=4)
    assert not np.array_equal(other.buffer.params, run.buffer.params)


def test_a_saved_run_loads_back(task, run, tmp_path):
    path = run.save(tmp_path / "f", budget_steps=1_000, seed=3)
    record = json.loads((path / "scores.json").read_text())
    assert record["scores"] == run.scores.tolist() and record["demos"] == 2 and record["search"] == "cem"
    loaded = InstructionFollower.load(path)
    np.testing.assert_array_equal(loaded.evaluate(task, seed=3), run.scores)


def test_bad_input_is_refused_before_any_compute(task):
    with pytest.raises(ValueError, match="budget_steps"):
        follow_task(task, 0, 2)
    with pytest.raises(TypeError, match="demos"):
        follow_task(task, 1_000, "2")
    with pytest.raises(ValueError, match="GiB"):
        follow_task(task, 10**12, 2)
