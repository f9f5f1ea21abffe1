"""Goal spaces of the follower (task feature, encoder latent, points of the trajectory) and focused GEP."""

from dataclasses import replace

import numpy as np
import pytest

import goalmap
from goalmap.core.trajectories import Trajectories
from goalmap.method.autoencoder import AutoencoderConfig
from goalmap.method.distance import DistanceConfig
from goalmap.method.exploration import GEPConfig, explore
from goalmap.method.follower import FollowerConfig, InstructionFollower
from goalmap.method.goal_spaces import point_features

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
    assert point_features(Trajectories(obs[:0], np.array([], np.int64)), 3).shape == (0, 6)


def test_exploration_with_shape_targets_ends_on_a_round_where_nothing_fits():
    # The last round's first candidate can overrun the budget: nothing of that round is stored,
    # and the empty round's point features must still be a (0, 2k) block.
    task = goalmap.make_task("masspoint-traj")
    demos = task.demonstrate(2, seed=0)
    from goalmap.method.exploration import explore_for
    buffer = explore_for(task, 1_294, demos, seed=1)  # a budget whose last round stores nothing
    assert 0 < buffer.steps <= 1_294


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


def test_focus_by_shape_brings_the_buffer_nearer_the_demonstrations():
    from goalmap.method.goal_spaces import point_features

    task = goalmap.make_task("reacher-traj")
    demos = task.demonstrate(2, seed=0)
    shapes = point_features(demos.trajectories(), 8)
    cfg = GEPConfig(focus_fraction=0.5, focus_points=8)
    plain = explore(task, 6_000, seed=0)
    focused, short = (explore(task, b, seed=0, config=cfg, focus_goals=shapes) for b in (6_000, 3_000))

    def gap(buffer):  # mean over demonstrations of the distance to the most alike stored trajectory
        f = point_features(buffer.trajectories(), 8)
        return np.mean([np.linalg.norm(f - s, axis=1).min() for s in shapes])

    assert gap(focused) < 0.9 * gap(plain)  # measured: 0.089 against 0.106
    assert np.array_equal(focused.head(3_000).params, short.params)  # still the head of a longer run
    with pytest.raises(ValueError, match=r"focus_goals must have shape \(m, 16\)"):
        explore(task, 1_000, config=cfg, focus_goals=task.goals(demos))
    with pytest.raises(ValueError, match="focus_points"):
        GEPConfig(focus_points=-1)


def test_focus_noise_sets_the_focused_candidates_sigma_only():
    from goalmap.method.goal_spaces import point_features

    task = goalmap.make_task("reacher-traj")
    demos = task.demonstrate(2, seed=0)
    shapes = point_features(demos.trajectories(), 8)
    base = GEPConfig(focus_fraction=0.5, focus_points=8)

    def run(**fields):
        return explore(task, 3_000, seed=0, config=replace(base, **fields), focus_goals=shapes)

    default = run()
    assert np.array_equal(run(focus_noise=base.noise).params, default.params)  # the same sigma: draw for draw
    frozen = run(focus_noise=0.0)  # a focused candidate is then a copy of the controller it perturbs
    boot, B = base.n_bootstrap, base.batch_size
    n_focus = int(round(base.focus_fraction * B))
    for start in range(boot, len(frozen.params), B):
        before, batch = frozen.params[:start], frozen.params[start: start + B]
        copied = [(before == row).all(axis=1).any() for row in batch]
        assert all(copied[:n_focus]) and not any(copied[n_focus:])  # only the focused rows are copies
    assert "focus_noise" not in base.to_dict()  # runs without it keep their ids
    assert replace(base, focus_noise=0.03).to_dict()["focus_noise"] == 0.03
    with pytest.raises(ValueError, match="focus_noise"):
        GEPConfig(focus_noise=-0.1)
    with pytest.raises(TypeError, match="focus_noise"):
        GEPConfig(focus_noise="small")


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


def test_other_layout_runs_e1s_ours_on_the_other_layout_with_the_oracle():
    from goalmap.envs.layouts import OTHER_LAYOUTS
    from goalmap.experiments import execute, get_experiment, plan_runs
    from goalmap.experiments.catalog.other_layout import other_task

    exp = get_experiment("other-layout")
    assert exp.label == "T2" and exp.paper == "ours" and not exp.in_report
    (run,) = plan_runs("other-layout", "quick", tasks=["masspoint-traj"], seeds=[0])
    (e1,) = plan_runs("data-efficiency", "quick", tasks=["masspoint-traj"], methods=["ours"], seeds=[0])
    assert run.settings["task"]["targets"] == OTHER_LAYOUTS["masspoint"]["targets"].tolist()
    assert run.settings["task"] != e1.settings["task"]
    assert {k: v for k, v in run.settings.items() if k != "task"} == \
        {k: v for k, v in e1.settings.items() if k != "task"}  # E1's ours in every other setting
    curve = execute(run)
    assert [p["steps"] for p in curve] == [500, 1_000, 2_000]
    for p in curve:
        assert p["oracle"] <= p["score"] + 1e-9
    with pytest.raises(ValueError, match="task_name"):
        other_task("masspoint-goal")
    task = other_task("reacher-traj")
    assert np.allclose(task.targets, OTHER_LAYOUTS["reacher"]["targets"])


