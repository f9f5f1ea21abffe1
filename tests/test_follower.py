"""The instruction follower end to end: thresholds, no demo actions, any codes, errors, files, determinism."""

import copy
import dataclasses
import json
import os

import numpy as np
import pytest
import torch

import goalmap
from goalmap.method.analysis import buffer_scores, embedding_distances
from goalmap.method.autoencoder import AutoencoderConfig
from goalmap.method.buffer import Buffer
from goalmap.method.distance import DistanceConfig
from goalmap.method.exploration import explore
from goalmap.method.follower import FollowerConfig, InstructionFollower
from goalmap.tasks import Demos

#: A lighter Dist_phi training for the quick tests (the thresholds use the defaults).
FAST = FollowerConfig(distance=DistanceConfig(batches_per_epoch=40, batch_size=256),
                      encoders={"gru-autoencoder": AutoencoderConfig(latent_dim=4, hidden=16, epochs=4, patience=4)})


@pytest.fixture(scope="module")
def mp():
    """MassPoint goal task, 10,000 GEP steps, 5 demos per instruction, fitted (seed 0)."""
    task = goalmap.make_task("masspoint-goal")
    buffer = explore(task, 10_000, seed=0)
    demos = task.demonstrate(5, seed=0)
    follower = InstructionFollower(FAST).fit(task, buffer, demos, seed=0)
    return task, buffer, demos, follower


@pytest.fixture(scope="module")
def mp_traj():
    """A small trajectory-task follower (tiny autoencoder): for files, determinism and shapes only."""
    task = goalmap.make_task("masspoint-traj")
    buffer = explore(task, 3_000, seed=0)
    demos = task.demonstrate(2, seed=0)
    return task, buffer, demos, InstructionFollower(FAST).fit(task, buffer, demos, seed=0)


def _fit_and_score(name, budget, seed, *, targets=None, instruction_set="onehot", n_demos=5, config=None):
    task = goalmap.make_task(name, targets=targets, instruction_set=instruction_set, seed=seed)
    buffer = explore(task, budget, seed=seed)
    demos = task.demonstrate(n_demos, seed=seed)
    follower = InstructionFollower(config).fit(task, buffer, demos, seed=seed)
    return task, follower, follower.evaluate(task)


# -- thresholds ---------------------------------------------------------------------------
def test_masspoint_goal_follows_every_instruction(mp):
    task, buffer, _, follower = mp
    assert buffer.steps <= 10_000
    scores = follower.evaluate(task)
    assert scores.shape == (5,)
    assert scores.mean() <= task.success_threshold
    assert scores.mean() <= follower.evaluate(task, search="enumerate").mean() + 0.05


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_masspoint_goal_threshold(seed):
    task, _, scores = _fit_and_score("masspoint-goal", 10_000, seed)
    assert scores.mean() <= 0.1  # measured: 0.023, 0.023, 0.024


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reacher_goal_threshold(seed):
    task, _, scores = _fit_and_score("reacher-goal", 20_000, seed)
    assert scores.mean() <= 0.02  # measured: 0.010, 0.011, 0.011


@pytest.mark.slow
def test_masspoint_traj_beats_the_buffer_at_random():
    """Trajectory task at 50k steps: no threshold is claimed, but the follower must choose far better
    than a buffer entry drawn at random (the measured scores are in chapter 4)."""
    task, follower, scores = _fit_and_score("masspoint-traj", 50_000, 0)
    tr = follower.buffer.trajectories()
    chance = np.mean([np.median(task.score(tr, np.full(len(tr), k))) for k in range(task.n_instructions)])
    assert scores.mean() < 0.5 * chance


def test_other_target_layout():
    targets = [(-0.6, 0.6), (0.6, 0.6), (0.0, 0.85), (-0.75, -0.3), (0.75, -0.3)]
    task, follower, scores = _fit_and_score("masspoint-goal", 10_000, 0, targets=targets, config=FAST)
    np.testing.assert_allclose(task.targets, targets)
    assert scores.mean() <= task.success_threshold


