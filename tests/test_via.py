"""The trajectory tasks' 4-D goal space read from the trajectory: the two-leg rule, hindsight relabelling,
Dist_phi's goals near the demonstrations, and the human-like demonstrators."""

import numpy as np
import pytest

import goalmap
from goalmap.core.trajectories import Trajectories
from goalmap.method.exploration import explore
from goalmap.method.follower import FollowerConfig, InstructionFollower
from goalmap.method.via import (intermediate_points, meeting_goals, meeting_points, near_goals, relabel,
                                relabelled_count, via_goals, waypoint_distances)

VIA = dict(goal_space="via", search="enumerate", relabel=True, near_demos=0.5)


def _path(points, steps_per_leg=10, pad=0):
    legs = [np.linspace(a, b, steps_per_leg, endpoint=False) for a, b in zip(points[:-1], points[1:])]
    obs = np.concatenate(legs + [np.asarray(points[-1:], dtype=np.float64)])
    L = len(obs) - 1
    full = np.concatenate([obs, np.repeat(obs[-1:], pad, axis=0)])
    return full, L


def test_two_leg_rule_finds_the_corner_of_an_l_and_ignores_the_padding():
    a, L = _path([(0.0, 0.0), (1.0, 0.0), (1.0, 2.0)], pad=5)
    b, M = _path([(0.0, 0.0), (-0.5, 0.5), (0.5, 1.0)], steps_per_leg=7, pad=11)
    obs = np.stack([a, b[: len(a)]])
    v, k = intermediate_points(Trajectories(obs, np.array([L, M])))
    np.testing.assert_allclose(v, [(1.0, 0.0), (-0.5, 0.5)], atol=1e-12)
    assert k.tolist() == [10, 7]
    goals = via_goals(Trajectories(obs, np.array([L, M])))
    np.testing.assert_allclose(goals[:, 2:], [(1.0, 2.0), (0.5, 1.0)])


def test_two_leg_rule_on_a_path_too_short_for_a_corner_takes_its_end():
    obs = np.array([[[0.0, 0.0], [1.0, 1.0], [1.0, 1.0]]])
    v, k = intermediate_points(Trajectories(obs, np.array([1])))
    assert k.tolist() == [1] and v.tolist() == [[1.0, 1.0]]


def test_relabel_gives_every_ordered_pair_of_each_path_with_its_entry():
    obs = np.arange(2 * 4 * 2, dtype=np.float64).reshape(2, 4, 2)
    lengths = np.array([3, 1])
    obs[1, 2:] = obs[1, 1]
    goals, entries = relabel(Trajectories(obs, lengths), dtype=np.float64)
    assert len(goals) == relabelled_count(lengths) == 10 + 3
    assert entries.tolist() == [0] * 10 + [1] * 3
    pairs = {tuple(g) for g in goals[:10]}
    expected = {(*obs[0, t], *obs[0, u]) for t in range(4) for u in range(t, 4)}
    assert pairs == expected
    strided, _ = relabel(Trajectories(obs, lengths), stride=2)
    assert len(strided) == relabelled_count(lengths, 2) == 6 + 3  # steps 0, 2, 3 of the first path; 0, 1
    with pytest.raises(ValueError, match="stride"):
        relabel(Trajectories(obs, lengths), stride=0)


def test_near_goals_are_seeded_and_spread_by_sigma():
    rng = np.random.default_rng(0)
    g = near_goals(np.zeros((3, 4)), 20_000, 0.05, rng)
    assert g.shape == (20_000, 4) and abs(g.std() - 0.05) < 0.002
    np.testing.assert_array_equal(near_goals(np.zeros((3, 4)), 5, 0.05, np.random.default_rng(1)),
                                  near_goals(np.zeros((3, 4)), 5, 0.05, np.random.default_rng(1)))


def test_relabel_and_near_demos_need_the_via_space():
    with pytest.raises(ValueError, match="goal_space='via'"):
        FollowerConfig(goal_space="latent", relabel=True)
    with pytest.raises(ValueError, match="near_demos"):
        FollowerConfig(goal_space="via", near_demos=1.0)
    with pytest.raises(TypeError, match="relabel"):
        FollowerConfig(goal_space="via", relabel=1)
    # fields added after results were committed are recorded only when set (run ids stay)
    assert "relabel" not in FollowerConfig().to_dict() and FollowerConfig(**VIA).to_dict()["relabel"] is True
    assert FollowerConfig.from_dict(FollowerConfig(**VIA).to_dict()) == FollowerConfig(**VIA)