def test_nearest_in_shape_picks_the_entry_most_like_the_demonstrations(traj):
    from goalmap.method.analysis import nearest_in_shape

    task, buffer, demos = traj
    picks = nearest_in_shape(task, buffer, demos)
    assert picks.shape == (task.n_instructions,)
    fb = point_features(buffer.trajectories(), 16)
    fd = point_features(demos.trajectories(), 16)
    for k, pick in enumerate(picks):  # no other entry is nearer the demonstrations' mean summary
        d = np.linalg.norm(fb - fd[demos.instruction_indices == k].mean(axis=0), axis=1)
        assert d[pick] == d.min()
    # a buffer holding the demonstrations themselves picks, for each instruction, one of its own demonstrations
    from goalmap.method.buffer import Buffer

    own = Buffer(task.name, task.goals(demos), np.zeros((len(demos), task.param_dim)), demos.obs, demos.lengths,
                 int(demos.lengths.sum()))
    picks = nearest_in_shape(task, own, demos)
    assert np.array_equal(demos.instruction_indices[picks], np.arange(task.n_instructions))


def _t1_record(task, method, seed, scores, oracle):
    points = [{"steps": b, "score": s, "success": float(s <= 0.1), "scores": [s] * 10, "oracle": o,
               "oracle_success": float(o <= 0.1), "oracle_scores": [o] * 10}
              for b, s, o in zip((10_000, 100_000, 200_000), scores, oracle)]
    return {"task": task, "method": method, "seed": seed, "curve": points}


def test_variant_table_means_intervals_and_the_oracle_once_per_buffer():
    from scipy import stats

    from goalmap.experiments.catalog.trajectory_goals import variant_markdown, variant_table

    recs = [_t1_record("masspoint-traj", "ours", s, (0.3, 0.2 + 0.01 * s, 0.2), (0.1, 0.05, 0.04)) for s in range(3)]
    recs += [_t1_record("masspoint-traj", "ours-latent", s, (0.2, 0.08, 0.07), (0.1, 0.05, 0.04)) for s in range(3)]
    recs += [_t1_record("masspoint-traj", "ours-latent-focus", 0, (0.2, 0.09, 0.05), (0.09, 0.01, 0.01))]
    rows = {r["method"]: r for r in variant_table(recs)}
    assert set(rows) == {"ours", "ours-latent", "ours-latent-focus", "oracle"}
    assert rows["ours"]["score"][100_000] == pytest.approx(0.21)
    half = stats.t.ppf(0.975, 2) * np.std([0.2, 0.21, 0.22], ddof=1) / np.sqrt(3)
    assert rows["ours"]["interval"][100_000] == pytest.approx((0.21 - half, 0.21 + half))
    assert rows["ours-latent"]["successes"][100_000] == 10.0 and rows["ours"]["successes"][100_000] == 0.0
    # the oracle of the uniform GEP's buffers: one per seed, not one per variant; the focused buffer's is apart
    assert rows["oracle"]["n"] == 3 and rows["oracle"]["score"][100_000] == pytest.approx(0.05)
    assert rows["ours-latent-focus"]["interval"][100_000] is None
    assert f"0.210 ± {half:.3f}, 0.0 ok" in variant_markdown(recs)


def test_pick_default_applies_the_rule_written_before_the_runs():
    from goalmap.experiments.catalog.trajectory_goals import pick_default

    def recs(method, at100, at200, spread=0.0):
        return [_t1_record(t, method, s, (0.3, at100 + spread * (s - 1), at200), (0.1, 0.05, 0.04))
                for t in ("masspoint-traj", "reacher-traj") for s in range(3)]

    base = recs("ours", 0.10, 0.20, 0.01) + recs("ours-points", 0.080, 0.080) + recs("ours-latent-focus", 0.077, 0.07)
    picked = pick_default(base)
    assert picked["out"] == ["ours"]  # worse at 200k than at 100k by more than its interval
    assert picked["tied"] == ["ours-points", "ours-latent-focus"] and picked["default"] == "ours-points"  # the cheaper
    picked = pick_default(base + recs("ours-latent", 0.05, 0.05))
    assert picked["default"] == "ours-latent" and picked["tied"] == ["ours-latent"]
    with pytest.raises(ValueError, match="no variant"):
        pick_default(recs("ours", 0.1, 0.3))