def test_other_instruction_set_same_follower_api(mp):
    """Codes are just vectors: 8-D random binary codes in a shuffled assignment train and follow the same way."""
    task, buffer, _, _ = mp
    other = task.with_instructions("random-binary", seed=3)
    assert other.code_dim == 8
    demos = other.demonstrate(5, seed=1)
    follower = InstructionFollower(FAST).fit(other, buffer, demos, seed=0)
    assert follower.code_dim == 8
    assert follower.evaluate(other).mean() <= other.success_threshold
    # adapting a fitted follower to the new set retrains Dist_phi only, on the same buffer
    _, _, _, fitted = mp
    adapted = InstructionFollower(FAST).fit(task, buffer, task.demonstrate(2, seed=0), seed=0)
    adapted.fit_distance(other, demos, seed=0)
    assert adapted.buffer is buffer and adapted.code_dim == 8
    assert adapted.evaluate(other).mean() <= other.success_threshold
    with pytest.raises(ValueError, match="8-D"):
        adapted.evaluate(task)
    assert fitted.code_dim == 5


def test_new_action_space_keeps_the_instruction_goal_mapping(mp):
    task, _, _, follower = mp
    alt = task.with_action_space("alt")
    new = follower.with_buffer(explore(alt, 10_000, seed=0), alt)
    assert new.distance is follower.distance and new.buffer is not follower.buffer
    assert new.evaluate(alt).mean() <= alt.success_threshold
    with pytest.raises(ValueError, match="parameters"):
        new.evaluate(task)


# -- demonstrations: observations only --------------------------------------------------------
class _NoActions:
    """Demos whose ``actions`` cannot be read."""

    def __init__(self, demos):
        self.obs, self.lengths, self.instruction_indices = demos.obs, demos.lengths, demos.instruction_indices

    @property
    def actions(self):
        raise AssertionError("the follower read the demonstrators' actions")


def test_never_reads_demo_actions(mp):
    task, buffer, demos, follower = mp
    nan_demos = Demos(demos.obs, demos.lengths, demos.instruction_indices, np.full_like(demos.actions, np.nan))
    a = InstructionFollower(FAST).fit(task, buffer, nan_demos, seed=0)
    b = InstructionFollower(FAST).fit(task, buffer, _NoActions(demos), seed=0)
    expected = follower.policy_for(task.instructions)
    np.testing.assert_array_equal(a.policy_for(task.instructions), expected)
    np.testing.assert_array_equal(b.policy_for(task.instructions), expected)


# -- codes and searches -----------------------------------------------------------------------
def test_policy_for_shapes_and_searches(mp):
    task, buffer, _, follower = mp
    for search in ("cem", "enumerate"):
        params = follower.policy_for(task.instructions, search=search)
        assert params.shape == (5, task.param_dim)
        # every policy is one of the buffer's
        assert all(np.any(np.all(buffer.params == p, axis=1)) for p in params)
    one = follower.policy_for(task.instructions[2])
    assert one.shape == (1, task.param_dim)
    sel = follower.select(task.instructions, search="enumerate")
    np.testing.assert_array_equal(sel.goals, buffer.goals[sel.index])
    # enumeration returns the buffer goal of least Dist_phi, with the index or scoring every goal
    all_d = follower.distance.pairwise(task.instructions, buffer.goals)
    np.testing.assert_array_equal(sel.index, all_d.argmin(axis=1))
    brute = copy.copy(follower)
    brute.config = dataclasses.replace(follower.config, enumerate_index=False)
    codes = np.concatenate([task.instructions, np.random.default_rng(0).normal(size=(30, 5))])
    np.testing.assert_array_equal(brute.select(codes, search="enumerate").index,
                                  follower.select(codes, search="enumerate").index)