@pytest.fixture(scope="module")
def via_follower():
    task = goalmap.make_task("masspoint-traj")
    demos = task.demonstrate(3, seed=0)
    buffer = explore(task, 3_000, seed=0)
    follower = InstructionFollower(FollowerConfig(**VIA, distance_goals=4_000)).fit(task, buffer, demos, seed=0)
    return task, buffer, demos, follower


def test_via_follower_picks_the_entry_whose_path_holds_the_matched_pair(via_follower):
    task, buffer, _, follower = via_follower
    assert follower.encoder.name == "via-point" and follower.space.entries is not None
    assert len(follower.space.goals) == relabelled_count(buffer.lengths)
    sel = follower.select(task.instructions)
    for entry, goal in zip(sel.index, sel.entry_goals):
        path = buffer.obs[entry, : buffer.lengths[entry] + 1]
        t = np.flatnonzero(np.all(np.isclose(path, goal[:2], atol=1e-6), axis=1))
        u = np.flatnonzero(np.all(np.isclose(path, goal[2:], atol=1e-6), axis=1))
        assert len(t) and len(u) and t.min() <= u.max()
    cem = follower.select(task.instructions, search="cem")
    assert np.all(follower.space.entry_of(follower.space.nearest_rows(cem.goals)) == cem.index)


def test_via_follower_is_seeded_and_its_save_load_round_trip_is_exact(via_follower, tmp_path):
    task, buffer, demos, follower = via_follower
    again = InstructionFollower(follower.asked).fit(task, buffer, demos, seed=0)
    for a, b in zip(follower.distance.net.state_dict().values(), again.distance.net.state_dict().values()):
        assert np.array_equal(a.numpy(), b.numpy())
    follower.save(tmp_path / "f")
    loaded = InstructionFollower.load(tmp_path / "f", task)
    assert np.array_equal(loaded.space.goals, follower.space.goals)
    assert np.array_equal(loaded.evaluate(task), follower.evaluate(task))


def test_dist_phi_trained_near_the_demonstrations_has_its_minimum_near_their_goal(via_follower):
    task, buffer, demos, follower = via_follower
    goals = via_goals(demos.trajectories())
    for i in range(task.n_instructions):
        mine = goals[demos.instruction_indices == i]
        g_star = follower.goals_for(task.instructions[i: i + 1]).goals[0]
        assert np.linalg.norm(g_star - mine.mean(axis=0)) < 0.15


def test_minimum_jerk_path_passes_the_via_point_at_rest_at_both_ends():
    from goalmap.envs.human import minimum_jerk_path

    for speed in (1.0, 0.0):
        x = minimum_jerk_path((0, 0), (1, 0), (1, 1), 60, 30, speed)
        np.testing.assert_allclose(x[[0, 1, 2]], 0.0, atol=1e-9)
        np.testing.assert_allclose(x[[-3, -2, -1]], [[1, 1]] * 3, atol=1e-9)
        np.testing.assert_allclose(x[30], (1, 0), atol=1e-9)
    stop = minimum_jerk_path((0, 0), (1, 0), (1, 1), 60, 30, 0.0)
    assert np.linalg.norm(stop[31] - stop[29]) < 1e-9
    with pytest.raises(ValueError, match="via_speed"):
        minimum_jerk_path((0, 0), (1, 0), (1, 1), 60, 30, 1.5)


def _fan(start, waypoint, targets, bow, rng, steps=12):
    """Paths from ``start`` along a bowed first leg (an arc, no corner) to ``waypoint``, then straight to each
    target, a little noise on the first leg: demonstrations of instructions that share their via point."""
    s = np.linspace(0, 1, steps)[:, None]
    chord = np.asarray(waypoint) - np.asarray(start)
    normal = np.array([-chord[1], chord[0]]) / np.linalg.norm(chord)
    first = np.asarray(start) + s * chord + bow * np.sin(np.pi * s) * normal
    out = []
    for t in targets:
        second = np.asarray(waypoint) + s[1:] * (np.asarray(t) - np.asarray(waypoint))
        noisy = first + rng.normal(0, 0.002, first.shape) * np.sin(np.pi * s)
        out.append(np.concatenate([noisy, second]))
    return out


