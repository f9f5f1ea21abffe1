"""The experiment runner: resumable sweeps, atomic results, a schema."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from goalmap.experiments.results import stamp
from goalmap.experiments.runner import Run, SweepError, load_results, run_sweep, validate_result

SCRIPT = textwrap.dedent(
    """
    import sys, time
    from goalmap.experiments.runner import Run, run_sweep

    def fn(run):
        time.sleep(float(run.config["sleep"]))
        return [{"steps": 10 * run.seed, "score": 1.0 / (1 + run.seed)}]

    if __name__ == "__main__":
        runs = [Run("toy", "masspoint-goal", "ours", s, "quick", {"sleep": 0.3}) for s in range(8)]
        run_sweep(runs, fn, results_dir=sys.argv[1], jobs=2, progress=False)
    """
)


def _fn(run):
    return [{"steps": run.seed, "score": 0.5}]


def test_run_id_changes_with_config():
    a = Run("e", "masspoint-goal", "ours", 0, "quick", {"budget": 1})
    b = Run("e", "masspoint-goal", "ours", 0, "quick", {"budget": 2})
    assert a.run_id != b.run_id
    assert a.run_id == Run("e", "masspoint-goal", "ours", 0, "quick", {"budget": 1}).run_id
    assert a.run_id.startswith("masspoint-goal-ours-s0-")


def test_sweep_writes_valid_results_and_skips_finished(tmp_path):
    runs = [Run("toy", "reacher-goal", "bc", s, "quick", {}) for s in range(3)]
    run_sweep(runs, _fn, results_dir=tmp_path, jobs=1, progress=False)
    results = load_results(tmp_path, "toy")
    assert sorted(r["seed"] for r in results) == [0, 1, 2]
    mtimes = [r.path(tmp_path).stat().st_mtime_ns for r in runs]
    run_sweep(runs, _fn, results_dir=tmp_path, jobs=1, progress=False)  # nothing to do
    assert mtimes == [r.path(tmp_path).stat().st_mtime_ns for r in runs]


def test_killed_sweep_resumes_without_loss_or_duplicates(tmp_path):
    script = tmp_path / "sweep.py"
    script.write_text(SCRIPT)
    out = tmp_path / "results"
    # its own process group, so that the kill takes the sweep's workers too
    proc = subprocess.Popen([sys.executable, str(script), str(out)], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline and len(list(out.glob("toy/*.json"))) < 2:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.name: p.read_text() for p in out.glob("toy/*.json")}
    assert 2 <= len(before) < 8, "the sweep should have been killed midway"
    subprocess.run([sys.executable, str(script), str(out)], check=True)
    after = {p.name: p.read_text() for p in out.glob("toy/*.json")}
    assert len(after) == 8
    assert all(after[name] == text for name, text in before.items())  # finished runs untouched
    seeds = sorted(json.loads(t)["seed"] for t in after.values())
    assert seeds == list(range(8))


GOOD = stamp({"experiment": "e", "task": "t", "method": "m", "seed": 0, "profile": "quick", "config": {},
              "curve": [{"steps": 1, "score": 0.1, "scores": [0.1]}], "goalmap_version": "0", "wall_time_s": 1.0,
              "run_id": Run("e", "t", "m", 0, "quick", {}).run_id})


@pytest.mark.parametrize("broken, why", [
    ({}, "missing"), ({"curve": "x"}, "curve"), ({"seed": True}, "seed"), ({"curve": [{"steps": 1}]}, "score"),
    ({"curve": []}, "empty"), ({"curve": [{"steps": 1, "score": float("nan")}]}, "finite"),
    ({"curve": [{"steps": 1, "score": 0.1, "scores": [0.1, float("inf")]}]}, "finite"),
    ({"task": "other"}, "run id"), ({"config": {"budget": 2}}, "run id"), ({"provenance": "x"}, "provenance"),
    ({"curve": [{"steps": 1, "score": 0.001, "scores": [0.001]}]}, "does not match its digest"),
    ({"wall_time_s": 2.0}, "does not match its digest"), ({"digest": None}, "no digest"),
])
def test_schema_rejects_bad_records(broken, why):
    validate_result(dict(GOOD))
    bad = dict(GOOD) if broken else {}
    bad.update(broken)
    with pytest.raises(ValueError, match=why):
        validate_result(bad)


def test_a_bad_file_is_named_and_moved_aside_then_rerun(tmp_path):
    runs = [Run("toy", "reacher-goal", "bc", s, "quick", {}) for s in range(3)]
    run_sweep(runs, _fn, results_dir=tmp_path, jobs=1, progress=False)
    path = runs[1].path(tmp_path)
    good = path.read_text()
    path.write_text(good[: len(good) // 2])  # truncated
    with pytest.raises(ValueError, match=path.name):
        load_results(tmp_path, "toy")
    with pytest.warns(UserWarning, match="to be run again"):
        run_sweep(runs, _fn, results_dir=tmp_path, jobs=1, progress=False)
    assert json.loads(path.read_text())["curve"] == json.loads(good)["curve"]  # recomputed
    assert path.with_name(path.name + ".corrupt").exists()  # the bad file, kept aside
    edited = json.loads(good)
    edited["curve"][0]["score"] = 0.001  # a number edited by hand, in valid JSON
    path.write_text(json.dumps(edited))
    with pytest.raises(ValueError, match="does not match its digest"):
        load_results(tmp_path, "toy")
    with pytest.warns(UserWarning, match="to be run again"):  # not skipped as finished: recomputed
        run_sweep(runs, _fn, results_dir=tmp_path, jobs=1, progress=False)
    assert json.loads(path.read_text())["curve"] == json.loads(good)["curve"]
    edited = json.loads(good)
    edited["task"] = "masspoint-goal"  # filed under another run
    path.write_text(json.dumps(edited))
    with pytest.raises(ValueError, match="run id"):
        load_results(tmp_path, "toy")


def test_duplicate_runs_run_once(tmp_path):
    from goalmap.experiments import plan_runs

    with pytest.warns(UserWarning, match="seed 0 given more than once"):
        runs = plan_runs("data-efficiency", "quick", tasks=["masspoint-goal"], methods=["bc"], seeds=[0, 0])
    assert len(runs) == 1
    with pytest.warns(UserWarning, match="listed twice"):
        paths = run_sweep(runs * 2, _fn, results_dir=tmp_path, jobs=1, progress=False)
    assert len(paths) == 1


def test_results_record_their_provenance(tmp_path):
    (path,) = run_sweep([Run("toy", "reacher-goal", "bc", 0, "quick", {})], _fn, results_dir=tmp_path, jobs=1,
                        progress=False)
    prov = json.loads(path.read_text())["provenance"]
    assert len(prov["code_hash"]) == 12 and prov["python"] and prov["cpu"] and prov["torch_threads"] >= 1
    assert {"numpy", "torch", "mujoco", "gymnasium", "stable-baselines3"} <= set(prov["versions"])
    assert all(prov["versions"][k] for k in ("numpy", "torch", "mujoco", "gymnasium", "stable-baselines3"))


def _session_processes(sid: int) -> list[int]:
    """Processes of the session ``sid`` still alive (read from /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == sid and fields[0] != "Z":  # session id; zombies do not count
            out.append(int(stat.parent.name))
    return out


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_killing_the_sweep_leaves_no_worker_behind(tmp_path):
    script = tmp_path / "sweep.py"
    script.write_text(SCRIPT)
    out = tmp_path / "results"
    proc = subprocess.Popen([sys.executable, str(script), str(out)], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline and len(list(out.glob("toy/*.json"))) < 2:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)  # the parent only: its workers must not outlive it
    proc.wait()
    deadline = time.time() + 10
    while time.time() < deadline and _session_processes(proc.pid):
        time.sleep(0.1)
    assert not _session_processes(proc.pid), "workers outlived the sweep"
    before = len(list(out.glob("toy/*.json")))
    subprocess.run([sys.executable, str(script), str(out)], check=True)
    after = {p.name: json.loads(p.read_text()) for p in out.glob("toy/*.json")}
    assert before < 8 and sorted(r["seed"] for r in after.values()) == list(range(8))
    assert not list(out.glob("toy/*.claim"))


CONCURRENT = textwrap.dedent(
    """
    import os, sys, time
    from goalmap.experiments.runner import Run, run_sweep

    def fn(run):
        with open(os.path.join(sys.argv[2], f"{run.seed}-{os.getpid()}"), "w"):
            pass
        time.sleep(0.4)
        return [{"steps": run.seed, "score": 0.5}]

    if __name__ == "__main__":
        runs = [Run("toy", "masspoint-goal", "ours", s, "quick", {}) for s in range(8)]
        run_sweep(runs, fn, results_dir=sys.argv[1], jobs=1, progress=False)
    """
)


def test_two_sweeps_on_one_folder_share_the_work(tmp_path):
    script, out, log = tmp_path / "sweep.py", tmp_path / "results", tmp_path / "log"
    script.write_text(CONCURRENT)
    log.mkdir()
    procs = [subprocess.Popen([sys.executable, str(script), str(out), str(log)]) for _ in range(2)]
    assert all(p.wait(timeout=120) == 0 for p in procs)
    executions = sorted(p.name for p in log.iterdir())
    seeds = sorted(int(name.split("-")[0]) for name in executions)
    assert seeds == list(range(8)), executions  # every run once, between the two
    assert len({name.split("-")[1] for name in executions}) == 2  # and both did some
    assert len(list(out.glob("toy/*.json"))) == 8 and not list(out.glob("toy/*.claim"))


def _fails_for_seed_1(run):
    if run.seed == 1:
        raise RuntimeError("seed 1 fails on purpose")
    return [{"steps": run.seed, "score": 0.5}]


@pytest.mark.parametrize("jobs", [1, 2])
def test_locally_too_a_failing_run_is_reported_and_the_others_finish(tmp_path, jobs, capsys):
    runs = [Run("toy", "reacher-goal", "bc", s, "quick", {}) for s in range(3)]
    with pytest.raises(SweepError, match=runs[1].run_id) as info:
        run_sweep(runs, _fails_for_seed_1, results_dir=tmp_path, jobs=jobs, progress=False)
    assert list(info.value.failures) == [runs[1].run_id]
    assert "seed 1 fails on purpose" in info.value.failures[runs[1].run_id]
    assert runs[1].run_id in capsys.readouterr().err
    assert runs[0].path(tmp_path).exists() and runs[2].path(tmp_path).exists()
    assert not runs[1].path(tmp_path).exists() and not list(tmp_path.glob("toy/*.claim"))


SLOW = textwrap.dedent(
    """
    import sys, time
    from goalmap.experiments.runner import Run, run_sweep

    def fn(run):
        time.sleep(float(run.config["sleep"]))
        return [{"steps": run.seed, "score": 0.5}]

    if __name__ == "__main__":
        runs = [Run("toy", "masspoint-goal", "ours", s, "quick", {"sleep": 0.2 if s < 2 else 40}) for s in range(4)]
        run_sweep(runs, fn, results_dir=sys.argv[1], jobs=2, progress=False)
    """
)


def _as_a_foreground_job(block_sigterm: bool):
    """The child's signals as a terminal's foreground job has them: SIGINT at its default (a shell that starts a
    job in the background without job control leaves it ignored, and Python then installs no Ctrl-C handler),
    SIGTERM blocked if asked, as a launcher's mask can leave it."""
    def start():
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        if block_sigterm:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})
    return start