def test_a_codes_policy_does_not_depend_on_its_batch(mp):
    task, _, _, follower = mp
    codes = task.instructions
    batch = follower.policy_for(np.concatenate([codes, codes[::-1], codes[:2]]))
    alone = np.concatenate([follower.policy_for(c) for c in codes])
    np.testing.assert_array_equal(batch[:5], alone)
    np.testing.assert_array_equal(batch[5:10], alone[::-1])
    big = follower.policy_for(np.repeat(codes, 200, axis=0))
    np.testing.assert_array_equal(big[::200], alone)


def test_bad_codes(mp):
    task, _, _, follower = mp
    with pytest.raises(ValueError, match=r"codes must have shape \(m, 5\)"):
        follower.policy_for(np.ones((2, 7)))
    with pytest.raises(ValueError, match="finite"):
        follower.policy_for(np.full((1, 5), np.nan))
    with pytest.raises(TypeError, match="codes"):
        follower.policy_for("reach target 1")
    with pytest.raises(ValueError, match="search"):
        follower.policy_for(task.instructions, search="random")


def test_bad_fit_input(mp):
    task, buffer, demos, _ = mp
    empty = Buffer(task.name, np.zeros((0, 2)), np.zeros((0, task.param_dim)),
                   np.zeros((0, task.max_steps + 1, 2), np.float32), np.zeros(0, np.int64), 0)
    with pytest.raises(ValueError, match="empty"):
        InstructionFollower(FAST).fit(task, empty, demos)
    few = demos.subset(np.flatnonzero(demos.instruction_indices != 3))
    with pytest.raises(ValueError, match=r"too few demos: instructions \[3\]"):
        InstructionFollower(FAST).fit(task, buffer, few)
    with pytest.raises(ValueError, match="goals"):
        InstructionFollower(FAST).fit(goalmap.make_task("masspoint-traj"), buffer, demos)
    with pytest.raises(TypeError, match="buffer"):
        InstructionFollower(FAST).fit(task, buffer.goals, demos)
    with pytest.raises(TypeError, match="demos"):
        InstructionFollower(FAST).fit(task, buffer, demos.obs)
    with pytest.raises(RuntimeError, match="not fitted"):
        InstructionFollower().policy_for(task.instructions)
    with pytest.raises(ValueError, match="search"):
        FollowerConfig(search="grid")
    with pytest.raises(TypeError, match="seed"):
        InstructionFollower(FAST).fit(task, buffer, demos, seed=0.5)


# -- determinism and files --------------------------------------------------------------------
def test_seeded_determinism(mp):
    task, buffer, demos, follower = mp
    again = InstructionFollower(FAST).fit(task, buffer, demos, seed=0)
    other = InstructionFollower(FAST).fit(task, buffer, demos, seed=1)
    for k, v in follower.distance.net.state_dict().items():
        assert torch.equal(v, again.distance.net.state_dict()[k])
    assert not torch.equal(follower.distance.net.hidden.weight, other.distance.net.hidden.weight)
    np.testing.assert_array_equal(again.policy_for(task.instructions), follower.policy_for(task.instructions))
    np.testing.assert_array_equal(again.evaluate(task), follower.evaluate(task))
    np.testing.assert_array_equal(follower.goals_for(task.instructions, seed=4).goals,
                                  follower.goals_for(task.instructions, seed=4).goals)


def _assert_same(a, b, task):
    for search in ("cem", "enumerate"):
        np.testing.assert_array_equal(a.policy_for(task.instructions, search=search),
                                      b.policy_for(task.instructions, search=search))
    np.testing.assert_array_equal(a.goals_for(task.instructions).goals, b.goals_for(task.instructions).goals)
    for k, v in a.distance.net.state_dict().items():
        assert torch.equal(v, b.distance.net.state_dict()[k])
    assert a.distance.curve == b.distance.curve and a.distance.scale == b.distance.scale
    assert a.config == b.config and a.info == b.info
    np.testing.assert_array_equal(a.buffer.params, b.buffer.params)
    np.testing.assert_array_equal(a.evaluate(task), b.evaluate(task))


