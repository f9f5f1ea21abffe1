"""goalmap's own PointMaze arenas (goalmap.envs.pointmaze): Gymnasium-Robotics' UMaze and Medium mazes.

The tasks build and roll out; goals are never drawn inside a wall and layouts there are refused; the corridor
demonstrator follows at least 95% of each instruction's demonstrations on both mazes (all of a few in the default
run, 40 per instruction behind ``slow``); seeded rollouts and demonstrations agree bit for bit; the environments
pass Gymnasium's checker; and the library imports without Gymnasium-Robotics.
"""

import subprocess
import sys

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

pytest.importorskip("gymnasium_robotics", reason="the [robotics] extra (the test extra installs it)")

import goalmap  # noqa: E402
from goalmap.envs import environment_names, load_optional, task_names, unregister_environment  # noqa: E402
from goalmap.envs.demonstrators import demonstrate  # noqa: E402
from goalmap.experiments import get_experiment, thresholds  # noqa: E402

ARENAS = ("pointmaze", "pointmaze_medium")
TASKS = [f"{arena}-{kind}" for arena in ARENAS for kind in ("goal", "traj")]


@pytest.fixture(scope="module")
def tasks():
    """The four tasks, registered for these tests only: other tests that run over every registered task in this
    process must not meet them."""
    load_optional("pointmaze")
    yield {name: goalmap.make_task(name) for name in TASKS}
    for arena in ARENAS:
        if arena in environment_names():
            unregister_environment(arena)


@pytest.fixture(scope="module")
def geometry(tasks):
    from goalmap.envs.pointmaze import GEOMETRY

    return GEOMETRY


def test_registered_on_first_use_only(tasks):
    unregister_environment("pointmaze")
    assert "pointmaze-goal" not in task_names(optional=True)
    task = goalmap.make_task("pointmaze-goal")  # registers it again
    assert "pointmaze-goal" in task_names(optional=True) and task.env_id == "goalmap/PointMazeUMazeGoal-v0"
    assert "pointmaze-goal" not in task_names()  # the book's experiments still run over their own arenas only
    assert all(not t.startswith("pointmaze") for t in get_experiment("data-efficiency").task_names())
    assert thresholds()["pointmaze-goal"] == task.success_threshold
    from goalmap.cli import build_parser

    args = build_parser().parse_args(["follow", "pointmaze_medium-traj", "--budget-steps", "10", "--demos", "1"])
    assert args.task == "pointmaze_medium-traj"


@pytest.mark.parametrize("name", TASKS)
def test_the_tasks_build_with_the_benchmarks_settings(tasks, name):
    task = tasks[name]
    medium = name.startswith("pointmaze_medium")
    assert task.max_steps == (600 if medium else 300)  # the benchmark's max_episode_steps
    assert (task.controller_dim, task.obs_dim, task.act_dim) == (4, 2, 2)  # position and velocity; a force
    assert (task.success_threshold, task.strict_threshold) == (0.45, 0.2)
    assert len(task.targets) == 5 and task.n_instructions == (5 if task.kind == "goal" else 10)
    assert task.environment.budget_scale == (4 if medium else 2)
    scores = np.array([0.1, 0.3, 0.5])
    assert task.success(scores).tolist() == [True, True, False]
    assert task.success(scores, task.strict_threshold).tolist() == [True, False, False]
    from goalmap.baselines.ppo import PPOConfig

    assert PPOConfig.for_task(task).reward == "benchmark"  # PPO learns from PointMaze's own dense reward


def test_rollouts_are_positions_and_the_batched_one_is_the_plain_loop(tasks):
    task = tasks["pointmaze-goal"]
    params = task.policy.sample(3, np.random.default_rng(0))
    batched, reference = task.rollout(params), task.rollout_env(params)
    assert batched.obs.shape == (3, 301, 2) and (batched.lengths == 300).all()
    np.testing.assert_array_equal(batched.obs, reference.obs)
    np.testing.assert_array_equal(task.rollout(params).obs, batched.obs)  # seeded by nothing: the same
    assert not np.allclose(batched.obs[:, 0], batched.obs[:, -1])  # the ball moves
    np.testing.assert_allclose(batched.obs[:, 0], np.tile(task.environment.start, (3, 1)), atol=1e-6)


