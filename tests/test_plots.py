"""Plots: every drawing function draws what it says into an Agg figure."""

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure

from goalmap import TASK_NAMES, Trajectories, make_task, plots


@pytest.fixture(scope="module", params=TASK_NAMES)
def task(request):
    return make_task(request.param)


def new_ax(n=1):
    fig = Figure(figsize=(3 * n, 3))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, n, squeeze=False)[0]
    return fig, axes if n > 1 else axes[0]


def with_gid(ax, gid):
    return [a for a in ax.get_children() if a.get_gid() == gid]


def test_instruction_colors_are_tab10_and_stable():
    c = plots.instruction_colors(12)
    assert len(c) == 12 and c == plots.instruction_colors(12)
    assert c[10] == c[0] and len(set(c[:10])) == 10
    assert plots.instruction_colors(0) == []
    with pytest.raises(ValueError, match="n"):
        plots.instruction_colors(-1)
    with pytest.raises(TypeError, match="n"):
        plots.instruction_colors(2.5)


def test_method_colors_are_distinct():
    assert set(plots.METHOD_COLORS) >= {"ours", "ppo", "bc", "random"}
    rgba = [to_rgba(c) for c in plots.METHOD_COLORS.values()]
    assert len(set(rgba)) == len(rgba)


def test_draw_arena_from_task(task):
    fig, ax = new_ax()
    assert plots.draw_arena(ax, task) is ax
    circles = with_gid(ax, "target")
    assert len(circles) == len(task.targets)
    assert all(c.get_radius() == task.cfg.r_touch for c in circles)  # to scale
    np.testing.assert_allclose([c.center for c in circles], task.targets)
    waypoints = with_gid(ax, "waypoint")
    if task.kind == "traj":
        np.testing.assert_allclose(np.c_[waypoints[0].get_xdata(), waypoints[0].get_ydata()], task.waypoints)
    else:
        assert waypoints == []
    assert len(with_gid(ax, "start")) == 1
    assert len(with_gid(ax, "wall" if task.arena == "masspoint" else "reach")) == 1
    texts = {t.get_text() for t in ax.texts}
    assert {f"T{i}" for i in range(len(task.targets))} <= texts
    assert ax.get_aspect() == 1.0
    fig.canvas.draw()


def test_draw_arena_from_env_matches_task(task):
    env = task.make_env()
    for k in range(task.n_instructions):
        fig_t, ax_t = new_ax()
        fig_e, ax_e = new_ax()
        plots.draw_arena(ax_t, task, instruction=k)
        plots.draw_arena(ax_e, env.unwrapped, instruction=k)
        # the env does not know its instructions: plots assumes the Task's order
        assert ax_t.get_title() == ax_e.get_title() == task.meanings[k]
        rings_t = [c.center for c in with_gid(ax_t, "instruction") if hasattr(c, "center")]
        rings_e = [c.center for c in with_gid(ax_e, "instruction") if hasattr(c, "center")]
        np.testing.assert_allclose(rings_t, rings_e)
        way, tgt = task.instruction_points([k])
        expected = [tgt[0]] if task.kind == "goal" else [way[0], tgt[0]]
        np.testing.assert_allclose(rings_t, expected)
    plots.draw_arena(new_ax()[1], env)  # the gym.make wrapper works too
    env.close()


def test_draw_arena_errors():
    task = make_task("masspoint-goal")
    with pytest.raises(TypeError, match="task_or_env"):
        plots.draw_arena(new_ax()[1], object())
    with pytest.raises(ValueError, match="instruction"):
        plots.draw_arena(new_ax()[1], task, instruction=task.n_instructions)
    with pytest.raises(TypeError, match="instruction"):
        plots.draw_arena(new_ax()[1], task, instruction="reach target 0")


def test_draw_trajectories_one_line_per_row(task):
    traj = task.rollout(task.policy.sample(7, np.random.default_rng(0)))
    fig, ax = new_ax()
    lines = plots.draw_trajectories(ax, traj, color="k")
    assert len(lines) == 7 and len(ax.lines) == 7
    for line, n in zip(lines, traj.lengths):
        assert len(line.get_xdata()) == n + 1  # the steps taken, not the padding
    ends = with_gid(ax, "ends")
    assert len(ends) == 1 and len(ends[0].get_offsets()) == 7
    np.testing.assert_allclose(ends[0].get_offsets(), traj.final)
    fig.canvas.draw()