def test_the_meeting_rule_finds_the_via_point_where_the_two_leg_rule_misses_it():
    rng = np.random.default_rng(0)
    ways = [(0.5, 0.0), (-0.5, 0.0)]
    targets = [(0.9, 0.6), (0.5, 0.7), (0.1, 0.6)]
    paths, idx = [], []
    for g, way in enumerate(ways):
        for k, t in enumerate(targets):
            for _ in range(2):  # two demonstrations an instruction
                paths.append(_fan((0.0, -0.6), way, [(t[0] * (1 - 2 * g), t[1])], 0.2, rng)[0])
                idx.append(3 * g + k)
    lonely = _path([(0.0, -0.6), (0.0, 0.3), (0.3, 0.9)], steps_per_leg=11)[0]  # an instruction of its own
    paths.append(lonely)
    idx.append(6)
    obs, lengths, idx = np.stack(paths), np.full(len(paths), len(paths[0]) - 1), np.array(idx)
    tr = Trajectories(obs, lengths)
    v = meeting_points(tr, idx, half_width=1.0)
    way_of = np.array([ways[0]] * 6 + [ways[1]] * 6)
    assert np.linalg.norm(v[:12] - way_of, axis=1).max() < 0.03
    two_leg, _ = intermediate_points(tr)
    assert np.linalg.norm(two_leg[:12] - way_of, axis=1).min() > 0.05  # the bowed leg misleads it
    np.testing.assert_allclose(v[12], (0.0, 0.3), atol=1e-9)  # alone: the two-leg rule's corner
    goals = meeting_goals(tr, idx, half_width=1.0)
    np.testing.assert_allclose(goals[:, :2], v)
    np.testing.assert_allclose(goals[:, 2:], obs[np.arange(len(obs)), lengths])
    assert np.array_equal(meeting_points(tr, idx, half_width=1.0), v)  # deterministic
    with pytest.raises(ValueError, match="instruction_indices"):
        meeting_points(tr, idx[:-1], half_width=1.0)


def test_via_rule_is_checked_and_kept_by_a_save(tmp_path):
    with pytest.raises(ValueError, match="via_rule"):
        FollowerConfig(via_rule="corner")
    with pytest.raises(ValueError, match="via_rule"):
        FollowerConfig(goal_space="latent", via_rule="meet")
    config = FollowerConfig(**VIA, via_rule="meet")
    assert FollowerConfig.from_dict(config.to_dict()) == config
    assert "via_rule" not in FollowerConfig(**VIA).to_dict()  # the default: run ids of earlier runs unchanged


def _followed_share(task, demos):
    ok = task.success(task.score(demos.trajectories(), demos.instruction_indices))
    return np.array([ok[demos.instruction_indices == i].mean() for i in range(task.n_instructions)])


def test_masspoint_human_demonstrator_follows_every_instruction_and_varies():
    task = goalmap.make_task("masspoint-traj", demonstrator="masspoint-human")
    demos = task.demonstrate(20, seed=0)
    assert _followed_share(task, demos).min() >= 0.95
    # the two-leg rule finds the waypoint on most of them
    v, _ = intermediate_points(demos)
    way, _ = task.instruction_points(demos.instruction_indices)
    assert np.median(np.linalg.norm(v - way, axis=1)) < 0.06
    a, b = demos.obs[0, : demos.lengths[0] + 1], demos.obs[1, : demos.lengths[1] + 1]
    assert len(a) != len(b) or not np.allclose(a, b, atol=1e-3)  # two demonstrations of one instruction differ
    again = task.demonstrate(20, seed=0)
    assert np.array_equal(again.obs, demos.obs) and np.array_equal(again.actions, demos.actions)


@pytest.mark.slow
def test_reacher_human_demonstrator_follows_every_instruction():
    task = goalmap.make_task("reacher-traj", demonstrator="reacher-human")
    demos = task.demonstrate(1, seed=0)  # about 3 s a try
    assert _followed_share(task, demos).min() >= 0.95
    assert demos.tries is not None and demos.tries.min() >= 1
    # the two-leg rule misses the waypoint on the arm's curved paths; the meeting rule finds it
    far = {rule: float(np.median(d)) for rule, d in waypoint_distances(task, demos).items()}
    assert far["meet"] < 0.02 < far["two-leg"], far
