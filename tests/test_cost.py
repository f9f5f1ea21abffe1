"""The cost of sweeps: phase timing, estimates from measured results, --dry-run and `experiment all`."""

import io
import json

import pytest

from goalmap import cli
from goalmap.core import timing
from goalmap.experiments import experiment_names, plan_runs, read_result
from goalmap.experiments.cost import RunCost, cost_table, estimate, format_seconds, measured_costs, schedule


def test_phases_are_timed_exclusively(monkeypatch):
    clock = iter([0.0, 1.0, 3.0, 6.0, 10.0])  # enter a, enter b, leave b, enter c... as perf_counter answers
    monkeypatch.setattr(timing.time, "perf_counter", lambda: next(clock))
    timing.reset()
    with timing.phase("a"):  # t = 0
        with timing.phase("b"):  # t = 1: a's clock stops
            pass  # t = 3: b took 2, a resumes
    # t = 6: a took 1 + 3
    assert timing.totals() == {"a": 4.0, "b": 2.0}
    timing.reset()
    assert timing.totals() == {}


def test_a_decorated_function_is_timed_each_call(monkeypatch):
    clock = iter([0.0, 2.0, 5.0, 6.0])
    monkeypatch.setattr(timing.time, "perf_counter", lambda: next(clock))
    timing.reset()

    @timing.phase("f")
    def f():
        return 1

    assert f() + f() == 2
    assert timing.totals() == {"f": 3.0}


def test_a_run_records_where_its_time_went(tmp_path):
    from goalmap.experiments import execute, run_sweep

    (run,) = plan_runs("data-efficiency", "quick", tasks=["masspoint-goal"], methods=["ours"], seeds=[0])
    (path,) = run_sweep([run], execute, results_dir=tmp_path, jobs=1, progress=False)
    rec = read_result(path)
    phases = rec["phases"]
    assert {"exploration", "rollouts", "Dist_phi fit", "search", "evaluation", "other"} <= set(phases)
    assert all(v >= 0 for v in phases.values())
    assert sum(phases.values()) == pytest.approx(rec["wall_time_s"], abs=0.01)


def _fake_result(root, experiment, task, method, seed, seconds, profile="full"):
    d = root / experiment
    d.mkdir(parents=True, exist_ok=True)
    (d / f"{task}-{method}-s{seed}-x.json").write_text(json.dumps(
        {"experiment": experiment, "task": task, "method": method, "profile": profile, "wall_time_s": seconds}))


def test_estimates_come_from_the_same_runs_then_other_experiments(tmp_path):
    for seed, secs in enumerate((10.0, 30.0, 20.0)):
        _fake_result(tmp_path, "data-efficiency", "masspoint-goal", "ours", seed, secs)
    _fake_result(tmp_path, "data-efficiency", "masspoint-goal", "bc", 0, 4.0)
    _fake_result(tmp_path, "data-efficiency", "masspoint-goal", "ppo", 0, 99.0, profile="quick")
    (tmp_path / "data-efficiency" / "broken.json").write_text("{")
    exact, loose = measured_costs(tmp_path)
    assert exact[("data-efficiency", "masspoint-goal", "ours", "full")] == 20.0  # the median
    runs = plan_runs("instruction-swap", "full", tasks=["masspoint-goal"], seeds=[0])
    runs += plan_runs("data-efficiency", "full", tasks=["masspoint-goal"], seeds=[0])
    costs = {(c.run.experiment, c.run.method): c for c in estimate(runs, tmp_path)}
    assert costs["data-efficiency", "ours"].seconds == 20.0 and costs["data-efficiency", "ours"].basis == "same runs"
    assert costs["instruction-swap", "bc"].seconds == 4.0
    assert costs["instruction-swap", "bc"].basis == "other experiments"
    assert costs["data-efficiency", "ppo"].seconds is None  # only a quick run was measured
    assert not any(c.finished for c in costs.values())


def test_schedule_and_format():
    assert schedule([5.0], 2) == 5.0
    assert schedule([3, 3, 2, 2, 2], 2) == 7  # longest first: {3, 2, 2}, {3, 2}
    assert schedule([], 3) == 0
    with pytest.raises(ValueError, match="jobs"):
        schedule([1.0], 0)
    assert [format_seconds(s) for s in (None, 42, 95, 3725)] == ["?", "42 s", "1 min 35 s", "1 h 02 min"]


