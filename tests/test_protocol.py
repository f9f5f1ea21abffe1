"""One follower protocol (goalmap.method.protocol) for ours, PPO and BC: the same calls, the same return types,
capabilities declared."""

from pathlib import Path

import numpy as np
import pytest

import goalmap
from goalmap.baselines.bc import BCConfig, BCFollower
from goalmap.baselines.ppo import PPOFollower
from goalmap.core.trajectories import Trajectories
from goalmap.method.distance import DistanceConfig
from goalmap.method.protocol import LEARNS_FROM, Follower

FAST = goalmap.FollowerConfig(distance=DistanceConfig(epochs=3, batches_per_epoch=10, batch_size=128))


@pytest.fixture(scope="module")
def task():
    return goalmap.make_task("masspoint-goal")


@pytest.fixture(scope="module")
def followers(task):
    demos = task.demonstrate(2, seed=0)
    ours = goalmap.InstructionFollower(FAST).fit(task, goalmap.explore(task, 600, seed=0), demos, seed=0)
    ppo = PPOFollower.fit(task, 256, seed=0)
    bc = BCFollower.fit(task, demos, seed=0, config=BCConfig(epochs=2))
    return {"ours": ours, "ppo": ppo, "bc": bc}


@pytest.mark.parametrize("name", ["ours", "ppo", "bc"])
def test_every_follower_follows_saves_and_loads_alike(name, followers, task, tmp_path):
    f = followers[name]
    assert isinstance(f, Follower)
    assert f.learns_from in LEARNS_FROM and isinstance(f.warm_starts, bool)
    scores, traj = f.follow(task, seed=0)
    assert isinstance(traj, Trajectories) and len(traj) == task.n_instructions
    assert scores.shape == (task.n_instructions,)
    np.testing.assert_array_equal(f.evaluate(task, seed=0), scores)
    path = f.save(tmp_path / name)
    assert isinstance(path, Path) and path == tmp_path / name
    for back in (type(f).load(path), type(f).load(path, task)):
        np.testing.assert_array_equal(back.evaluate(task, seed=0), scores)


@pytest.mark.parametrize("name", ["ours", "ppo", "bc"])
def test_loading_for_a_task_it_does_not_fit_is_refused(name, followers, tmp_path):
    path = followers[name].save(tmp_path / name)
    other = goalmap.make_task("reacher-traj")  # other instructions and other actions
    with pytest.raises(ValueError, match="reacher-traj"):
        type(followers[name]).load(path, other)


def test_capabilities_are_declared():
    assert goalmap.InstructionFollower.learns_from == "observations"  # the paper's method: no reward, no action
    assert (PPOFollower.learns_from, BCFollower.learns_from) == ("rewards", "actions")
    assert goalmap.InstructionFollower.warm_starts and PPOFollower.warm_starts and not BCFollower.warm_starts