def test_start_noise_is_the_benchmarks_own_and_seeded(tasks):
    noisy = tasks["pointmaze-goal"].with_start_noise(0.25)
    params = noisy.policy.sample(2, np.random.default_rng(1))
    a, b = noisy.rollout(params, seed=3), noisy.rollout(params, seed=3)
    np.testing.assert_array_equal(a.obs, b.obs)
    assert not np.allclose(a.obs[0, 0], noisy.environment.start)  # a start of its own
    assert np.abs(a.obs[:, 0] - np.array([-1.0, -1.0])).max() <= 0.25 + 1e-6  # within the start cell's noise


@pytest.mark.parametrize("arena", ARENAS)
def test_goals_are_never_inside_a_wall(tasks, geometry, arena):
    task, maze = tasks[f"{arena}-traj"], geometry[arena]
    goals = task.sample_goals(np.random.default_rng(0), 2_000)
    assert goals.shape == (2_000, 4)
    points = goals.reshape(-1, 2)
    assert (maze.wall_distance(points) >= 0.1).all()  # the ball's centre, a radius from every wall
    assert {maze.cell_of(p) for p in points} == set(maze.free_cells)  # and everywhere it can be
    np.testing.assert_array_equal(task.sample_goals(np.random.default_rng(0), 2_000), goals)
    for p in [*task.targets, *task.waypoints]:
        assert maze.cell_of(p) in maze.free_cells


@pytest.mark.parametrize("kwargs, error, words", [
    ({"targets": [[0.0, 0.0]]}, ValueError, "targets [[0.0, 0.0]] lie where the agent"),  # a wall cell
    ({"targets": [[1.0, 1.0], [1.45, 1.0]]}, ValueError, "targets [[1.45, 1.0]] lie where"),  # into the wall
    ({"targets": [[3.0, 0.0]]}, ValueError, "targets must lie inside"),
    ({"targets": [[0.0, 1.0, 2.0]]}, ValueError, "targets must have shape (k, 2)"),
    ({"targets": "top"}, TypeError, "targets must be an array"),
    ({"targets": [[np.nan, 1.0]]}, ValueError, "targets must be finite"),
    ({"action_space": "alt"}, ValueError, "action_space must be 'default'"),
    ({"waypoints": [[1.0, 1.0]]}, ValueError, "waypoints are only used by trajectory tasks"),
])
def test_bad_inputs_are_refused_naming_the_argument(tasks, kwargs, error, words):
    with pytest.raises(error) as info:
        goalmap.make_task("pointmaze-goal", **kwargs)
    assert words in str(info.value)


