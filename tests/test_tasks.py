"""Tasks: batched rollouts, demonstrations, instruction sets and their errors."""

import numpy as np
import pytest

from goalmap import TASK_NAMES, make_task

ALL = [(name, space) for name in TASK_NAMES for space in ("default", "alt")]


@pytest.fixture(scope="module", params=ALL, ids=lambda p: f"{p[0]}-{p[1]}")
def task(request):
    name, space = request.param
    return make_task(name, action_space=space)


def test_batched_rollout_equals_env_loop(task):
    params = np.random.default_rng(0).uniform(-1, 1, (48, task.param_dim))
    batched = task.rollout(params)
    single = task.rollout_env(params)
    np.testing.assert_array_equal(batched.lengths, single.lengths)
    np.testing.assert_allclose(batched.obs, single.obs, atol=1e-6)
    assert batched.obs.shape == (48, task.max_steps + 1, 2)


def test_rollout_pads_with_last_observation(task):
    params = np.random.default_rng(1).uniform(-1, 1, (64, task.param_dim))
    traj = task.rollout(params)
    for i in np.flatnonzero(traj.lengths < task.max_steps):
        assert (traj.obs[i, traj.lengths[i]:] == traj.obs[i, traj.lengths[i]]).all()


def test_rollout_is_deterministic(task):
    params = np.random.default_rng(2).uniform(-1, 1, (256, task.param_dim))
    a, b = task.rollout(params), task.rollout(params)
    np.testing.assert_array_equal(a.obs, b.obs)
    np.testing.assert_array_equal(a.lengths, b.lengths)


def test_demonstrations_mostly_succeed(task):
    demos = task.demonstrate(4, seed=0)
    assert len(demos) == 4 * task.n_instructions
    scores = task.score(demos, demos.instruction_indices)
    per_instruction = task.success(scores).reshape(task.n_instructions, 4).mean(axis=1)
    # imperfect on purpose, not useless: most demonstrations of most instructions succeed.
    # In the new action space at half the gear, the Reacher arm cannot pass some waypoints
    # and reach some targets within 15 steps at all (the planner finds no way): half remain.
    floor = 0.5 if (task.name, task.action_space) == ("reacher-traj", "alt") else 0.8
    assert (per_instruction >= 0.5).mean() >= floor, per_instruction
    assert demos.actions.shape == (len(demos), task.max_steps, task.act_dim)


def test_demonstrations_are_seeded():
    task = make_task("reacher-goal")
    a, b, c = task.demonstrate(2, seed=5), task.demonstrate(2, seed=5), task.demonstrate(2, seed=6)
    np.testing.assert_array_equal(a.obs, b.obs)
    np.testing.assert_array_equal(a.actions, b.actions)
    assert not np.array_equal(a.obs, c.obs)