@pytest.mark.parametrize("signum, blocked", [(signal.SIGINT, False), (signal.SIGTERM, False),
                                             (signal.SIGTERM, True)])
def test_a_signal_to_the_sweep_alone_stops_its_workers_at_once_and_keeps_its_results(tmp_path, signum, blocked):
    """Probe 6: before, SIGINT to the parent waited for the runs in flight (29 s with 40-s runs).

    ``blocked``: the sweep starts with SIGTERM blocked, as a launcher's mask can leave it (a mask survives
    ``exec``); before the sweep unblocked it, SIGTERM waited for the runs in flight (41 s)."""
    script = tmp_path / "sweep.py"
    script.write_text(SLOW)
    out = tmp_path / "results"
    proc = subprocess.Popen([sys.executable, str(script), str(out)], start_new_session=True,
                            preexec_fn=_as_a_foreground_job(blocked),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 60  # until the two quick runs are written and the two long ones are in flight
    while time.time() < deadline and (len(list(out.glob("toy/*.claim"))) < 2
                                      or len(list(out.glob("toy/*.json"))) < 2):
        time.sleep(0.05)
    time.sleep(1.0)  # the long runs submitted: the sweep waits on them
    os.kill(proc.pid, signum)  # the parent only, as a supervisor sends it
    t0 = time.time()
    proc.wait(timeout=60)
    stopped = time.time() - t0
    assert stopped < 10, f"the sweep took {stopped:.1f} s to stop"
    deadline = time.time() + 10
    while time.time() < deadline and _session_processes(proc.pid):
        time.sleep(0.1)
    assert not _session_processes(proc.pid), "workers outlived the sweep"
    assert sorted(json.loads(p.read_text())["seed"] for p in out.glob("toy/*.json")) == [0, 1]  # kept
    assert not list(out.glob("toy/*.claim"))  # the next sweep takes the others up


def test_the_command_line_stops_on_ctrl_c_with_one_line(monkeypatch, capsys):
    from goalmap import cli

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setitem(cli.COMMANDS, "report", (cli.COMMANDS["report"][0], interrupted))
    assert cli.main(["report"]) == 130
    err = capsys.readouterr().err
    assert "stopped" in err and "resumes" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_the_committed_results_are_written_only_from_a_clean_commit(tmp_path, monkeypatch):
    from goalmap.experiments import PROJECT_ROOT
    from goalmap.experiments import results as results_mod

    called = []

    def fn(run):
        called.append(run.run_id)
        return _fn(run)

    monkeypatch.setattr(results_mod, "_STARTUP", {"code_hash": "0" * 12, "git_commit": "e2a2159+changes"})
    run = Run("toy-dirty", "reacher-goal", "bc", 0, "quick", {})
    with pytest.raises(ValueError, match="results_dir .*uncommitted changes .*e2a2159\\+changes"):
        run_sweep([run], fn, results_dir=PROJECT_ROOT / "results", jobs=1, progress=False)
    assert called == [] and not run.path(PROJECT_ROOT / "results").exists()
    # elsewhere it writes, and the file names the code it came from
    (path,) = run_sweep([run], fn, results_dir=tmp_path / "a", jobs=1, progress=False)
    assert json.loads(path.read_text())["provenance"]["git_commit"] == "e2a2159+changes"
    # and into the committed folder when told (a stand-in for it here)
    from goalmap.experiments import runner

    monkeypatch.setattr(runner, "_is_project_results", lambda d: True)
    with pytest.raises(ValueError, match="allow_dirty"):
        run_sweep([run], fn, results_dir=tmp_path / "b", jobs=1, progress=False)
    (path,) = run_sweep([run], fn, results_dir=tmp_path / "b", jobs=1, progress=False, allow_dirty=True)
    assert json.loads(path.read_text())["provenance"]["git_commit"] == "e2a2159+changes"


def test_every_planned_run_records_the_variant_settings_it_runs_with():
    """A run of a variant of the method records the fields the variant sets (E4's sigma among them), so that
    its recorded settings rebuild it, and two variants that run differently never share settings."""
    from goalmap.experiments import plan_runs
    from goalmap.experiments.registry import experiment_names
    from goalmap.method.variants import VARIANTS

    seen = 0
    for name in experiment_names():
        for run in plan_runs(name, "full", seeds=[0]):
            variant = VARIANTS.get(run.method)
            if variant is None or "exploration" not in run.settings:
                continue
            for field, value in variant.exploration.items():
                assert run.settings["exploration"][field] == value, (name, run.method, field)
            seen += 1
    assert seen > 0
    noise = {r.method: r.settings["exploration"]["noise"] for r in plan_runs("noise-ablation", "full", seeds=[0],
                                                                            tasks=["masspoint-goal"])}
    assert noise == {"ours-sigma0.01": 0.01, "ours-sigma0.1": 0.1, "ours-sigma0.5": 0.5}


def test_goalmap_jobs_sets_the_runs_at_a_time_of_a_sweep_not_told(monkeypatch, tmp_path):
    from goalmap.experiments.backends import JOBS_ENV, InlineBackend, default_jobs, make_backend

    monkeypatch.delenv(JOBS_ENV, raising=False)
    assert default_jobs() == (os.cpu_count() or 1)
    monkeypatch.setenv(JOBS_ENV, "1")  # as the test suite runs: its workers already fill the cores
    assert isinstance(make_backend("local", None, tmp_path), InlineBackend)
    monkeypatch.setenv(JOBS_ENV, "3")
    backend = make_backend("local", 1, tmp_path)  # told: as told
    assert isinstance(backend, InlineBackend) and default_jobs() == 3
    for bad in ("0", "-2", "two", "1.5"):
        monkeypatch.setenv(JOBS_ENV, bad)
        with pytest.raises(ValueError, match=JOBS_ENV):
            make_backend("local", None, tmp_path)
