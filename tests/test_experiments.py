"""Experiment definitions, summaries and figures."""

import numpy as np
import pytest

from goalmap import plots
from goalmap.experiments import (
    execute,
    experiment_config,
    experiment_names,
    get_experiment,
    mean_curve,
    methods_of,
    plan_runs,
    steps_to_threshold,
    threshold_markdown,
    threshold_table,
    thresholds,
)
from goalmap.tasks import TASK_NAMES


def _records(experiment="data-efficiency", seeds=(0, 1, 2)):
    """A small synthetic results fixture: ours falls faster than PPO; BC stays flat."""
    out = []
    grid = [1_000, 10_000, 100_000]
    for task in get_experiment(experiment).task_names():  # M1's: the maze's tasks
        eps = thresholds()[task]
        for method, scale in (("ours", 0.5), ("ppo", 5.0), ("bc", 3.0)):
            for s in seeds:
                curve = [{"steps": g + s, "score": eps * scale * (10 if method != "bc" else 1) * (1e3 / g) ** 0.5
                          * (1 + 0.05 * s)} for g in grid]
                out.append({"experiment": experiment, "task": task, "method": method, "seed": s,
                            "profile": "quick", "config": {}, "curve": curve, "goalmap_version": "0",
                            "wall_time_s": 1.0, "run_id": f"{task}-{method}-s{s}"})
    return out


def test_plan_runs_covers_every_task_method_and_seed():
    runs = plan_runs("data-efficiency", "full")
    assert len(runs) == len(TASK_NAMES) * 3 * 5
    assert len({r.run_id for r in runs}) == len(runs)
    runs = plan_runs("noise-ablation", "quick", tasks=["reacher-goal"])
    assert {r.method for r in runs} == {"ours-sigma0.01", "ours-sigma0.1", "ours-sigma0.5"}
    with pytest.raises(ValueError, match="method"):
        plan_runs("noise-ablation", "quick", methods=["ppo"])
    with pytest.raises(ValueError, match="task"):
        plan_runs("data-efficiency", "quick", tasks=["masspoint"])
    with pytest.raises(ValueError, match="experiment"):
        experiment_config("speed", "quick")
    with pytest.raises(ValueError, match="profile"):
        experiment_config("data-efficiency", "medium")


def test_quick_run_is_reproducible_bit_for_bit():
    (run,) = plan_runs("data-efficiency", "quick", tasks=["masspoint-goal"], methods=["ours"], seeds=[0])
    a, b = execute(run), execute(run)
    assert a == b
    assert [p["steps"] for p in a] == list(experiment_config("data-efficiency", "quick").grid)
    assert all(p["steps_spent"] <= p["steps"] for p in a)


def test_mean_curve_and_steps_to_threshold():
    recs = [r for r in _records() if r["task"] == "masspoint-goal" and r["method"] == "ours"]
    c = mean_curve(recs)
    np.testing.assert_allclose(c["x"], [1_001, 10_001, 100_001])
    assert c["n"] == 3 and (c["low"] <= c["mean"]).all() and (c["mean"] <= c["high"]).all()
    assert steps_to_threshold(c, 0.1) == 100_001  # 0.5 * 10 * 0.1 * (1e-2)^0.5 * 1.05 <= 0.1
    assert steps_to_threshold(c, 1e-6) is None


def test_threshold_table_and_markdown():
    rows = threshold_table(_records(), thresholds())
    assert len(rows) == len(TASK_NAMES) * 3
    assert "not reached within the budget" in threshold_markdown(_records())