def test_the_total_says_what_is_measured_and_what_is_not():
    run = plan_runs("data-efficiency", "quick")[0]
    def total(*seconds):
        costs = [RunCost(run, False, s, "unknown" if s is None else "same runs") for s in seconds]
        return cost_table(costs, 2).splitlines()[-1]
    assert total(30.0, 30.0).endswith("1 min 00 s of compute, about 30 s of wall clock with --jobs 2")
    assert "at least 30 s of compute" in total(30.0, None) and "(and 1 runs never measured)" in total(30.0, None)
    assert "no estimate of their cost" in total(None, None) and "0 s" not in total(None, None)


def _main(*argv):
    out = io.StringIO()
    args = cli.build_parser().parse_args(list(argv))
    return cli.COMMANDS[args.command][1](args, out=out), out.getvalue()


def test_dry_run_lists_every_run_of_every_experiment_and_runs_nothing(tmp_path):
    code, text = _main("experiment", "all", "--profile", "quick", "--dry-run", "--jobs", "2",
                       "--results", str(tmp_path / "r"))
    n = sum(len(plan_runs(name, "quick")) for name in experiment_names())
    assert code == 0 and f"{n} runs, 0 finished, {n} to do" in text
    # --jobs enters the wall clock of what is measured; with nothing on record the total says so instead
    assert ("with --jobs 2" in text or "no estimate of their cost" in text) and not (tmp_path / "r").exists()
    code, text = _main("experiment", "data-efficiency", "--profile", "quick", "--dry-run", "--task", "masspoint-goal",
                       "--results", str(tmp_path / "r"))
    assert code == 0 and "reacher" not in text and "data-efficiency" in text


def test_the_paper_sweep_plans_the_reports_experiments_only(tmp_path):
    code, text = _main("experiment", "paper", "--profile", "full", "--dry-run", "--jobs", "2",
                       "--results", str(tmp_path / "r"))
    report = experiment_names(report=True)
    n = sum(len(plan_runs(name, "full")) for name in report)
    assert code == 0 and f"{n} runs, 0 finished, {n} to do" in text
    assert set(report) < set(experiment_names()) and "cheap-ppo" not in text
    assert {line.split()[0] for line in text.splitlines()[2:] if line.strip() and "runs," not in line} == set(report)


def test_experiment_all_runs_every_experiment_in_one_sweep(tmp_path):
    code, text = _main("experiment", "all", "--profile", "quick", "--task", "masspoint-goal", "--method", "bc",
                       "--seeds", "0", "--quiet", "--results", str(tmp_path))
    assert code == 0
    with_bc = [n for n in experiment_names()  # those with a BC run on masspoint-goal (not M1: the maze's tasks)
               if any(r.method == "bc" and r.task == "masspoint-goal" for r in plan_runs(n, "quick"))]
    assert sorted(p.parent.name for p in tmp_path.glob("*/*.json")) == sorted(with_bc)
    for name in with_bc:
        assert f"{name}:" in text
    assert cli.main(["experiment", "all", "--profile", "quick", "--method", "no-such-method", "--dry-run"]) == 2