def test_save_load_round_trip_goal_task(mp, tmp_path):
    task, _, _, follower = mp
    follower.save(tmp_path / "f")
    assert sorted(os.listdir(tmp_path / "f")) == ["buffer.npz", "distance.pt", "follower.json"]
    _assert_same(follower, InstructionFollower.load(tmp_path / "f"), task)


def test_save_load_round_trip_traj_task(mp_traj, tmp_path):
    task, _, demos, follower = mp_traj
    follower.save(tmp_path / "f")
    loaded = InstructionFollower.load(tmp_path / "f")
    _assert_same(follower, loaded, task)
    for k, v in follower.encoder.model.state_dict().items():
        assert torch.equal(v, loaded.encoder.model.state_dict()[k])
    np.testing.assert_array_equal(loaded.encoder.encode(demos), follower.encoder.encode(demos))
    assert loaded.encoder.loss_curve == follower.encoder.loss_curve


def test_trajectory_task_follower_shapes(mp_traj):
    task, buffer, demos, follower = mp_traj
    assert follower.goal_dim == 4 and follower.code_dim == 7
    assert follower.encoder.latent_dim == FAST.encoder_config("gru-autoencoder").latent_dim
    sel = follower.select(task.instructions)
    assert sel.goals.shape == (10, 4) and sel.params.shape == (10, task.param_dim)
    lo, hi = task.goal_bounds
    assert np.all(sel.goals >= lo) and np.all(sel.goals <= hi)
    d = embedding_distances(follower, task, demos)
    assert d.shape == (10, len(buffer)) and np.all(d >= 0)
    s = buffer_scores(task, buffer)
    assert s.shape == (10, len(buffer))
    np.testing.assert_array_equal(s[3], task.score(buffer.trajectories(), np.full(len(buffer), 3)))


