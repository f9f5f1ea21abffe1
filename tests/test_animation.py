"""Animations of the follower: the episode shown is the episode scored, frames move, files are checked."""

import io

import numpy as np
import pytest
from PIL import Image

import goalmap
from goalmap.plots.animation import _replay, animation_bytes, follow_frames, save_animation


@pytest.mark.parametrize("name", ["masspoint-traj", "reacher-goal"])
def test_the_animation_replays_the_scored_episode(name):
    task = goalmap.make_task(name)
    params = task.policy.sample(3, np.random.default_rng(0), -1.0, 1.0)
    _, obs = _replay(task, params)
    batched = task.rollout(params)
    for i in range(3):
        L = batched.lengths[i]
        np.testing.assert_allclose(obs[i, : L + 1], batched.obs[i, : L + 1], atol=1e-5)


@pytest.mark.parametrize("name", ["masspoint-goal", "reacher-traj"])
def test_frames_move_and_are_not_blank(name):
    task = goalmap.make_task(name)
    params = task.policy.sample(2, np.random.default_rng(1), -1.0, 1.0)
    frames = follow_frames(task, params, instructions=[0, 1], size=64, hold=2)
    steps = task.max_steps
    per_step = 4 if task.arena == "reacher" else 1
    assert frames.shape == (steps * per_step + 1 + 2, 64, 2 * 64 + 4, 3) and frames.dtype == np.uint8
    assert not np.array_equal(frames[0], frames[-1])  # something moved
    for f in (frames[0], frames[-1]):
        _, counts = np.unique(f.reshape(-1, 3), axis=0, return_counts=True)
        assert counts.max() / counts.sum() < 0.95  # not one colour
    with pytest.raises(ValueError, match="params"):
        follow_frames(task, params, instructions=[0])


def test_animation_files(tmp_path):
    frames = np.zeros((5, 20, 30, 3), np.uint8)
    for i in range(5):  # a square moving right
        frames[i, 5:10, 4 * i: 4 * i + 5] = (255, 128, 0)
    gif = Image.open(io.BytesIO(animation_bytes(frames, format="gif")))
    assert gif.n_frames == 5 and gif.size == (30, 20)
    path = save_animation(frames, tmp_path / "a.webp")
    assert Image.open(path).n_frames == 5
    with pytest.raises(ValueError, match="path"):
        save_animation(frames, tmp_path / "a.mp4")
    assert not (tmp_path / "a.mp4").exists()


def test_cli_follow_writes_a_video(tmp_path, capsys):
    from goalmap.cli import main

    video = tmp_path / "follow.gif"
    assert main(["follow", "masspoint-goal", "--budget-steps", "1500", "--demos", "1", "--quiet",
                 "--figure", str(tmp_path / "f.png"), "--video", str(video)]) == 0
    assert Image.open(video).n_frames > 10
    assert main(["follow", "masspoint-goal", "--budget-steps", "1500", "--demos", "1", "--quiet",
                 "--video", str(tmp_path / "v.mp4")]) == 2
    assert "--video" in capsys.readouterr().err


def test_path_frames_draw_given_paths_growing_step_by_step():
    from goalmap.plots.animation import path_frames

    task = goalmap.make_task("masspoint-traj")
    demos = task.demonstrate(1, seed=0)
    frames = path_frames(task, demos.obs[:2], demos.instruction_indices[:2], size=64, columns=2, hold=3)
    assert frames.shape == (demos.obs.shape[1] + 3, 64, 2 * 64 + 4, 3) and frames.dtype == np.uint8
    assert not np.array_equal(frames[0], frames[-1]) and np.array_equal(frames[-1], frames[-4])
    with pytest.raises(ValueError, match="one row per instruction"):
        path_frames(task, demos.obs[:2], [0], size=64)