@pytest.mark.parametrize("experiment", experiment_names())
def test_figures_draw_every_method_and_threshold(experiment, tmp_path):
    recs = _records(experiment)
    fig = plots.figure_experiment(recs, experiment, thresholds(), save_to=tmp_path / experiment)

    axes = [ax for ax in fig.axes if ax.axison]
    assert len(axes) == len(get_experiment(experiment).task_names())
    for ax in axes:
        gids = [line.get_gid() for line in ax.get_lines()]
        assert {"curve-ours", "curve-ppo", "curve-bc", "threshold"} <= set(gids)
    assert (tmp_path / f"{experiment}.png").stat().st_size > 0
    assert (tmp_path / f"{experiment}.svg").stat().st_size > 0


def test_methods_of():
    assert methods_of("data-efficiency") == ("ours", "ppo", "bc")


def test_cli_experiment_writes_and_resumes(tmp_path, capsys):
    from goalmap.cli import main

    args = ["experiment", "data-efficiency", "--profile", "quick", "--task", "masspoint-goal",
            "--method", "bc", "--seeds", "0", "1", "--jobs", "1", "--results", str(tmp_path), "--quiet"]
    assert main(args) == 0
    files = sorted((tmp_path / "data-efficiency").glob("*.json"))
    assert len(files) == 2
    stamp = [f.stat().st_mtime_ns for f in files]
    assert main(args) == 0  # a rerun finds both runs finished
    assert stamp == [f.stat().st_mtime_ns for f in files]
    assert "| masspoint-goal | bc | 2 |" in capsys.readouterr().out


def _leaves(d, prefix=()):
    for k, v in d.items():
        if isinstance(v, dict) and v:
            yield from _leaves(v, prefix + (k,))
        else:
            yield prefix + (k,), v


def _changed(value):
    if isinstance(value, bool):
        return not value
    if isinstance(value, (int, float)):
        return value + 1
    if isinstance(value, str):
        return value + "x"
    if value is None:
        return 0
    return (value or []) + [0]


@pytest.mark.parametrize("method", ["ours", "ppo", "bc"])
def test_every_setting_of_a_run_is_in_its_run_id(method):
    import copy

    from goalmap.experiments import Run

    (run,) = plan_runs("data-efficiency", "full", tasks=["masspoint-traj"], methods=[method], seeds=[0])
    assert {"task", "demonstrator"} <= set(run.settings)
    assert {"ours": "follower", "ppo": "ppo", "bc": "bc"}[method] in run.settings
    leaves = list(_leaves(run.settings))
    assert len(leaves) > 20
    for path, value in leaves:
        settings = copy.deepcopy(run.settings)
        node = settings
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = _changed(value)
        other = Run(run.experiment, run.task, run.method, run.seed, run.profile, run.config, settings)
        assert other.run_id != run.run_id, path


def test_a_changed_default_makes_new_runs(monkeypatch):
    from dataclasses import replace

    from goalmap.baselines import ppo
    from goalmap.tasks import profiles

    before = {r.method: r.run_id for r in plan_runs("data-efficiency", "full", tasks=["masspoint-traj"], seeds=[0])}
    full = profiles.PROFILES["full"]
    monkeypatch.setitem(profiles.PROFILES, "full", replace(full, encoders={"gru-autoencoder": {"max_trajectories": 20_000}}))
    monkeypatch.setattr(ppo.PPOConfig, "for_task", classmethod(lambda cls, task: cls(n_epochs=3)))
    after = {r.method: r.run_id for r in plan_runs("data-efficiency", "full", tasks=["masspoint-traj"], seeds=[0])}
    assert after["ours"] != before["ours"] and after["ppo"] != before["ppo"]
    assert after["bc"] == before["bc"]
    (run,) = plan_runs("data-efficiency", "full", tasks=["masspoint-traj"], methods=["ours"], seeds=[0])
    monkeypatch.setitem(profiles.PROFILES, "full", full)
    with pytest.raises(ValueError, match="other settings"):
        execute(run)  # planned under other defaults than the code now has: refused


