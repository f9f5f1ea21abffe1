"""Key points: the via point of a path, the key-point distance, and a follower that regresses it."""

import numpy as np
import pytest

import goalmap
from goalmap.core.trajectories import Trajectories
from goalmap.method.analysis import buffer_scores, reference_picks
from goalmap.method.distance import DistanceConfig, fit_distance
from goalmap.method.exploration import explore
from goalmap.method.follower import FollowerConfig, InstructionFollower
from goalmap.method.keypoints import KeyPointEncoder, key_points, keypoint_distances


def _path(points, steps=20, horizon=40):
    """A trajectory through ``points`` in straight legs of ``steps`` steps each, padded to ``horizon``."""
    legs = [np.linspace(a, b, steps + 1)[1:] for a, b in zip(points[:-1], points[1:])]
    obs = np.concatenate([[points[0]], *legs])
    length = len(obs) - 1
    padded = np.concatenate([obs, np.repeat(obs[-1:], horizon + 1 - len(obs), axis=0)])
    return padded.astype(np.float32), length


def _trajectories(*paths):
    obs, lengths = zip(*(_path(np.asarray(p, dtype=np.float64)) for p in paths))
    return Trajectories(np.stack(obs), np.array(lengths))


def test_the_via_point_is_the_corner_and_padding_is_never_read():
    tr = _trajectories([(0, 0), (1, 1), (2, 0)], [(0, 0), (-0.5, 0.5), (0, 1)])
    kp = key_points(tr)
    np.testing.assert_allclose(kp, [[1, 1, 2, 0], [-0.5, 0.5, 0, 1]], atol=1e-6)
    # padding repeats the end, which lies on the chord: it cannot become the via point
    assert KeyPointEncoder.fit(tr).encode(tr).shape == (2, 4)


def test_the_key_point_distance_is_the_task_rule_with_the_demonstration_s_points():
    task = goalmap.make_task("masspoint-traj")
    buffer = explore(task, 3_000, seed=0)
    tr = buffer.trajectories()
    demos = task.demonstrate(1, seed=0)
    d = keypoint_distances(demos, tr)
    assert d.shape == (task.n_instructions, len(tr))
    kp = key_points(demos)
    for i in (0, 4):  # the task's metric with the demonstration's key points as (waypoint, target)
        way, tgt = np.tile(kp[i, :2], (len(tr), 1)), np.tile(kp[i, 2:], (len(tr), 1))
        np.testing.assert_allclose(d[i], goalmap.core.metrics.traj_score(tr.obs, tr.lengths, way, tgt))
    # a demonstration is at distance 0 from itself
    np.testing.assert_allclose(np.diag(keypoint_distances(demos, demos)), 0.0, atol=1e-6)


def test_dist_phi_regresses_given_targets_and_refuses_bad_ones():
    rng = np.random.default_rng(0)
    codes, demo_h = np.eye(3), rng.normal(size=(3, 2))
    goals = rng.uniform(-1, 1, size=(200, 2))
    targets = np.abs(goals[None, :, 0] - np.array([-0.5, 0.0, 0.5])[:, None])  # |g_x - centre of instruction k|
    cfg = DistanceConfig(epochs=60, batches_per_epoch=20, batch_size=256, patience=60)
    dist = fit_distance(codes, demo_h, goals, goals, (-np.ones(2), np.ones(2)), config=cfg, targets=targets)
    pred = np.stack([dist(np.repeat(codes[k:k + 1], len(goals), 0), goals) for k in range(3)])
    assert np.abs(pred - targets).mean() < 0.05  # it learnt the given distance, not Eq. (2) on demo_h
    with pytest.raises(ValueError, match="targets"):
        fit_distance(codes, demo_h, goals, goals, (-np.ones(2), np.ones(2)), config=cfg, targets=targets[:, :5])
    with pytest.raises(ValueError, match="targets"):
        fit_distance(codes, demo_h, goals, goals, (-np.ones(2), np.ones(2)), config=cfg, targets=targets * np.nan)


def test_a_key_points_follower_fits_saves_and_reloads(tmp_path):
    task = goalmap.make_task("masspoint-traj")
    buffer = explore(task, 3_000, seed=0)
    demos = task.demonstrate(2, seed=0)
    config = FollowerConfig(encoder="key-points", goal_space="points", search="enumerate",
                            distance=DistanceConfig(batches_per_epoch=20, epochs=5))
    follower = InstructionFollower(config).fit(task, buffer, demos, seed=0)
    assert follower.info["encoder"] == "key-points"
    follower.save(tmp_path / "f")
    loaded = InstructionFollower.load(tmp_path / "f")
    np.testing.assert_array_equal(loaded.policy_for(task.instructions), follower.policy_for(task.instructions))
    # the reference rule with the exact key-point distance, no Dist_phi, picks entries the metric rates well
    picks = reference_picks(follower, task, demos)
    metric = buffer_scores(task, buffer)
    rows = np.arange(task.n_instructions)
    assert metric[rows, picks["key points"]].mean() < metric.mean(axis=1).mean()