def test_c1_is_compared_with_e1s_interval_at_every_budget():
    from goalmap.experiments.catalog.cheap_follower import compare_with_e1, comparison_markdown, with_e1

    def rec(exp, method, seed, scores, wall):
        return {"experiment": exp, "task": "masspoint-goal", "method": method, "seed": seed, "wall_time_s": wall,
                "curve": [{"steps": b, "score": s} for b, s in zip((1_000, 10_000), scores)]}

    e1 = [rec("data-efficiency", "ours", s, (0.5 + 0.1 * s, 0.1 + 0.01 * s), 30.0) for s in range(3)]
    e1 += [rec("data-efficiency", "ppo", 0, (9.0, 9.0), 1.0)]
    c1 = [rec("cheap-follower", "ours-warm", s, (0.55, 0.11), 10.0) for s in range(3)]
    c1 += [rec("cheap-follower", "ours-warm-short", s, (0.55, 0.2), 5.0) for s in range(3)]
    rows = {r["method"]: r for r in compare_with_e1(c1, e1)}
    assert rows["ours-warm"]["within"] and not rows["ours-warm-short"]["within"]  # 0.2 is above E1's interval
    assert rows["ours-warm"]["points"][1]["e1_mean"] == pytest.approx(0.11)
    assert rows["ours-warm-short"]["wall_s"] == 5.0 and rows["ours-warm-short"]["e1_wall_s"] == 30.0
    assert "6.0x" in comparison_markdown(c1, e1)
    both = with_e1(c1, e1)
    assert {r["experiment"] for r in both} == {"cheap-follower"} and len(both) == len(c1) + 3  # E1's ours only
    # a C2 variant from P1's pick is judged against E1's PPO now ("ppo-tuned"), not the arena's ("ppo")
    e1 += [rec("data-efficiency", "ppo-tuned", s, (0.5, 0.1 + 0.01 * s), 60.0) for s in range(3)]
    c2 = [rec("cheap-ppo", "ppo-tuned-8envs", s, (0.5, 0.1), 30.0) for s in range(3)]
    (row,) = compare_with_e1(c2, e1)
    assert row["within"] and row["e1_wall_s"] == 60.0 and row["points"][1]["e1_mean"] == pytest.approx(0.11)
    assert {r["method"] for r in with_e1(c2, e1)} == {"ppo-tuned-8envs", "ppo-tuned"}


def test_c2_runs_ppo_with_several_envs_and_the_same_steps_per_update():
    from goalmap.baselines.ppo import PPOConfig
    from goalmap.experiments import execute
    from goalmap.experiments.catalog.cheap_follower import reference_of
    from goalmap.experiments.catalog.cheap_ppo import ppo_config
    from goalmap.experiments.catalog.ppo_tuning import tuned_config
    from goalmap.tasks import make_task

    for name in ("masspoint-goal", "reacher-traj"):
        task = make_task(name)
        for method, base in (("ppo-8envs", PPOConfig.for_task(task)), ("ppo-tuned-8envs", tuned_config(task))):
            cfg = ppo_config(task, method)
            assert cfg.n_envs == 8 * base.n_envs and cfg.n_steps * cfg.n_envs == base.n_steps * base.n_envs
            assert {k: v for k, v in cfg.to_dict().items() if k not in ("n_envs", "n_steps")} == \
                {k: v for k, v in base.to_dict().items() if k not in ("n_envs", "n_steps")}
    assert ppo_config(make_task("masspoint-goal"), "ppo-tuned-8envs") != ppo_config(make_task("masspoint-goal"),
                                                                                      "ppo-8envs")  # P1 moved it
    assert [reference_of(m) for m in ("ppo-8envs", "ppo-tuned-8envs", "ours-warm-short", "ours-default-short")] == \
        ["ppo", "ppo-tuned", "ours", "ours-default"]
    (run,) = plan_runs("cheap-ppo", "quick", tasks=["masspoint-goal"], methods=["ppo-8envs"], seeds=[0])
    assert run.settings["ppo"]["n_envs"] == 8
    curve = execute(run)
    assert [p["steps"] for p in curve] == [500, 1_000, 2_000] and all(p["score"] >= 0 for p in curve)


def test_c1s_default_variants_vary_e1s_ours_in_their_fits_only():
    from goalmap.experiments.catalog.cheap_follower import variant_settings
    from goalmap.experiments.catalog.definitions import method_settings

    for task in ("masspoint-goal", "reacher-traj"):
        e1 = method_settings(task, "ours", "full")
        for method, warm in (("ours-default-short", False), ("ours-default-warm-short", True)):
            mine = variant_settings(task, method, "full")
            assert mine["warm_start"] is warm and mine["exploration"] == e1["exploration"]
            assert mine["task"] == e1["task"] and mine["demonstrator"] == e1["demonstrator"]
            f, g = mine["follower"], e1["follower"]
            fits = ("distance", "encoders", "encoder_config")
            assert {k: v for k, v in f.items() if k not in fits} == {k: v for k, v in g.items() if k not in fits}
            if task.endswith("traj"):
                assert f["encoder_config"] == {**g["encoder_config"], "patience": 4}
            assert {k: v for k, v in f["distance"].items() if k not in ("batches_per_epoch", "patience")} == \
                {k: v for k, v in g["distance"].items() if k not in ("batches_per_epoch", "patience")}
            assert (f["distance"]["batches_per_epoch"], f["distance"]["patience"]) == (50, 5)


