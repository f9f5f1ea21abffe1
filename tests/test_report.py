"""The reproduction report: verdicts computed from full-profile results files."""

import pytest

from goalmap.core.io import write_json_atomic
from goalmap.experiments.results import stamp
from goalmap.experiments import PROJECT_ROOT, plan_runs
from goalmap.report import report


def _write(tmp_path, experiment, task, curves):
    """Full-profile results of ``experiment`` on ``task``: ``curves[method]`` is a list of (x, score)."""
    for run in plan_runs(experiment, "full", tasks=[task]):
        if run.method not in curves:
            continue
        pts = [{"steps": x, "score": y * (1 + 0.01 * run.seed), "success": float(y <= 0.05), "demos": k + 1}
               for k, (x, y) in enumerate(curves[run.method])]
        write_json_atomic(run.path(tmp_path), stamp({
            "experiment": experiment, "task": task, "method": run.method, "seed": run.seed, "profile": "full",
            "config": run.config, "settings": run.settings, "curve": pts, "goalmap_version": "0",
            "wall_time_s": 1.0, "run_id": run.run_id}))


GRID = [1_000, 10_000, 100_000]


def test_claim1_checks_each_baseline_on_one_axis_and_names_missing_tasks(tmp_path):
    # reacher-goal (threshold 0.02): ours surely below from 10k environment steps; PPO dips at 1k and
    # comes back (not a reach); BC reaches at 300 demonstration steps, ours (D1) at 100.
    _write(tmp_path, "data-efficiency", "reacher-goal", {
        "ours": list(zip(GRID, (0.05, 0.01, 0.01))),
        "ppo": list(zip(GRID, (0.015, 0.05, 0.03))),
        "bc": [(100, 0.05), (300, 0.015)],
    })
    _write(tmp_path, "demo-efficiency", "reacher-goal", {"ours": [(100, 0.01), (300, 0.01)]})
    v = {v.number: v for v in report.verdicts(tmp_path)}
    checks = {c.part: c for c in v[1].checks}
    assert set(checks) == {"vs PPO", "vs BC"}
    assert checks["vs PPO"].outcome == "passes" and checks["vs PPO"].axis == "environment steps"
    assert checks["vs BC"].outcome == "passes" and checks["vs BC"].axis == "demonstration steps"
    assert "surely from 10,000" in checks["vs PPO"].evidence
    assert "PPO does not do the task by 100,000" in checks["vs PPO"].evidence
    assert v[1].verdict == "holds"
    assert v[1].missing == ["masspoint-goal", "masspoint-traj", "reacher-traj"]
    # Claim 2: PPO is surely below ours at 1k (a1 fails: it matches ours before 50k); it does get better
    # after 50k (a2 passes: 0.05 at 10k, 0.03 at 100k, on every seed); ours with BC's demonstrations is
    # surely below BC at each of its budgets (b passes). Two pass and one fails: "partly".
    parts = {c.part: c.outcome for c in v[2].checks}
    assert parts == {"a1": "fails", "a2": "passes", "b": "passes"} and v[2].verdict == "partly"
    assert not any(c.extension for c in v[2].checks)  # the paper's sentence is about Reacher
    # Experiments without results have no verdict.
    assert {v[n].verdict for n in (3, 4, 5, 8)} == {"not yet measured"}
    # the dip is not a reach in the steps table either
    row = next(r for r in report.steps_markdown(tmp_path, "data-efficiency").split("\n") if "| reacher-goal" in r)
    assert row.split("|")[3].strip().startswith("not reached in 100,000")  # the PPO column


def test_claim2_fails_for_a_ppo_that_never_learns(tmp_path):
    # PPO flat at 0.2 (above ours everywhere): it never matches ours before 50k (a1 passes), and it
    # never performs better after 50k either (a2 fails), which the first half alone would have missed
    _write(tmp_path, "data-efficiency", "reacher-goal", {
        "ours": list(zip(GRID, (0.05, 0.01, 0.01))), "ppo": [(x, 0.2) for x in GRID],
        "bc": [(100, 0.05), (300, 0.015)]})
    parts = {c.part: c.outcome for c in report.verdicts(tmp_path)[1].checks}
    assert parts["a1"] == "passes" and parts["a2"] == "fails"


def test_every_check_compares_quantities_in_one_unit():
    units = {"environment steps", "demonstration steps", "new demonstration steps", "further environment steps",
             "GEP environment steps", "final score"}
    checks = [c for v in report.verdicts(PROJECT_ROOT / "results") for c in v.checks]
    assert checks and {c.axis for c in checks} <= units
    # the adaptations that cost no data on the baseline's axis are placed at 0 of it, and say so
    v = {v.number: v for v in report.verdicts(PROJECT_ROOT / "results")}
    assert all("no further environment steps" in c.evidence for c in v[3].checks if c.part == "vs PPO")
    assert all("no new demonstration" in c.evidence for c in v[4].checks if c.part == "vs BC")


