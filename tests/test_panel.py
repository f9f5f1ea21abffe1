"""Chapter 4's panel: following a chosen instruction or a new target, its static figure, its widgets, its errors."""

import io
import sys

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

import goalmap
from goalmap.method.distance import DistanceConfig
from goalmap.method.exploration import explore
from goalmap.method.follower import FollowerConfig, InstructionFollower
from goalmap.plots.panel import draw_choices, follow_panel, follow_target, panel_is_live

#: A light Dist_phi training: the tests check what the panel does with a follower, not how well it follows.
FAST = FollowerConfig(distance=DistanceConfig(batches_per_epoch=40, batch_size=256))


@pytest.fixture(scope="module")
def mp():
    """MassPoint goal task, 3,000 GEP steps, 2 demos per instruction, fitted (seed 0)."""
    task = goalmap.make_task("masspoint-goal")
    buffer = explore(task, 3_000, seed=0)
    follower = InstructionFollower(FAST).fit(task, buffer, task.demonstrate(2, seed=0), seed=0)
    return task, follower


def _far_goal(task, follower):
    """A buffer entry whose goal is far from the start, the walls and every target: a valid new target."""
    goals = follower.buffer.goals
    far = ((np.linalg.norm(goals[:, None] - task.targets[None], axis=-1).min(axis=1) > 0.2)
           & (np.linalg.norm(goals - np.asarray(task.cfg.start), axis=1) > 0.2) & (np.abs(goals).max(axis=1) < 0.9))
    assert far.any()
    return int(np.flatnonzero(far)[0])


def test_an_instruction_is_followed_as_the_follower_follows_it(mp):
    task, follower = mp
    scores, trajectories = follower.follow(task)
    for k in range(task.n_instructions):
        f = follow_target(follower, task, k)
        assert (f.task is task and f.instruction == k and not f.new_target and f.meaning == task.meanings[k])
        np.testing.assert_array_equal(f.trajectory.obs[0], trajectories.obs[k])
        assert f.trajectory.lengths[0] == trajectories.lengths[k]
        assert f.score == pytest.approx(scores[k]) and f.success == task.success(scores[k])
        np.testing.assert_array_equal(f.params, follower.policy_for(task.instructions)[k])
        np.testing.assert_allclose(f.goal, follower.goals_for(task.instructions[k: k + 1]).goals[0])
    enum = follow_target(follower, task, 2, search="enumerate")
    assert enum.score == pytest.approx(follower.evaluate(task, search="enumerate")[2])


def test_a_target_of_the_task_is_its_instruction(mp):
    task, follower = mp
    for k in (0, 3):
        a, b = follow_target(follower, task, k), follow_target(follower, task, tuple(task.targets[k]))
        assert b.instruction == k and not b.new_target and b.entry == a.entry and b.score == a.score
        np.testing.assert_array_equal(b.trajectory.obs, a.trajectory.obs)


def test_a_new_target_is_followed_by_gsp_in_an_arena_that_holds_it(mp):
    task, follower = mp
    i = _far_goal(task, follower)
    target = follower.buffer.goals[i]  # where a stored policy ends: GSP must pick it, and it reaches the target
    f = follow_target(follower, task, target)
    assert f.new_target and f.entry == i and np.array_equal(f.goal, target)
    assert f.task.n_instructions == task.n_instructions + 1 and f.instruction == task.n_instructions
    np.testing.assert_array_equal(f.task.targets[:-1], task.targets)
    np.testing.assert_array_equal(f.task.targets[-1], target)
    np.testing.assert_array_equal(f.params, follower.buffer.params[i])
    assert f.score <= f.task.cfg.r_touch + 1e-6 and f.success  # ends on touching the target it was sent to
    assert f.score == pytest.approx(np.linalg.norm(f.trajectory.final[0] - target))
    # a point between stored goals: still the nearest entry, rolled out in the new arena
    g = follow_target(follower, task, target + np.array([0.03, -0.02]))
    dist = np.linalg.norm(follower.buffer.goals - (target + [0.03, -0.02]), axis=1)
    assert dist[g.entry] == pytest.approx(dist.min())
    np.testing.assert_array_equal(g.trajectory.obs, g.task.rollout(follower.buffer.params[g.entry][None]).obs)


