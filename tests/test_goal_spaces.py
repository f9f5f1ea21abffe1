"""Goal spaces of the follower (task feature, encoder latent, points of the trajectory) and focused GEP."""

from dataclasses import replace

import numpy as np
import pytest

import goalmap
from goalmap.distance import DistanceConfig
from goalmap.encoders import AutoencoderConfig
from goalmap.exploration import GEPConfig, explore
from goalmap.follower import FollowerConfig, InstructionFollower
from goalmap.goal_spaces import point_features
from goalmap.trajectories import Trajectories

FAST = FollowerConfig(distance=DistanceConfig(epochs=4, batches_per_epoch=20, batch_size=256),
                      encoders={"gru-autoencoder": AutoencoderConfig(epochs=3, hidden=16, latent_dim=6)})


@pytest.fixture(scope="module")
def traj():
    task = goalmap.make_task("masspoint-traj")
    return task, explore(task, 4_000, seed=0), task.demonstrate(2, seed=0)


def test_point_features_are_equally_spaced_in_time():
    obs = np.arange(11 * 2, dtype=np.float32).reshape(1, 11, 2)
    f = point_features(Trajectories(obs, np.array([10])), 3)
    assert f.tolist() == [[0, 1, 10, 11, 20, 21]]  # t = 0, 5, 10
    f = point_features(Trajectories(obs, np.array([4])), 3)
    assert f.tolist() == [[0, 1, 4, 5, 8, 9]]  # t = 0, 2, 4: only the steps taken


@pytest.mark.parametrize("space, search", [("latent", "enumerate"), ("latent", "cem"), ("points", "enumerate"),
                                           ("points", "cem")])
def test_every_goal_space_fits_follows_and_round_trips(traj, space, search, tmp_path):
    task, buffer, demos = traj
    follower = InstructionFollower(replace(FAST, goal_space=space, search=search)).fit(task, buffer, demos, seed=0)
    dim = {"latent": 6, "points": 16}[space]
    assert follower.space.goals.shape == (len(buffer), dim) and follower.goal_dim == dim
    sel = follower.select(task.instructions)
    assert sel.goals.shape == (task.n_instructions, dim)
    if search == "enumerate":  # the chosen entry is the argmin of Dist_phi over the buffer's goals
        scores = follower.distance.pairwise(task.instructions, follower.space.goals)
        assert np.array_equal(sel.index, scores.argmin(axis=1))
    scores = follower.evaluate(task)
    assert scores.shape == (task.n_instructions,) and np.isfinite(scores).all()
    follower.save(tmp_path / "f")
    back = InstructionFollower.load(tmp_path / "f")
    assert back.space.name == space and np.array_equal(back.space.goals, follower.space.goals)
    assert np.array_equal(back.policy_for(task.instructions), follower.policy_for(task.instructions))
    other = explore(task, 1_500, seed=1)
    moved = follower.with_buffer(other, task)
    assert moved.space.goals.shape == (len(other), dim)
    assert set(moved.select(task.instructions).index) <= set(range(len(other)))


def test_goal_space_is_checked():
    with pytest.raises(ValueError, match="goal_space"):
        FollowerConfig(goal_space="pixels")
    with pytest.raises(ValueError, match="goal_points"):
        FollowerConfig(goal_points=0)


def test_focused_exploration():
    task = goalmap.make_task("masspoint-traj")
    demos = task.demonstrate(2, seed=0)
    focus = task.goals(demos)
    plain = explore(task, 3_000, seed=0)
    zero = explore(task, 3_000, seed=0, config=GEPConfig(focus_fraction=0.0), focus_goals=focus)
    assert np.array_equal(plain.params, zero.params)  # a fraction of 0 is the paper's GEP, draw for draw
    cfg = GEPConfig(focus_fraction=0.5)
    long, short = (explore(task, b, seed=0, config=cfg, focus_goals=focus) for b in (3_000, 1_500))
    n = min(len(long), len(plain))
    assert not np.array_equal(long.params[:n], plain.params[:n])  # the focused rounds differ
    head = long.head(1_500)
    assert np.array_equal(head.params, short.params)  # still the head of a longer run
    with pytest.raises(ValueError, match="focus_goals"):
        explore(task, 1_000, config=cfg)
    with pytest.raises(ValueError, match="focus_fraction"):
        GEPConfig(focus_fraction=1.5)


@pytest.mark.parametrize("method", ["ours-latent-focus"])
def test_a_trajectory_goals_run_records_the_oracle_below_the_follower(method):
    from goalmap.experiments import execute, plan_runs

    (run,) = plan_runs("trajectory-goals", "quick", tasks=["masspoint-traj"], methods=[method], seeds=[0])
    assert run.settings["exploration"]["focus_fraction"] == 0.2
    assert run.settings["follower"]["goal_space"] == "latent"
    curve = execute(run)
    assert [p["steps"] for p in curve] == [500, 1_000, 2_000]
    for p in curve:  # the oracle is the best entry of the buffer: no choice of entry does better
        assert all(o <= s + 1e-9 for o, s in zip(p["oracle_scores"], p["scores"]))
        assert p["oracle"] <= p["score"] + 1e-9