def test_goals_and_bounds():
    task = make_task("masspoint-traj")
    traj = task.rollout(np.random.default_rng(0).uniform(-1, 1, (32, task.param_dim)))
    goals = task.goals(traj)
    assert goals.shape == (32, 4)
    np.testing.assert_array_equal(goals[:, 2:], traj.final)
    mid = traj.obs[np.arange(32), traj.lengths // 2]
    np.testing.assert_array_equal(goals[:, :2], mid)
    low, high = task.goal_bounds
    assert (goals >= low).all() and (goals <= high).all()


def test_instruction_sets():
    onehot = make_task("masspoint-traj")
    assert onehot.instructions.shape == (10, 7)
    np.testing.assert_array_equal(onehot.instructions.sum(axis=1), 2)
    rb = make_task("masspoint-traj", instruction_set="random-binary", seed=3)
    assert rb.instructions.shape == (10, 8)
    assert len(np.unique(rb.instructions, axis=0)) == 10
    np.testing.assert_array_equal(
        rb.instructions, make_task("masspoint-traj", instruction_set="random-binary", seed=3).instructions
    )
    codes = np.arange(15, dtype=float).reshape(5, 3)
    np.testing.assert_array_equal(make_task("reacher-goal", instruction_set=codes).instructions, codes)


def test_other_layout_is_used_everywhere():
    targets = [(-0.5, 0.5), (0.5, 0.5), (0.0, 0.8)]
    task = make_task("masspoint-goal", targets=targets)
    assert task.n_instructions == 3
    demos = task.demonstrate(3, seed=0)
    assert task.success(task.score(demos, demos.instruction_indices)).mean() >= 0.8


@pytest.mark.parametrize(
    "kwargs, exc, word",
    [
        (dict(name="masspoint"), ValueError, "name"),
        (dict(name="masspoint-goal", action_space="fast"), ValueError, "action_space"),
        (dict(name="masspoint-goal", instruction_set="words"), ValueError, "instruction_set"),
        (dict(name="masspoint-goal", instruction_set=np.eye(4)), ValueError, "instruction_set"),
        (dict(name="masspoint-goal", instruction_set=np.full((5, 5), np.nan)), ValueError, "instruction_set"),
        (dict(name="masspoint-goal", targets=[(0, 0, 0)]), ValueError, "targets"),
        (dict(name="masspoint-goal", waypoints=[(0, 0)]), ValueError, "waypoints"),
    ],
)
def test_make_task_errors(kwargs, exc, word):
    name = kwargs.pop("name")
    with pytest.raises(exc, match=word):
        make_task(name, **kwargs)


def test_rollout_and_demo_errors():
    task = make_task("masspoint-goal")
    with pytest.raises(ValueError, match="params"):
        task.rollout(np.zeros((3, task.param_dim + 1)))
    with pytest.raises(ValueError, match="params"):
        task.rollout(np.full((3, task.param_dim), np.nan))
    with pytest.raises(ValueError, match="demos_per_instruction"):
        task.demonstrate(0)
    with pytest.raises(TypeError, match="demos_per_instruction"):
        task.demonstrate(2.5)


def test_repeated_demonstrations_are_copies_of_one_draw():
    task = make_task("masspoint-traj")
    a = task.demonstrate(2, seed=7)
    a.obs[:] = 0.0  # a caller's change never reaches the next caller
    b, c = task.demonstrate(2, seed=7), task.demonstrate(2, seed=8)
    assert not np.array_equal(b.obs, a.obs) and not np.array_equal(b.obs, c.obs)
    np.testing.assert_array_equal(b.obs, make_task("masspoint-traj").demonstrate(2, seed=7).obs)


def test_help_on_task_names_its_attributes_and_make_task_its_types():
    import inspect
    import pydoc

    import goalmap

    text = pydoc.render_doc(goalmap.Task, renderer=pydoc.plaintext)
    for attribute in ("instructions:", "meanings:", "targets, waypoints:", "language:", "max_steps:"):
        assert attribute in text, attribute
    hints = inspect.signature(make_task).parameters
    assert all(p.annotation is not inspect.Parameter.empty for p in hints.values())
    assert inspect.signature(make_task).return_annotation == "Task"


def test_the_repr_of_trajectories_and_demos_gives_sizes_not_arrays():
    from goalmap import Demos, Trajectories

    task = make_task("masspoint-goal")
    params = np.random.default_rng(0).uniform(-1, 1, (300, task.param_dim))
    traj = task.rollout(params)
    text = repr(traj)
    lo, hi = traj.lengths.min(), traj.lengths.max()
    assert text == f"Trajectories(n=300, obs=300x51x2 float32, lengths {lo} to {hi}, steps={traj.steps:,})"
    assert repr(traj.subset([])) == "Trajectories(n=0, obs=0x51x2 float32, lengths none, steps=0)"
    demos = task.demonstrate(2, seed=0)
    assert isinstance(demos, Demos) and repr(demos).startswith("Demos(n=10, obs=10x51x2 float32, lengths ")
    assert "instructions=5, actions=10x50x1" in repr(demos) and "array" not in repr(demos)
    assert isinstance(demos.trajectories(), Trajectories) and len(repr(demos)) < 200