def test_bad_choices_are_refused_by_name(mp):
    task, follower = mp
    for choice, error in ((5, ValueError), (-1, ValueError), (True, TypeError), ("T1", TypeError),
                          (None, TypeError), ((0.1, 0.2, 0.3), ValueError), ((np.nan, 0.0), ValueError),
                          ((1.5, 0.0), ValueError), ((0.0, -0.8), ValueError)):  # the last one: at the start
        with pytest.raises(error, match="choice"):
            follow_target(follower, task, choice)
    with pytest.raises(TypeError, match="follower"):
        follow_target(InstructionFollower(FAST), task, 0)
    with pytest.raises(TypeError, match="task"):
        follow_target(follower, "masspoint-goal", 0)
    with pytest.raises(ValueError, match="differs"):
        follow_target(follower, goalmap.make_task("masspoint-goal", targets=[[0.5, 0.5], [-0.5, 0.5], [0, 0.4],
                                                                             [0.3, 0.3], [-0.3, 0.3]]), 0)


def test_the_static_figure_draws_every_choice(mp):
    task, follower = mp
    fig = Figure(figsize=(6, 3))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    followed = draw_choices(axes, follower, task, [1, (0.3, -0.3)])
    assert [f.new_target for f in followed] == [False, True]
    for ax, f in zip(axes, followed):
        assert f.meaning in ax.get_title() and f"{f.score:.3f}" in ax.get_title()
        assert any(line.get_gid() == "goal" for line in ax.lines)
        np.testing.assert_allclose(ax.lines[-2].get_xydata(), f.trajectory.obs[0, : f.trajectory.lengths[0] + 1])
    with pytest.raises(ValueError, match="axes"):
        draw_choices(axes[:1], follower, task, [0, 1])


def test_the_panel_follows_the_dropdowns_choice_and_a_new_target(mp):
    task, follower = mp
    p = follow_panel(follower, task, choice=2)
    assert [v for _, v in p.choice.options] == [*range(task.n_instructions), -1]
    assert (p.x.min, p.x.max, p.y.min, p.y.max) == (-1.0, 1.0, -1.0, 1.0)  # the arena's bounds
    assert p.button.description == "Follow" and p.result is None and not p.figure.value
    p.button.click()
    expected = follow_target(follower, task, 2)
    np.testing.assert_array_equal(p.result.trajectory.obs, expected.trajectory.obs)
    assert f"{expected.score:.3f}" in p.status.value and task.meanings[2] in p.status.value
    assert Image.open(io.BytesIO(bytes(p.figure.value))).format == "PNG" and not p.animation.value

    i = _far_goal(task, follower)
    p.x.value, p.y.value = (float(v) for v in follower.buffer.goals[i])
    assert p.choice.value == -1  # moving a slider picks the new target
    p.animate.value = True
    p.button.click()
    assert p.result.new_target and p.result.entry == i
    np.testing.assert_allclose(p.result.goal, [p.x.value, p.y.value])
    gif = Image.open(io.BytesIO(bytes(p.animation.value)))
    assert gif.format == "GIF" and gif.n_frames > 10

    p.x.value, p.y.value = 0.0, -0.8  # the start: refused, and said so in the panel
    p.button.click()
    assert "cannot follow it" in p.status.value and p.result.entry == i
    assert "VBox" in type(p.widget).__name__ and "application/vnd.jupyter.widget-view+json" in p._repr_mimebundle_()


def test_panel_errors(mp, monkeypatch):
    task, follower = mp
    with pytest.raises(ValueError, match="choice"):
        follow_panel(follower, task, choice=5)
    with pytest.raises(ValueError, match="size"):
        follow_panel(follower, task, size=8)
    with pytest.raises(TypeError, match="follower"):
        follow_panel(None, task)
    monkeypatch.setitem(sys.modules, "ipywidgets", None)  # as if it were not installed
    with pytest.raises(ImportError, match=r"pip install -e '\.\[lab\]'"):
        follow_panel(follower, task)


def test_the_panel_is_live_in_jupyter_only():
    assert panel_is_live({"JPY_SESSION_NAME": "notebooks/04_following_instructions.md"})  # JupyterLab
    assert not panel_is_live({})  # the book's build, nbconvert, nbval, a script
    assert not panel_is_live({"JPY_PARENT_PID": "1"})  # any kernel, nbclient's included
    assert panel_is_live({"GOALMAP_PANEL": "1"})
    assert not panel_is_live({"GOALMAP_PANEL": "0", "JPY_SESSION_NAME": "a.ipynb"})
    with pytest.raises(ValueError, match="GOALMAP_PANEL"):
        panel_is_live({"GOALMAP_PANEL": "yes"})
