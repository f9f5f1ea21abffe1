"""The sweep on Ray: the same results as the local backend, workers killed and retried, drivers killed and resumed.

A Ray cluster of 2 CPUs is started on 127.0.0.1 for this module (``ray start
--head``, in its own temporary folder) and stopped at its end. The tests run
in one xdist group: one cluster, one test at a time.
"""

import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import pytest

from goalmap.experiments import execute, plan_runs
from goalmap.experiments.backends import make_backend
from goalmap.experiments.runner import Run, run_sweep

ray = pytest.importorskip("ray", reason="the [cluster] extra (make setup installs it)")
pytestmark = pytest.mark.xdist_group("ray")

#: Keys of a result that say how and where it ran, not what it measured.
CIRCUMSTANCES = {"wall_time_s", "phases", "provenance", "fit_cache", "digest"}  # the digest covers the times too


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _processes_mentioning(text: str) -> list[int]:
    out = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if text.encode() in cmdline.read_bytes():
                out.append(int(cmdline.parent.name))
        except OSError:
            pass
    return out


@pytest.fixture(scope="module")
def cluster():
    """The address of a 2-CPU Ray cluster on 127.0.0.1, for this module."""
    temp = tempfile.mkdtemp(prefix="gm-ray-", dir="/tmp")  # short: Ray's socket paths live inside it
    # Ray starts clusters with token authentication: a token of this cluster's own, for the head, this
    # process and the drivers it starts (they inherit the environment)
    token = Path(temp) / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    auth = {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN_PATH": str(token)}
    saved = {k: os.environ.get(k) for k in auth}
    os.environ.update(auth)
    port = _free_port()
    ray_cli = Path(sys.executable).with_name("ray")
    head = subprocess.Popen([str(ray_cli), "start", "--head", "--block", "--node-ip-address=127.0.0.1",
                             f"--port={port}", "--num-cpus=2", "--include-dashboard=false",
                             "--disable-usage-stats", f"--temp-dir={temp}"],
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    address = f"127.0.0.1:{port}"
    deadline = time.time() + 60
    while time.time() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            assert head.poll() is None, "ray start failed"
            time.sleep(0.2)
    time.sleep(1.0)  # the raylet registers a moment after the GCS listens
    yield address
    head.send_signal(signal.SIGTERM)  # `ray start --block` stops its processes on SIGTERM
    try:
        head.wait(timeout=30)
    except subprocess.TimeoutExpired:
        head.kill()
    for pid in _processes_mentioning(temp):  # whatever outlived it
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def _what_was_measured(path: Path) -> dict:
    record = json.loads(path.read_text())
    return {k: v for k, v in record.items() if k not in CIRCUMSTANCES}


def test_a_quick_sweep_on_the_cluster_gives_the_local_backends_results(cluster, tmp_path):
    runs = plan_runs("data-efficiency", "quick", tasks=["masspoint-goal"], seeds=[0])  # ours, PPO and BC
    local = run_sweep(runs, execute, results_dir=tmp_path / "local", jobs=2, progress=False)
    on_ray = run_sweep(runs, execute, results_dir=tmp_path / "ray", backend="ray", address=cluster,
                       progress=False)
    assert [p.name for p in local] == [p.name for p in on_ray]
    for a, b in zip(local, on_ray):
        assert _what_was_measured(a) == _what_was_measured(b), a.name  # the same curves, bit for bit
    assert not ray.is_initialized()  # the sweep left the cluster, and left it running
    assert _processes_mentioning(cluster.split(":")[1])


SWEEP = textwrap.dedent(
    """
    import json, os, sys, time
    from pathlib import Path
    from goalmap.experiments.runner import Run, SweepError, run_sweep

    LOG = Path(sys.argv[2])

    def fn(run):  # sent to the workers by value (this is __main__)
        with open(LOG / f"{run.seed}.pids", "a") as f:
            f.write(f"{os.getpid()}\\n")
        if run.seed == int(run.config["victim"]) and not (LOG / "killed").exists():
            time.sleep(120)  # until the test kills this worker
        if run.seed == int(run.config["raises"]):
            raise RuntimeError(f"seed {run.seed} fails on purpose")
        time.sleep(float(run.config["sleep"]))
        return [{"steps": 10 * run.seed, "score": 1.0 / (1 + run.seed)}]

    if __name__ == "__main__":
        cfg = json.loads(sys.argv[4])
        runs = [Run("toy", "masspoint-goal", "ours", s, "quick", cfg) for s in range(int(sys.argv[5]))]
        try:
            run_sweep(runs, fn, results_dir=sys.argv[1], backend="ray", address=sys.argv[3], progress=False)
        except SweepError as exc:
            print(json.dumps(exc.failures))
            sys.exit(3)
    """
)


def _start_sweep(tmp_path, address, *, runs, victim=-1, raises=-1, sleep=0.0, **popen):
    script, out, log = tmp_path / "sweep.py", tmp_path / "results", tmp_path / "log"
    script.write_text(SWEEP)
    log.mkdir(exist_ok=True)
    cfg = json.dumps({"victim": victim, "raises": raises, "sleep": sleep})
    return subprocess.Popen([sys.executable, str(script), str(out), str(log), address, cfg, str(runs)],
                            start_new_session=True, **popen), out, log


def _wait_for(check, timeout=90.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if check():
            return
        time.sleep(0.05)
    raise AssertionError("timed out")


def test_a_killed_worker_is_retried_and_a_failing_run_is_reported(cluster, tmp_path):
    proc, out, log = _start_sweep(tmp_path, cluster, runs=4, victim=0, raises=3, stdout=subprocess.PIPE,
                                  text=True)
    _wait_for(lambda: (log / "0.pids").exists() and (log / "0.pids").read_text().strip())
    victim = int((log / "0.pids").read_text().split()[0])
    (log / "killed").touch()  # the retried run goes through
    os.kill(victim, signal.SIGKILL)  # the worker dies mid-run
    stdout, _ = proc.communicate(timeout=120)
    assert proc.returncode == 3, stdout  # the sweep ended, naming its failure
    failures = json.loads(stdout.strip().splitlines()[-1])
    failed = Run("toy", "masspoint-goal", "ours", 3, "quick", {"victim": 0, "raises": 3, "sleep": 0.0}).run_id
    assert list(failures) == [failed]
    assert "seed 3 fails on purpose" in failures[failed] and "Traceback" in failures[failed]
    assert len((log / "0.pids").read_text().split()) == 2  # killed once, run again by Ray
    assert all(len((log / f"{s}.pids").read_text().split()) == 1 for s in (1, 2, 3))
    results = sorted(json.loads(p.read_text())["seed"] for p in out.glob("toy/*.json"))
    assert results == [0, 1, 2]  # every run that succeeded, once; the failed one not at all
    assert not list(out.glob("toy/*.claim")) and not list(out.glob("toy/*.tmp*"))


def test_a_driver_killed_mid_sweep_leaves_whole_files_and_a_rerun_resumes(cluster, tmp_path):
    proc, out, log = _start_sweep(tmp_path, cluster, runs=8, sleep=0.4)
    _wait_for(lambda: len(list(out.glob("toy/*.json"))) >= 2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.name: p.read_text() for p in out.glob("toy/*.json")}
    assert 2 <= len(before) < 8, "the sweep should have been killed midway"
    assert all(json.loads(t)["curve"] for t in before.values())  # each file whole
    again, _, _ = _start_sweep(tmp_path, cluster, runs=8, sleep=0.4)
    assert again.wait(timeout=120) == 0
    after = {p.name: p.read_text() for p in out.glob("toy/*.json")}
    assert sorted(json.loads(t)["seed"] for t in after.values()) == list(range(8))
    assert all(after[name] == text for name, text in before.items())  # finished runs untouched
    assert not list(out.glob("toy/*.claim"))


def test_bad_ray_settings_are_refused_by_name(cluster):
    with pytest.raises(ValueError, match="cpus_per_run"):
        make_backend("ray", None, None, address=cluster, cpus_per_run=0)
    with pytest.raises(ValueError, match="cpus_per_run=4 is more than the cluster's 2 CPUs"):
        make_backend("ray", None, None, address=cluster, cpus_per_run=4)
    assert not ray.is_initialized()


def test_without_ray_the_backend_names_the_extra(monkeypatch, tmp_path, capsys):
    from goalmap.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)  # as if it were not installed
    with pytest.raises(ImportError, match=r"pip install -e '\.\[cluster\]'"):
        make_backend("ray", 2, None)
    code = main(["experiment", "data-efficiency", "--task", "masspoint-goal", "--method", "bc", "--seeds", "0",
                 "--results", str(tmp_path), "--backend", "ray", "--quiet"])
    assert code == 2 and "pip install -e '.[cluster]'" in capsys.readouterr().err
    assert not list(tmp_path.glob("*/*.json"))


def test_local_backend_settings_are_checked(tmp_path, capsys):
    from goalmap.cli import main

    with pytest.raises(ValueError, match="backend must be one of"):
        make_backend("slurm", 2, None)
    code = main(["experiment", "data-efficiency", "--results", str(tmp_path), "--address", "127.0.0.1:1"])
    assert code == 2 and "--backend ray" in capsys.readouterr().err


def test_the_command_line_runs_a_sweep_on_the_cluster(cluster, tmp_path, capsys):
    from goalmap.cli import main

    code = main(["experiment", "data-efficiency", "--task", "masspoint-goal", "--method", "bc", "--seeds", "0",
                 "--results", str(tmp_path), "--backend", "ray", "--address", cluster, "--quiet"])
    assert code == 0, capsys.readouterr().err
    (path,) = tmp_path.glob("data-efficiency/*.json")
    (run,) = plan_runs("data-efficiency", "quick", tasks=["masspoint-goal"], methods=["bc"], seeds=[0])
    assert path == run.path(tmp_path) and json.loads(path.read_text())["curve"]
    assert "masspoint-goal" in capsys.readouterr().out  # the steps-to-threshold table of what it holds


def test_an_address_where_nothing_answers_fails_fast_naming_it(tmp_path, capsys):
    """Probe 2: before, ``--backend ray --address 127.0.0.1:9`` hung for minutes."""
    import time

    from goalmap.cli import main

    t0 = time.monotonic()
    code = main(["experiment", "data-efficiency", "--task", "masspoint-goal", "--method", "bc", "--seeds", "0",
                 "--results", str(tmp_path), "--backend", "ray", "--address", "127.0.0.1:9", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "--address 127.0.0.1:9" in err and "no Ray cluster answers" in err
    assert time.monotonic() - t0 < 60 and not ray.is_initialized()
    assert not list(tmp_path.glob("*/*.json"))
    with pytest.raises(ValueError, match="host:port"):
        make_backend("ray", None, None, address="nowhere")