def test_ppo_tuning_settings_and_rule():
    from goalmap.baselines.ppo import PPOConfig
    from goalmap.experiments.catalog.ppo_tuning import best_setting, ppo_config
    from goalmap.tasks import make_task

    task = make_task("reacher-goal")
    base = PPOConfig.for_task(task)
    assert ppo_config(task, "ppo") == base
    assert ppo_config(task, "ppo-lr-x3").learning_rate == pytest.approx(3 * base.learning_rate)
    quarter = ppo_config(task, "ppo-lr-x3-nsteps-div4")
    assert quarter.n_steps == base.n_steps // 4 and quarter.batch_size <= quarter.n_steps
    assert ppo_config(task, "ppo-ent0.01").ent_coef == 0.01
    with pytest.raises(ValueError, match="method"):
        ppo_config(task, "ppo-lr-x10")
    runs = plan_runs("ppo-tuning", "full", tasks=["reacher-goal"])
    assert sorted({r.seed for r in runs}) == [0, 1]  # the tuning sweep's own seeds

    def rec(method, seed, s50, s100):
        return {"task": "t", "method": method, "seed": seed,
                "curve": [{"steps": 10_000, "score": 0.0}, {"steps": 50_000, "score": s50},
                          {"steps": 100_000, "score": s100}]}

    records = [rec("ppo", 0, 0.30, 0.20), rec("ppo", 1, 0.30, 0.20),
               rec("ppo-lr-x3", 0, 0.10, 0.10), rec("ppo-lr-x3", 1, 0.12, 0.10),
               rec("ppo-ent0.01", 0, 0.05, 0.16), rec("ppo-ent0.01", 1, 0.05, 0.16)]
    picked = best_setting(records)["t"]
    assert picked["best"] == "ppo-lr-x3"  # 0.105 against 0.105 for ppo-ent0.01: tied, the earlier one wins
    assert picked["tied"] == ["ppo-lr-x3", "ppo-ent0.01"]
    assert picked["scores"]["ppo"] == pytest.approx(0.25)


def test_tuned_ppo_settings_are_the_committed_p1_pick():
    from pathlib import Path

    from goalmap.experiments.catalog.ppo_tuning import TUNED, best_setting, ppo_config, tuned_config
    from goalmap.experiments.results import load_results
    from goalmap.tasks import make_task

    p1 = load_results(Path(__file__).resolve().parents[1] / "results", "ppo-tuning")
    assert len(p1) == 48  # 4 tasks x 6 settings x 2 seeds
    assert TUNED == {t: p["best"] for t, p in best_setting(p1).items()}
    task = make_task("reacher-goal")
    assert tuned_config(task) == ppo_config(task, TUNED["reacher-goal"])


def test_full_results_whole_or_by_task(tmp_path, monkeypatch):
    """The book reads committed full runs only when an experiment's (or, by task, a task's) are all there."""
    import goalmap.experiments as gx

    runs = plan_runs("demo-efficiency", "full")
    monkeypatch.setattr(gx, "load_results_file", lambda p: {"path": p.name})
    assert gx.full_results("demo-efficiency", results_dir=tmp_path) is None
    assert gx.full_results("demo-efficiency", results_dir=tmp_path, by_task=True) is None
    mine = [r for r in runs if r.task == "reacher-goal"]
    for r in mine + [r for r in runs if r.task == "masspoint-goal"][:-1]:  # one task whole, one short of a run
        r.path(tmp_path).parent.mkdir(parents=True, exist_ok=True)
        r.path(tmp_path).write_text("{}")
    assert gx.full_results("demo-efficiency", results_dir=tmp_path) is None
    got = gx.full_results("demo-efficiency", results_dir=tmp_path, by_task=True)
    assert [g["path"] for g in got] == [r.path(tmp_path).name for r in mine]
    for r in runs:
        r.path(tmp_path).parent.mkdir(parents=True, exist_ok=True)
        r.path(tmp_path).write_text("{}")
    assert len(gx.full_results("demo-efficiency", results_dir=tmp_path)) == len(runs)