def test_the_picks_of_c1_and_c2_are_their_rule_on_the_committed_runs():
    from goalmap.experiments import PROJECT_ROOT
    from goalmap.experiments.catalog.cheap_follower import compare_with_e1, pick_variants, reference_runs
    from goalmap.experiments.catalog.cheap_ppo import PICKS as PPO_PICKS
    from goalmap.experiments.catalog.fits import PICKS
    from goalmap.experiments.results import load_results

    results = PROJECT_ROOT / "results"
    e1 = reference_runs(results)
    for name, picks in (("cheap-follower", PICKS), ("cheap-ppo", PPO_PICKS)):
        rows = compare_with_e1(load_results(results, name), e1)
        assert {r["task"] for r in rows} == set(goalmap_tasks()), name  # every task judged
        assert pick_variants(rows) == picks, name


def goalmap_tasks():
    from goalmap import TASK_NAMES

    return TASK_NAMES


def test_grid_fits_follow_c1s_pick_on_the_full_profile_only(monkeypatch):
    from goalmap.experiments.catalog import fits
    from goalmap.experiments.catalog.definitions import grid_settings, method_settings

    monkeypatch.setattr(fits, "PICKS", {"masspoint-goal": "ours-default-warm-short"})
    config, warm = fits.grid_fits("masspoint-goal", "full")
    assert warm and config.distance.patience == 5 and fits.grid_fits("masspoint-goal", "quick") == \
        (None, False) and fits.grid_fits("reacher-goal", "full") == (None, False)
    s = grid_settings("masspoint-goal", "ours", "full")
    assert s["warm_start"] is True and s["follower"]["distance"]["patience"] == 5
    assert s != method_settings("masspoint-goal", "ours", "full")  # a new pick makes new runs
    assert grid_settings("masspoint-goal", "ppo", "full") == method_settings("masspoint-goal", "ppo", "full")
    assert grid_settings("reacher-goal", "ours", "full") == method_settings("reacher-goal", "ours", "full")


def test_a_variants_reference_run_is_the_run_of_the_settings_it_starts_from():
    """On the quick profile (no picks there), C1's and C2's references are E1's own runs."""
    from goalmap.experiments import execute
    from goalmap.experiments.catalog import cheap_follower, cheap_ppo

    (ours,) = plan_runs("data-efficiency", "quick", tasks=["masspoint-goal"], methods=["ours"], seeds=[0])
    assert cheap_follower.run_reference("masspoint-goal", "ours-default-warm-short", 0, "quick") == execute(ours)
    (ppo,) = plan_runs("data-efficiency", "quick", tasks=["reacher-goal"], methods=["ppo"], seeds=[0])
    ref = cheap_ppo.run_reference("reacher-goal", "ppo-tuned-8envs", 0, "quick")
    assert [p["scores"] for p in ref] == [p["scores"] for p in execute(ppo)]


def test_compute_spent_sums_the_wall_times_per_experiment_and_method():
    from goalmap.experiments.cost import compute_markdown, compute_spent

    records = {"data-efficiency": [{"method": "ours", "wall_time_s": 30.0}, {"method": "ours", "wall_time_s": 90.0},
                                   {"method": "ppo", "wall_time_s": 240.0}],
               "noise-ablation": [{"method": "ours-sigma0.1", "wall_time_s": 120.0}]}
    rows = compute_spent(records)
    assert [(r["experiment"], r["method"], r["runs"], r["seconds"]) for r in rows] == [
        ("data-efficiency", "ours", 2, 120.0), ("data-efficiency", "ppo", 1, 240.0),
        ("noise-ablation", "ours-sigma0.1", 1, 120.0)]
    text = compute_markdown(rows)
    assert "| E1 | ours | 2 | 2 min 00 s | 25% |" in text and "| all |  | 4 | 8 min 00 s | 100% |" in text