def test_layout_table_sets_the_other_layout_beside_t1s_pick_each_with_its_own_oracle(tmp_path):
    from goalmap import plots
    from goalmap.experiments import thresholds
    from goalmap.experiments.catalog import other_layout
    from goalmap.experiments.catalog.other_layout import layout_markdown, layout_table

    t1 = [_t1_record(t, "ours-latent", s, (0.2, 0.08, 0.07), (0.1, 0.05, 0.04))
          for t in ("masspoint-traj", "reacher-traj") for s in range(3)]
    t1 += [_t1_record(t, "ours", s, (0.3, 0.2, 0.2), (0.1, 0.05, 0.04)) for t in ("masspoint-traj", "reacher-traj")
           for s in range(3)]
    t2 = [dict(_t1_record("masspoint-traj", "ours", s, (0.25, 0.09 + 0.01 * s, 0.08), (0.12, 0.03, 0.02)),
               experiment="other-layout") for s in range(3)]
    rows = {(r["layout"], r["method"]): r for r in layout_table(t2, t1)}
    assert set(rows) == {("default", "ours"), ("default", "oracle"), ("other", "ours"), ("other", "oracle")}
    assert rows[("default", "ours")]["score"][100_000] == pytest.approx(0.08)  # T1's pick, not its "ours"
    assert rows[("other", "ours")]["score"][100_000] == pytest.approx(0.10)
    assert rows[("other", "oracle")]["score"][100_000] == pytest.approx(0.03)  # T2's own buffers' oracle
    assert rows[("other", "oracle")]["interval"][100_000] == pytest.approx((0.03, 0.03))
    assert rows[("other", "ours")]["successes"][100_000] == pytest.approx(20 / 3)  # 0.09 and 0.10 within 0.1
    assert all(r["task"] == "masspoint-traj" for r in rows.values())  # the tasks T2 ran
    assert "| `masspoint-traj` | other, oracle | 0.120 ± " in layout_markdown(t2, t1)
    numbers = other_layout.page_numbers(t2, t1)
    assert numbers["t2-masspoint-traj-other-ours-100k"] == "0.100"
    assert numbers["t2-masspoint-traj-default-oracle-ok-100k"] == "10.0"
    assert numbers["t2-reacher-traj-other-ours-100k"] == "n/a"  # a task without T2 runs
    import re

    from goalmap.experiments import PROJECT_ROOT

    cited = set(re.findall(r"\{glue:text\}`(t2-[^`]+)`",
                           (PROJECT_ROOT / "notebooks" / "04_following_instructions.md").read_text()))
    assert cited and cited <= set(numbers)  # chapter 4 cites only what page_numbers glues
    fig = plots.figure_other_layout(t2, [r for r in t1 if r["method"] == "ours-latent"], thresholds(),
                                    save_to=tmp_path / "t2")
    gids = {line.get_gid() for ax in fig.axes for line in ax.get_lines()}
    assert {"curve-ours", "oracle", "default-layout", "threshold"} <= gids
    assert (tmp_path / "t2.png").stat().st_size > 0


def test_goal_spaces_are_records_and_a_new_one_is_registered():
    from goalmap.method.goal_spaces import (
        GOAL_SPACES,
        GoalSpace,
        GoalSpaceKind,
        get_goal_space,
        register_goal_space,
        unregister_goal_space,
    )

    assert GOAL_SPACES == ("task", "latent", "points", "via") and get_goal_space("latent").origin == "paper"
    task = goalmap.make_task("masspoint-goal")
    buffer = explore(task, 600, seed=0)
    # a goal space of one's own: the end point mirrored (a toy), chosen by name in FollowerConfig
    kind = register_goal_space(GoalSpaceKind(
        "mirrored", lambda tr, *, task, encoder, points: -task.goals(tr),
        lambda goals, *, task, points: tuple(-b for b in task.goal_bounds[::-1])))
    try:
        space = GoalSpace.of("mirrored", task=task, buffer=buffer, encoder=None)
        np.testing.assert_array_equal(space.goals, -buffer.goals)
        assert space.nearest(-buffer.goals[:3]).tolist() == [0, 1, 2]
        FollowerConfig(goal_space="mirrored")  # a registered name is a valid choice
    finally:
        unregister_goal_space(kind.name)
    with pytest.raises(ValueError, match="goal_space"):
        FollowerConfig(goal_space="mirrored")