def test_draw_trajectories_colours():
    task = make_task("masspoint-traj")
    demos = task.demonstrate(2, seed=0)
    fig, ax = new_ax()
    lines = plots.draw_trajectories(ax, demos, end_marker=False)
    palette = plots.instruction_colors(task.n_instructions)
    assert [to_rgba(line.get_color()) for line in lines] == [palette[k] for k in demos.instruction_indices]
    assert with_gid(ax, "ends") == []
    colors = ["r"] * len(demos)
    lines = plots.draw_trajectories(ax, demos, colors=colors)
    assert all(to_rgba(line.get_color()) == to_rgba("r") for line in lines)
    with pytest.raises(ValueError, match="colors"):
        plots.draw_trajectories(ax, demos, colors=["r"])
    with pytest.raises(ValueError, match="color"):
        plots.draw_trajectories(ax, demos, color="r", colors=colors)
    empty = Trajectories(np.zeros((0, task.max_steps + 1, 2), np.float32), np.zeros(0, np.int64))
    assert plots.draw_trajectories(ax, empty) == []


def test_draw_instruction_panels(task):
    # random controllers, two assigned to each instruction (demos work the same way, see below)
    idx = np.repeat(np.arange(task.n_instructions), 2)
    traj = task.rollout(task.policy.sample(len(idx), np.random.default_rng(0)))
    fig, axes = new_ax(task.n_instructions + 1)
    used = plots.draw_instruction_panels(axes, task, traj, instruction_indices=idx)
    assert len(used) == task.n_instructions
    for k, ax in enumerate(used):
        traj_lines = [line for line in ax.lines if line.get_gid() is None]
        assert len(traj_lines) == 2  # the two demonstrations of instruction k
        assert ax.get_title() == plots.short_meaning(task, k)
    assert not axes[-1].axison
    with pytest.raises(ValueError, match="axes"):
        plots.draw_instruction_panels(axes[:2], task)
    with pytest.raises(ValueError, match="instruction_indices"):
        plots.draw_instruction_panels(axes, task, traj)
    fig.canvas.draw()


def test_draw_instruction_panels_reads_demos_instructions():
    task = make_task("masspoint-traj")
    demos = task.demonstrate(2, seed=0)
    fig, axes = new_ax(task.n_instructions)
    for k, ax in enumerate(plots.draw_instruction_panels(axes, task, demos)):
        (line_a, line_b) = [line for line in ax.lines if line.get_gid() is None]
        rows = np.flatnonzero(demos.instruction_indices == k)
        np.testing.assert_allclose(line_a.get_xdata(), demos.obs[rows[0], : demos.lengths[rows[0]] + 1, 0])


def test_draw_goal_metric():
    task = make_task("masspoint-goal")
    traj = task.rollout(task.policy.sample(5, np.random.default_rng(0)))
    fig, ax = new_ax()
    score = plots.draw_goal_metric(ax, task, traj, 2, row=3)
    assert score == pytest.approx(task.score(traj.subset([3]), np.array([2]))[0])
    (line,) = with_gid(ax, "distance")
    xy = np.c_[line.get_xdata(), line.get_ydata()]
    np.testing.assert_allclose(xy, [traj.final[3], task.targets[2]])
    assert np.linalg.norm(xy[0] - xy[1]) == pytest.approx(score)
    fig.canvas.draw()


def test_draw_traj_metric():
    task = make_task("masspoint-traj")
    traj = task.rollout(task.policy.sample(5, np.random.default_rng(1)))
    fig, ax = new_ax()
    terms = plots.draw_traj_metric(ax, task, traj, 6, row=2)
    way, tgt = task.instruction_points([6])
    assert terms["score"] == pytest.approx(np.hypot(terms["d1"], terms["d2"]))
    assert terms["score"] == pytest.approx(task.score(traj.subset([2]), np.array([6]))[0])
    assert terms["t_star"] <= terms["t_target"] <= traj.lengths[2]
    for gid, point, d in (("d_1", way[0], terms["d1"]), ("d_2", tgt[0], terms["d2"])):
        (line,) = with_gid(ax, gid)
        xy = np.c_[line.get_xdata(), line.get_ydata()]
        np.testing.assert_allclose(xy[1], point)
        assert np.linalg.norm(xy[0] - xy[1]) == pytest.approx(d, abs=1e-6)
    with pytest.raises(ValueError, match="trajectory task"):
        plots.draw_traj_metric(ax, make_task("masspoint-goal"), traj, 0)
    fig.canvas.draw()


@pytest.mark.parametrize("name", TASK_NAMES)
def test_render_arena_rgb(name):
    env = make_task(name).make_env()
    env.reset(seed=0)
    blank = plots.render_arena_rgb(env, np.zeros((0, 2)), size=120)
    path = np.array([[0.0, -0.8], [0.1, -0.5], [0.15, -0.2]]) * (1.0 if "masspoint" in name else 0.2)
    img = plots.render_arena_rgb(env, path, size=120)
    env.close()
    assert img.shape == (120, 120, 3) and img.dtype == np.uint8
    assert img.std() > 10 and len(np.unique(img.reshape(-1, 3), axis=0)) > 5  # not blank
    assert (img != blank).any()  # the path shows
    with pytest.raises(ValueError, match="size"):
        plots.render_arena_rgb(env, path, size=0)