def test_bad_waypoints_and_routes_are_refused(tasks, geometry):
    with pytest.raises(ValueError, match=r"waypoints \[\[0.0, 0.0\]\] lie where"):
        goalmap.make_task("pointmaze-traj", waypoints=[[0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(ValueError, match="is a wall or off the map"):
        geometry["pointmaze"].route((3, 1), (2, 2))
    with pytest.raises(ValueError, match="name must be one of"):
        goalmap.make_task("pointmaze-path")


@pytest.mark.filterwarnings("ignore:.*space (minimum|maximum) value is")  # the adapter's unbounded velocities
@pytest.mark.parametrize("name", TASKS)
def test_gymnasiums_checker_passes(tasks, name):
    env = tasks[name].make_env()
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def _success_by_instruction(task, demos_per_instruction, seed):
    demos = task.demonstrate(demos_per_instruction, seed=seed)
    scores = task.score(demos, demos.instruction_indices).reshape(task.n_instructions, demos_per_instruction)
    return task.success(scores).mean(axis=1), demos


@pytest.mark.parametrize("name", TASKS)
def test_the_demonstrator_follows_every_instruction(tasks, name):
    rate, demos = _success_by_instruction(tasks[name], 2, seed=11)
    assert (rate == 1.0).all(), f"{name}: success per instruction {rate.tolist()}"
    assert (demos.tries == 1).all()  # no try discarded: these rates are first tries


@pytest.mark.slow
@pytest.mark.parametrize("name", TASKS)
def test_the_demonstrator_follows_95_percent_of_each_instructions_demonstrations(tasks, name):
    rate, _ = _success_by_instruction(tasks[name], 40, seed=0)
    assert (rate >= 0.95).all(), f"{name}: success per instruction {rate.tolist()}"


def test_demonstrations_are_seeded_and_vary_like_a_persons(tasks):
    task = tasks["pointmaze-traj"]
    rows = [(6, task.waypoints[1], task.targets[1])] * 2  # pass the far bend, then come back down

    def draw(seed):
        env = task.make_env()
        demos = demonstrate(task.demonstrator, env, "traj", rows, task.demo_config, np.random.default_rng(seed),
                            max_steps=task.max_steps, act_dim=task.act_dim, position=task.environment.position)
        env.close()
        return demos

    a, b = draw(4), draw(4)
    np.testing.assert_array_equal(a.obs, b.obs)
    np.testing.assert_array_equal(a.actions, b.actions)
    np.testing.assert_array_equal(a.observed, b.observed)
    assert np.abs(a.obs[0] - a.obs[1]).max() > 0.05  # two tries of one instruction differ
    assert np.abs(draw(5).obs - a.obs).max() > 0.05
    assert a.observed.shape == (2, 301, 4)  # what the controllers see, kept for behaviour cloning


def test_a_waypoint_picks_the_way_round_the_loop(tasks, geometry):
    """Medium: the two ways round the middle loop to target 3 are as long; the waypoint says which is taken."""
    task, maze = tasks["pointmaze_medium-traj"], geometry["pointmaze_medium"]
    demos = task.demonstrate(2, seed=2)
    left, right = (5, 1), (5, 3)  # a cell only the left way passes, one only the right way does
    for j, (way, other) in enumerate([(left, right), (right, left)]):
        rows = np.flatnonzero(demos.instruction_indices == j * 5 + 3)  # pass waypoint j, then reach target 3
        for r in rows:
            cells = {maze.cell_of(p) for p in demos.obs[r]}
            assert way in cells and other not in cells, (j, sorted(cells))


def test_the_library_imports_without_gymnasium_robotics():
    code = ("import sys; sys.modules['gymnasium_robotics'] = None\n"
            "import goalmap\n"
            "goalmap.make_task('masspoint-goal')\n"
            "try:\n"
            "    goalmap.make_task('pointmaze-goal')\n"
            "except ImportError as exc:\n"
            "    print('refused:', exc)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr
    assert "refused: the PointMaze arenas need Gymnasium-Robotics: pip install -e '.[robotics]'" in out.stdout


# -- Experiment M1 ---------------------------------------------------------------------------------
def test_m1_runs_experiment_1s_protocol_on_the_maze_and_reads_both_radii(tasks, tmp_path):
    from goalmap.experiments import execute, plan_runs
    from goalmap.experiments.catalog import maze as m1

    runs = plan_runs("maze", "quick")
    assert {(r.task, r.method) for r in runs} == {("pointmaze-goal", m) for m in ("ours", "ppo", "bc")}
    assert len(plan_runs("maze", "full")) == 2 * 3 * 5  # both tasks, three methods, five seeds
    (ours,) = [r for r in runs if r.method == "ours" and r.seed == 0]
    assert ours.config["grid"] == [600, 1200]  # the maze's own steps: not scaled by its budget_scale
    (ppo,) = plan_runs("maze", "full", tasks=["pointmaze-goal"], methods=["ppo"], seeds=[0])
    assert ppo.settings["ppo"]["reward"] == "benchmark"  # PointMaze's own dense reward, recorded
    curve = execute(ours)
    assert [p["steps"] for p in curve] == [600, 1200] and all("oracle_success" in p for p in curve)
    again = execute(ours)
    assert again == curve  # seeded: bit for bit
    record = {"task": ours.task, "method": "ours", "seed": 0, "curve": curve}
    rows = m1.maze_table([record])
    for row, point in zip(rows, curve):
        strict = np.mean(np.array(point["scores"]) <= tasks["pointmaze-goal"].strict_threshold)
        assert row["strict"] == strict <= row["success"] == point["success"]
        assert row["oracle_success"] == point["oracle_success"]
    numbers = m1.page_numbers(rows)
    assert numbers["m1-pointmaze-goal-ours-success"] == f"{curve[-1]['success']:.0%}"
    assert numbers["m1-pointmaze-traj-ours-success"] == "n/a"  # no run of it given
    assert "| pointmaze-goal | ours | 1,200 |" in m1.maze_markdown(rows)
    with pytest.raises(ValueError, match="method"):
        m1.run_maze("pointmaze-goal", "sac", 0, "quick", m1.MAZE.config("quick"))
    from goalmap.report import report

    table = report.steps_markdown(tmp_path, "maze")  # the report's extension table, before any full run
    assert table.count("not yet measured (0 of 5 runs)") == 6 and "pointmaze-traj" in table


def test_chapter_11s_sentences_say_no_more_than_their_numbers():
    from goalmap.experiments.catalog import maze as m1

    def row(task, method, steps, success, oracle=None):
        r = {"task": task, "method": method, "steps": steps, "n": 5, "score": 0.3, "success": success,
             "strict": success / 2}
        return r if oracle is None else {**r, "oracle_success": oracle}

    rows = [row("pointmaze-goal", "ours", 50_000, 0.96, 0.96), row("pointmaze-goal", "ours", 200_000, 0.92, 1.0),
            row("pointmaze-goal", "ppo", 200_000, 0.8), row("pointmaze-traj", "ours", 200_000, 0.5, 0.9)]
    said = m1.page_sentences(rows)
    assert said["m1-answer-goal"].startswith("On the goal task, ours follows 92% of the instructions")
    assert "at its best budget, 50,000 steps, 96%, which meets the bar of 90%" in said["m1-answer-goal"]
    assert "PPO, trained on the benchmark's own dense reward, follows 80%." in said["m1-answer-goal"]
    assert "BC" not in said["m1-answer-goal"]  # no BC rows: nothing said of it
    assert "misses the bar of 80%" in said["m1-answer-traj"]
    # ours 8 points below its oracle: not "as well as the buffer allows"; 50 points below: the mapping's gap
    assert said["m1-transfer-goal"].startswith("On the goal task the buffer holds more than the mapping finds")
    assert said["m1-transfer-traj"].startswith("On the trajectory task the buffer holds more than")
    close = m1.page_sentences([row("pointmaze-goal", "ours", 200_000, 0.97, 1.0)])
    assert close["m1-transfer-goal"].startswith("On the goal task ours follows as well as the buffer allows")
    assert close["m1-answer-traj"].startswith("The trajectory task's runs are not all there yet")
    quick = m1.page_sentences(rows, judge=False)  # the quick profile's budgets are not M1's: no bar
    assert "bar" not in quick["m1-answer-goal"] and "bar" not in quick["m1-answer-traj"]


def test_stacked_animations_hold_their_last_frame_and_pad_to_the_widest():
    from goalmap.plots.animation import stack_frames

    a, b = np.zeros((3, 4, 5, 3), np.uint8), np.full((2, 2, 7, 3), 9, np.uint8)
    out = stack_frames([a, b], gap=1)
    assert out.shape == (3, 4 + 1 + 2 + 1, 7, 3)
    assert (out[2, 5:7, :, :] == 9).all()  # b held at its last frame
    assert (out[:, :4, 5:] == 255).all() and (out[:, 4] == 255).all()  # padding and the gap are white
    with pytest.raises(ValueError, match="animations"):
        stack_frames([])