def test_claim2_on_masspoint_is_an_extension_and_not_counted(tmp_path):
    _write(tmp_path, "data-efficiency", "masspoint-goal", {
        "ours": list(zip(GRID, (0.5, 0.05, 0.02))), "ppo": list(zip(GRID, (0.6, 0.4, 0.3))),
        "bc": [(100, 0.3), (300, 0.05)]})
    v = report.verdicts(tmp_path)[1]
    assert v.checks and all(c.extension for c in v.checks)
    assert v.verdict == "not yet measured"
    # claims 6 and 7 are the paper's MassPoint sentences: counted there
    v6, v7 = report.verdicts(tmp_path)[5], report.verdicts(tmp_path)[6]
    assert v6.checks and v7.checks and not any(c.extension for c in v6.checks + v7.checks)
    assert "(extension)" in report.checks_markdown(tmp_path, 2)


def test_overlapping_intervals_are_inconclusive(tmp_path):
    # seeds spread by 1% only in _write: make the two curves equal within that spread
    _write(tmp_path, "instruction-swap", "reacher-goal", {
        "ours": [(60, 0.05), (120, 0.0199)], "ppo": [(1_000, 0.05), (2_000, 0.0199)],
        "bc": [(60, 0.05), (120, 0.0199)]})
    v = report.verdicts(tmp_path)[2]
    assert {c.outcome for c in v.checks} == {"inconclusive"} and v.verdict == "inconclusive"


def test_incomplete_runs_do_not_count(tmp_path):
    _write(tmp_path, "data-efficiency", "reacher-goal", {
        "ours": [(x, 0.01) for x in GRID], "ppo": [(x, 0.05) for x in GRID], "bc": [(100, 0.05)]})
    next(p for p in (tmp_path / "data-efficiency").glob("reacher-goal-ours-s3-*.json")).unlink()
    v = report.verdicts(tmp_path)[0]
    assert v.checks == [] and v.verdict == "not yet measured"
    assert "not yet measured (4 of 5 runs)" in report.steps_markdown(tmp_path, "data-efficiency")


def test_noise_ablation_rebound_and_speed(tmp_path):
    grid = [1_000, 10_000, 100_000, 200_000]
    _write(tmp_path, "noise-ablation", "masspoint-goal", {
        "ours-sigma0.01": [(x, y) for x, y in zip(grid, (0.6, 0.3, 0.09, 0.07))],
        "ours-sigma0.1": [(x, y) for x, y in zip(grid, (0.6, 0.15, 0.05, 0.05))],
        "ours-sigma0.5": [(x, y) for x, y in zip(grid, (0.6, 0.04, 0.04, 0.2))],
    })
    checks = {c.part: c.outcome for c in report.verdicts(tmp_path)[4].checks}
    # Up to 100k 0.5 is below from 10k, the others from 100k: fastest (a) and quicker than 0.01 (c);
    # it rebounds at 200k (b); 0.01 keeps falling (d); over the grid, per seed, 0.1 (mean 0.2125) is below
    # 0.01 (0.265) and 0.5 (0.22) on every seed: (e) passes on the paired differences.
    assert checks == dict.fromkeys("abcde", "passes")


def test_steps_markdown_rejects_an_unknown_experiment(tmp_path):
    with pytest.raises(ValueError, match="experiment"):
        report.steps_markdown(tmp_path, "no-such-experiment")


def test_committed_results_give_a_verdict_for_every_claim():
    table = report.verdict_markdown(PROJECT_ROOT / "results")
    for n in report.CLAIMS:
        assert f"| ({n}) " in table
    # The goal tasks' full results are all committed, so every claim has checks to rest on.
    assert all(v.checks for v in report.verdicts(PROJECT_ROOT / "results"))


def test_steps_figure_marks_reached_and_not_reached(tmp_path):
    from goalmap import plots

    _write(tmp_path, "data-efficiency", "masspoint-goal", {
        "ours": [(x, y) for x, y in zip(GRID, (0.5, 0.05, 0.02))],
        "ppo": [(x, y) for x, y in zip(GRID, (0.6, 0.4, 0.3))],
        "bc": [(100, 0.3), (300, 0.05)],
    })
    rows = report.steps_data(tmp_path)
    fig = plots.figure_steps_to_threshold(rows, save_to=tmp_path / "fig" / "steps")
    gids = [line.get_gid() for ax in fig.axes for line in ax.get_lines()]
    assert sorted(g for g in gids if g) == ["not-reached-ppo", "reached-bc", "reached-ours"]
    ours = next(line for ax in fig.axes for line in ax.get_lines() if line.get_gid() == "reached-ours")
    assert ours.get_xdata()[0] == 10_000
    assert (tmp_path / "fig" / "steps.png").exists() and (tmp_path / "fig" / "steps.svg").exists()


def test_summary_file_round_trips_and_is_stable(tmp_path):
    import json

    _write(tmp_path, "data-efficiency", "masspoint-goal", {
        "ours": [(x, y) for x, y in zip(GRID, (0.5, 0.05, 0.02))],
        "ppo": [(x, y) for x, y in zip(GRID, (0.6, 0.4, 0.3))],
        "bc": [(100, 0.3), (300, 0.05)],
    })
    path = report.write_summary(tmp_path)
    first = path.read_bytes()
    assert json.loads(first) == json.loads(json.dumps(report.summary(tmp_path)))
    assert report.write_summary(tmp_path).read_bytes() == first  # same results, same file
    row = next(r for r in json.loads(first)["steps_to_threshold"]
               if (r["experiment"], r["task"], r["method"]) == ("data-efficiency", "masspoint-goal", "ours"))
    assert row["steps"] == 10_000 and row["runs"] == 5