def test_load_errors(mp, tmp_path):
    _, _, _, follower = mp
    with pytest.raises(FileNotFoundError):
        InstructionFollower.load(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="follower.json"):
        InstructionFollower.load(tmp_path / "empty")
    path = follower.save(tmp_path / "f")
    meta = (path / "follower.json").read_text()
    (path / "follower.json").write_text(meta[: len(meta) // 2])
    with pytest.raises(ValueError, match="truncated"):
        InstructionFollower.load(path)
    header = json.loads(meta)
    (path / "follower.json").write_text(json.dumps({**header, "version": 99}))
    with pytest.raises(ValueError, match="version"):
        InstructionFollower.load(path)
    (path / "follower.json").write_text(meta)
    data = (path / "distance.pt").read_bytes()
    (path / "distance.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated or corrupted"):
        InstructionFollower.load(path)
    (path / "distance.pt").write_bytes(data)
    (path / "buffer.npz").unlink()
    with pytest.raises(FileNotFoundError):
        InstructionFollower.load(path)
    follower.save(path)
    header["distance"]["code_dim"] = 6
    (path / "follower.json").write_text(json.dumps(header))
    with pytest.raises(ValueError, match="inconsistent"):
        InstructionFollower.load(path)


# -- the command line ---------------------------------------------------------------------
def test_cli_follow(tmp_path, capsys):
    from goalmap.cli import main

    out = tmp_path / "run"
    status = main(["follow", "masspoint-goal", "--budget-steps", "3000", "--demos", "2", "--seed", "1",
                   "--save", str(out), "--quiet"])
    assert status == 0
    text = capsys.readouterr().out
    assert "instruction" in text and "reach target 4" in text and "mean score" in text
    assert (out / "follow.png").stat().st_size > 0
    result = json.loads((out / "scores.json").read_text())
    loaded = InstructionFollower.load(out)
    np.testing.assert_allclose(loaded.evaluate(goalmap.make_task("masspoint-goal")), result["scores"])


def test_cli_errors(capsys):
    from goalmap.cli import main

    with pytest.raises(SystemExit):
        main(["follow", "masspoint-goal", "--budget-steps", "0", "--demos", "2"])
    with pytest.raises(SystemExit):
        main(["follow", "nowhere-task", "--budget-steps", "10", "--demos", "2"])
    assert main(["follow", "masspoint-goal", "--budget-steps", "500", "--demos", "1", "--quiet",
                 "--targets", "[[0, -0.8]]"]) == 2
    assert "targets" in capsys.readouterr().err


def test_follower_figures(mp, mp_traj):
    from matplotlib.figure import Figure

    from goalmap import plots

    task, _, demos, follower = mp
    scores, trajectories = follower.follow(task)
    fig = Figure()
    panels = plots.draw_followed(fig.subplots(1, 5), task, trajectories, scores, demos=demos)
    assert len(panels) == 5 and f"{scores[0]:.3f}" in panels[0].get_title()
    res = follower.goals_for(task.instructions, record=True)
    xs, ys, grid = plots.goal_grid(task, 21)
    background = (xs, ys, follower.distance.pairwise(task.instructions[:1], grid)[0])
    used = plots.draw_cem_iterations(Figure().subplots(1, 3), task, res, row=0, background=background)
    assert len(used) == min(3, res.iterations)
    ttask, _, tdemos, tfollower = mp_traj
    with pytest.raises(ValueError, match="o_mid"):
        plots.goal_grid(ttask, 11)
    _, _, tgrid = plots.goal_grid(ttask, 11, o_mid=ttask.waypoints[0])
    assert tgrid.shape == (121, 4)
    sub = tdemos.trajectories().subset(np.arange(3))
    plots.draw_reconstructions(Figure().subplots(), ttask, sub, tfollower.encoder.reconstruct(sub))
    plots.draw_training_curves(Figure().subplots(), tfollower.encoder.loss_curve)
    plots.draw_score_bars(Figure().subplots(), task, {"cem": scores, "enumerate": scores})


def _weights(f):
    return [t.clone() for t in f.distance.net.state_dict().values()] + \
        [t.clone() for t in f.encoder.model.state_dict().values()]


def test_a_warm_start_sees_only_the_prefix_it_was_fitted_on():
    """Warm-started fits along a budget grid depend only on each budget's prefix: the chain fitted on the
    heads of a long exploration equals the chain fitted on a short exploration (no data leaks backwards)."""
    task = goalmap.make_task("masspoint-traj")
    demos = task.demonstrate(2, seed=0)
    long, short = explore(task, 3_000, seed=0), explore(task, 2_000, seed=0)

    def chain(buffer, budgets):
        prev = None
        for b in budgets:
            prev = InstructionFollower(FAST).fit(task, buffer.head(b), demos, seed=0, warm_start=prev)
        return prev

    a, b = chain(long, (1_000, 2_000)), chain(short, (1_000, 2_000))
    assert all(torch.equal(x, y) for x, y in zip(_weights(a), _weights(b)))
    assert np.array_equal(a.evaluate(task), b.evaluate(task))
    cold = InstructionFollower(FAST).fit(task, long.head(2_000), demos, seed=0)
    assert not all(torch.equal(x, y) for x, y in zip(_weights(a), _weights(cold)))  # the start did change it
    # a follower fitted on more than this buffer, or on another exploration, is refused
    bigger = InstructionFollower(FAST).fit(task, long, demos, seed=0)
    with pytest.raises(ValueError, match="prefix"):
        InstructionFollower(FAST).fit(task, long.head(2_000), demos, seed=0, warm_start=bigger)
    other = InstructionFollower(FAST).fit(task, explore(task, 1_000, seed=1), demos, seed=0)
    with pytest.raises(ValueError, match="prefix"):
        InstructionFollower(FAST).fit(task, long, demos, seed=0, warm_start=other)
    with pytest.raises(ValueError, match="FollowerConfig"):
        InstructionFollower().fit(task, long, demos, seed=0, warm_start=a)
    with pytest.raises(TypeError, match="warm_start"):
        InstructionFollower(FAST).fit(task, long, demos, seed=0, warm_start="previous")