def test_d1_fits_the_trajectory_tasks_more_cheaply_where_kept_and_on_the_full_profile_only(monkeypatch):
    from goalmap.experiments.catalog import fits
    from goalmap.experiments.catalog.definitions import NOISE_ABLATION, method_settings
    from goalmap.experiments.catalog.demo_efficiency import DEMO_EFFICIENCY

    monkeypatch.setattr(fits, "KEPT_FITS", {"demo-efficiency": ("reacher-traj",)})
    config = fits.experiment_fits("demo-efficiency", "reacher-traj", "full")
    assert config == fits.variant_config("ours-default-short", "full") and config.distance.batches_per_epoch == 50
    assert fits.experiment_fits("demo-efficiency", "masspoint-traj", "full") is None  # tried, not kept
    assert fits.experiment_fits("demo-efficiency", "masspoint-traj", "full", candidate=True) == config
    assert fits.experiment_fits("demo-efficiency", "reacher-traj", "quick") is None
    assert fits.experiment_fits("demo-efficiency", "masspoint-goal", "full", candidate=True) is None
    assert fits.experiment_fits("noise-ablation", "reacher-traj", "full", candidate=True) is None
    s = DEMO_EFFICIENCY.settings("reacher-traj", "ours", "full")
    assert s["follower"]["distance"]["patience"] == 5 and "warm_start" not in s
    assert s != method_settings("reacher-traj", "ours", "full")  # new runs
    for task, profile in (("reacher-goal", "full"), ("reacher-traj", "quick"), ("masspoint-traj", "full")):
        assert DEMO_EFFICIENCY.settings(task, "ours", profile) == method_settings(task, "ours", profile)
    assert NOISE_ABLATION.settings("reacher-traj", "ours-sigma0.5", "full") == method_settings(
        "reacher-traj", "ours-sigma0.5", "full")


def test_the_kept_fits_of_d1_are_its_rule_on_the_committed_runs():
    from goalmap.experiments import PROJECT_ROOT
    from goalmap.experiments.catalog import fits
    from goalmap.experiments.results import load_results

    for experiment, tried in fits.CANDIDATE_FITS.items():
        rows = fits.compare_fits(load_results(PROJECT_ROOT / "results", experiment), experiment)
        judged = {r["task"] for r in rows}
        kept = {t for t in judged if all(r["within"] for r in rows if r["task"] == t)}
        assert set(fits.KEPT_FITS[experiment]) == kept, experiment
        assert judged <= set(tried), experiment


def _fits_record(task, method, seed, scores, follower, wall=10.0):
    return {"task": task, "method": method, "seed": seed, "profile": "full", "wall_time_s": wall,
            "settings": {"follower": follower}, "curve": [{"steps": 100 * (i + 1), "score": s}
                                                          for i, s in enumerate(scores)]}


def test_compare_fits_judges_the_shorter_fits_against_the_full_fits_point_by_point():
    from goalmap.experiments.catalog import fits
    from goalmap.tasks import make_task

    task = make_task("masspoint-traj")
    short = json.loads(json.dumps(fits.variant_config("ours-default-short", "full").resolved(task)))
    full = json.loads(json.dumps(fits.follower_config("full").resolved(task)))
    old = [_fits_record(task.name, "ours", s, [0.30 + 0.01 * s, 0.10 + 0.01 * s], full, 40.0) for s in range(5)]
    good = [_fits_record(task.name, "ours", s, [0.25, 0.12], short) for s in range(5)]
    (row,) = fits.compare_fits(old + good, "demo-efficiency")
    assert row["within"] and row["n"] == 5 and row["n_full"] == 5 and row["full_wall_s"] / row["wall_s"] == 4.0
    bad = [_fits_record(task.name, "ours", s, [0.25, 0.2], short) for s in range(5)]
    (row,) = fits.compare_fits(old + bad, "demo-efficiency")
    assert not row["within"] and row["worst"]["x"] == 200 and row["worst"]["mean"] == pytest.approx(0.2)
    assert "| masspoint-traj | ours | 5 |" in fits.compare_fits_markdown([row])
    assert fits.compare_fits(old, "demo-efficiency") == []  # nothing to compare
    assert fits.compare_fits(old + good, "data-efficiency") == []  # E1 is judged by C1 (grid_fits)