def test_cli_report_prints_and_writes(tmp_path, capsys):
    from goalmap.cli import main

    assert main(["report", "--results", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| (1) ours fits the task quicker" in out and "not yet measured" in out
    assert (tmp_path / "summary.json").exists()
    assert main(["report", "--results", str(tmp_path / "missing")]) == 2
    assert "--results" in capsys.readouterr().err


def test_committed_summary_matches_the_committed_results():
    import json

    path = PROJECT_ROOT / "results" / report.SUMMARY_FILE
    assert json.loads(path.read_text()) == json.loads(json.dumps(report.summary(PROJECT_ROOT / "results"))), \
        "results/summary.json is stale: run `goalmap report`"


def test_report_names_the_files_it_skips(tmp_path, capsys):
    from goalmap.cli import main
    from goalmap.experiments import execute, run_sweep

    runs = plan_runs("data-efficiency", "quick", tasks=["masspoint-goal"], methods=["bc"], seeds=[0])
    (path,) = run_sweep(runs, execute, results_dir=tmp_path, jobs=1, progress=False)
    broken = path.with_name("masspoint-goal-bc-s9-0000000000.json")
    broken.write_text("{")
    assert main(["report", "--results", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "skipped 2 results files" in out
    assert f"{path}: quick-profile result" in out and f"{broken}: not valid" in out


def test_a_result_edited_by_hand_is_not_counted_and_the_report_says_so(tmp_path, capsys):
    import json

    from goalmap.cli import main

    _write(tmp_path, "data-efficiency", "reacher-goal", {"ppo": list(zip(GRID, (0.5, 0.2, 0.01)))})
    records, _ = report.load_full_results(tmp_path)
    assert len(records["data-efficiency"]) == 5
    path = sorted((tmp_path / "data-efficiency").glob("*ppo-s0-*.json"))[0]
    data = json.loads(path.read_text())
    data["curve"][0]["score"] = 0.001  # valid JSON, a number changed
    path.write_text(json.dumps(data))
    records, missing = report.load_full_results(tmp_path)
    assert records["data-efficiency"] == [] and ("reacher-goal", "ppo", 4, 5) in missing["data-efficiency"]
    assert main(["report", "--results", str(tmp_path)]) == 0
    assert f"{path}: not valid: " in capsys.readouterr().out


def test_the_report_lists_links_and_folders_under_results_and_still_writes_its_summary(tmp_path, capsys):
    from goalmap.cli import main
    from goalmap.experiments import execute, load_results, run_sweep

    runs = plan_runs("data-efficiency", "quick", tasks=["masspoint-goal"], methods=["bc"], seeds=[0])
    (path,) = run_sweep(runs, execute, results_dir=tmp_path, jobs=1, progress=False)
    dangling = path.with_name("masspoint-goal-bc-s7-0000000000.json")
    dangling.symlink_to(tmp_path / "nowhere.json")
    folder = path.with_name("x.json")
    folder.mkdir()
    copy = tmp_path / "elsewhere.json"
    copy.write_text(path.read_text())
    linked = path.with_name("masspoint-goal-bc-s8-0000000000.json")
    linked.symlink_to(copy)  # a link to a copy (which could be edited) outside the folder
    assert main(["report", "--results", str(tmp_path)]) == 0  # before: FileNotFoundError, IsADirectoryError
    out = capsys.readouterr().out
    assert "skipped 4 results files" in out and (tmp_path / report.SUMMARY_FILE).is_file()
    assert f"{dangling}: not valid" in out and "symbolic link" in out and f"{folder}: not valid" in out
    with pytest.raises(ValueError, match="symbolic link"):
        load_results(tmp_path, "data-efficiency")


def test_robustness_report_reads_the_final_points(tmp_path, monkeypatch):
    assert report.robustness_report(tmp_path) == "No committed full run holds the robust evaluation yet."

    def rec(seed, pert):
        return {"experiment": "data-efficiency", "task": "masspoint-goal", "method": "bc", "seed": seed,
                "curve": [{"steps": 136, "score": 0.1, "success": 0.8,
                           "perturbed": {"score": pert, "success": 0.4}}]}

    monkeypatch.setattr(report, "load_full_results", lambda d: ({"data-efficiency": [rec(0, 0.3), rec(1, 0.5)]}, {}))
    table = report.robustness_report(tmp_path)
    assert "`masspoint-goal`" in table and "0.400" in table and "(40%)" in table and "0.100" in table
    assert table.startswith("**E1, ") and "(`data-efficiency`)" in table  # one table per experiment, titled
    assert "| experiment |" not in table
    assert report.robustness_by_method(tmp_path) == {"bc": (0.8, 0.4)}
    assert report.robustness_by_method(tmp_path, "action-swap") == {}