def test_masspoint_render_uses_render_arena_rgb():
    env = make_task("masspoint-traj").make_env(render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    for _ in range(8):
        env.step(np.array([0.5], np.float32))
    later = env.render()
    env.close()
    assert first.shape == later.shape and first.ndim == 3 and first.shape[2] == 3
    assert first.dtype == np.uint8 and (first != later).any()


def test_markdown_table():
    table = plots.markdown_table(["code", "meaning"], [["1 0", "a|b"], ["0 1", "c"]])
    assert table.splitlines() == ["| code | meaning |", "|---|---|", "| 1 0 | a\\|b |", "| 0 1 | c |"]
    with pytest.raises(ValueError, match="cells"):
        plots.markdown_table(["a", "b"], [["1"]])


def test_draw_picks_one_line_per_rule_per_instruction():
    from goalmap.method.analysis import buffer_scores
    from goalmap.method.exploration import explore

    t = make_task("masspoint-traj")
    buffer, demos = explore(t, 2_000, seed=0), t.demonstrate(2, seed=0)
    metric = buffer_scores(t, buffer)
    picks = {"best": metric.argmin(axis=1), "worst": metric.argmax(axis=1)}
    fig = Figure(figsize=(10, 4))
    FigureCanvasAgg(fig)
    panels = plots.draw_picks(fig.subplots(2, 5), t, buffer, demos, picks, scores=metric)
    assert len(panels) == t.n_instructions
    for k, ax in enumerate(panels):
        labels = ax.get_legend_handles_labels()[1]
        assert labels == [f"best: {metric[k].min():.2f}", f"worst: {metric[k].max():.2f}"]
    with pytest.raises(ValueError, match="picks"):
        plots.draw_picks(fig.subplots(2, 5), t, buffer, demos, {str(i): picks["best"] for i in range(6)})


def test_trajectory_goals_figure_draws_every_variant_and_the_oracles():
    from goalmap.experiments import thresholds

    def record(task, method, seed, level):
        curve = [{"steps": b, "score": level / b ** 0.2, "success": 0.0, "scores": [0.0], "oracle": 0.5 / b ** 0.2,
                  "oracle_success": 0.0, "oracle_scores": [0.0]} for b in (1_000, 10_000, 100_000)]
        return {"experiment": "trajectory-goals", "task": task, "method": method, "seed": seed, "curve": curve}

    recs = [record(t, m, s, 2.0) for t in ("masspoint-traj", "reacher-traj")
            for m in ("ours", "ours-latent", "ours-latent-focus") for s in (0, 1)]
    fig = plots.figure_trajectory_goals(recs, thresholds())
    ax = fig.axes[0]
    assert {line.get_gid() for line in ax.get_lines()} >= {"curve-ours", "curve-ours-latent", "oracle"}
    oracles = [line for line in ax.get_lines() if line.get_gid() == "oracle"]
    assert [line.get_label() for line in oracles] == ["oracle (n=2)", "oracle, focused GEP (n=2)"]
    assert np.allclose(oracles[0].get_ydata(), [0.5 / b ** 0.2 for b in (1_000, 10_000, 100_000)])
    assert plots.method_color("ours-latent") != plots.method_color("ours")


@pytest.mark.parametrize("name", ["masspoint-goal", "reacher-goal"])
def test_a_heat_map_is_not_hidden_by_the_arena(name):
    """The heat map shows: nothing of the arena's filled background is drawn over it, and its pixels vary."""
    task = make_task(name)
    xs, ys, goals = plots.goal_grid(task, 24)
    fig = Figure(figsize=(3, 3))
    ax = fig.subplots()
    mesh = plots.draw_heatmap(ax, task, np.linalg.norm(goals, axis=1), xs, ys)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    area = ax.bbox.width * ax.bbox.height
    covering = [p for p in ax.patches if p.get_zorder() >= mesh.get_zorder() and p.get_fill()
                and to_rgba(p.get_facecolor())[3] > 0 and p.get_window_extent().width
                * p.get_window_extent().height > 0.2 * area]  # targets are small; a background is not
    assert not covering, [p.get_gid() for p in covering]
    pixels = np.asarray(canvas.buffer_rgba())[..., :3].reshape(-1, 3)
    assert len(np.unique(pixels // 16, axis=0)) > 20  # a colour ramp, not one grey disc
