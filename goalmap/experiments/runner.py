"""Run experiment sweeps: resumable, one worker process per run, safe to interrupt or to share.

- **Resumable.** A finished run is its results file (:mod:`goalmap.experiments.results`);
  a rerun of the sweep skips the runs whose file is there and valid. A file
  that fails validation is moved aside (``*.corrupt``) and run again.
- **No orphans.** With ``jobs > 1`` the runs go to worker processes that end
  when the sweep's process ends, however it ends (``kill -9`` included): the
  kernel signals them (``PR_SET_PDEATHSIG`` on Linux) and each also watches
  its parent.
- **Anywhere.** The runs execute in this process, in local worker processes
  or as Ray tasks on a cluster (``backend="ray"``,
  :mod:`goalmap.experiments.backends`); this process alone writes the
  results, each atomically, so the workers need no shared filesystem.
- **Failures are the run's.** A run that raises is reported with its run id
  and traceback, the sweep goes on with the others, and :class:`SweepError`
  names the failed runs at the end; a rerun tries them again.
- **Shared.** Before running a run, a sweep claims it with a lock file beside
  its result (``<run-id>.json.claim``, created exclusively, holding the owner's
  host and process id, refreshed while it runs). Two sweeps on one directory
  split the work: each skips what the other has claimed, then waits for it.
  A claim whose owner has died (same host: its process is gone; another
  host: no refresh for :data:`STALE_AFTER` seconds) is taken over.
- **No duplicates.** Runs are deduplicated by run id, with a warning.
- **Shared fits.** The runs of a sweep share their fits through a
  content-addressed cache in ``<results>/.fit-cache`` (:mod:`goalmap.core.fit_cache`):
  a follower fitted on the same bytes with the same settings and seed by an
  earlier run (Experiment 4's ``sigma = 0.1`` is Experiment 1's follower
  again) is read back, bit for bit, not fitted again. A record's
  ``fit_cache`` field counts the fits it found done; ``cache=False`` (the
  command line's ``--no-fit-cache``) fits everything.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import Callable

import numpy as np

from goalmap.core.checks import check_seed
from goalmap.core.io import write_json_atomic
from goalmap.envs import load_optional
from goalmap.experiments.registry import config_dict, config_from_dict, get_experiment
from goalmap.experiments.results import (
    RESULT_KEYS,
    Run,
    code_provenance,
    load_results,
    quarantine,
    read_result,
    validate_result,
)

__all__ = ["RESULT_KEYS", "Run", "SweepError", "execute", "load_results", "plan_runs", "run_sweep", "validate_result"]

#: Seconds without a refresh after which a claim from another host counts as abandoned.
STALE_AFTER = 600.0
#: Seconds between two looks at the work of other sweeps (and two refreshes of our claims).
POLL = 0.5


# -- claims -------------------------------------------------------------------------------

def _claim_path(run: Run, results_dir) -> Path:
    return run.path(results_dir).with_suffix(".json.claim")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _stale(path: Path) -> bool:
    """Whether the claim at ``path`` is abandoned (its owner died), or unreadable."""
    try:
        owner = json.loads(path.read_text())
        host, pid = owner["host"], int(owner["pid"])
    except (OSError, ValueError, KeyError, TypeError):
        try:  # half-written by a dying owner, or gone: judge by its age
            return time.time() - path.stat().st_mtime > 5.0
        except OSError:
            return True
    if host == socket.gethostname():
        return not _alive(pid)
    try:
        return time.time() - path.stat().st_mtime > STALE_AFTER
    except OSError:
        return True


def try_claim(run: Run, results_dir) -> bool:
    """Claim ``run`` for this process: True if it is now ours, False if another live sweep holds it."""
    path = _claim_path(run, results_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            if not _stale(path):
                return False
            try:
                path.unlink()  # take over an abandoned claim
            except FileNotFoundError:
                pass
            continue
        with os.fdopen(fd, "w") as f:
            json.dump({"host": socket.gethostname(), "pid": os.getpid(), "time": time.time()}, f)
        return True
    return False


def release(run: Run, results_dir) -> None:
    """Drop our claim on ``run``."""
    _claim_path(run, results_dir).unlink(missing_ok=True)


def _refresh(runs, results_dir) -> None:
    now = time.time()
    for r in runs:
        try:
            os.utime(_claim_path(r, results_dir), (now, now))
        except OSError:
            pass


# -- the sweep ----------------------------------------------------------------------------

def _dedupe(runs: list[Run]) -> list[Run]:
    seen, out = set(), []
    for r in runs:
        if r.run_id in seen:
            warnings.warn(f"run {r.run_id} ({r.experiment}) is listed twice: it runs once", stacklevel=3)
            continue
        seen.add(r.run_id)
        out.append(r)
    return out


def finished(run: Run, results_dir) -> bool:
    """Whether ``run`` has a valid result; a file that fails validation is moved aside (and ``False``)."""
    path = run.path(results_dir)
    if not path.exists():
        return False
    try:
        read_result(path, run)
    except ValueError as exc:
        moved = quarantine(path)
        warnings.warn(f"{exc}; moved to {moved.name}, to be run again", stacklevel=2)
        return False
    return True


class SweepError(RuntimeError):
    """Some runs of a sweep failed (the others finished): ``failures`` maps each one's run id to its traceback."""

    def __init__(self, failures: dict):
        self.failures = dict(failures)
        super().__init__(f"{len(failures)} run(s) failed: {', '.join(failures)} (their tracebacks were printed; "
                         f"the others finished, and a rerun of the sweep tries the failed ones again)")


def _is_project_results(results_dir) -> bool:
    """Whether ``results_dir`` is the project's own ``results/`` (the committed one)."""
    root = Path(__file__).resolve().parents[2]  # the checkout this code runs from
    try:
        return Path(results_dir).resolve() == (root / "results").resolve()
    except OSError:
        return False


def run_sweep(runs: list[Run], fn: Callable[[Run], list], *, results_dir="results", jobs: int | None = None,
              progress: bool = True, weights: dict | None = None, cache: bool = True, backend: str = "local",
              address: str | None = None, cpus_per_run: int = 1, max_retries: int = 3,
              start_method: str | None = None, allow_dirty: bool = False) -> list[Path]:
    """Execute every run of ``runs`` not yet finished, ``jobs`` at a time (see the module docstring).

    ``fn(run)`` returns the run's curve (a list of ``{"steps", "score", ...}``
    points) and must be a module-level function (it is sent to the workers).
    With ``jobs=1`` the runs execute in this process, one after the other.
    ``weights`` (optional, ``{run_id: estimated seconds}``, see
    :mod:`goalmap.experiments.cost`) makes the progress bar count estimated
    seconds of compute, so that its time left weighs long runs as such.
    ``cache``: share fits between runs (the module docstring).
    ``backend``: ``"local"`` (worker processes here) or ``"ray"`` (one Ray task
    per run, on the cluster at ``address`` or ``RAY_ADDRESS``, ``cpus_per_run``
    CPUs each, a task whose worker dies retried up to ``max_retries`` times;
    :mod:`goalmap.experiments.backends`); ``start_method``: how local workers start (``"fork"``,
    ``"spawn"``, ``"forkserver"``; default the platform's); every worker imports the modules that
    registered records (:mod:`goalmap.core.plugins`). Whatever the backend, this process
    writes every result. Into the project's own ``results/`` it writes only from a clean commit: with
    uncommitted changes to ``goalmap/`` it refuses before any run (``ValueError``), unless
    ``allow_dirty`` (the files then name the commit with ``+changes``, and the report lists them). A run that raises is reported with its run id and
    traceback and the others go on; :class:`SweepError` is raised at the end.
    Returns the paths of all the sweep's results, finished before or now.
    """
    from tqdm import tqdm

    from goalmap.experiments.backends import FIT_CACHE, make_backend

    runs = _dedupe(list(runs))
    results_dir = Path(results_dir)
    pending = [r for r in runs if not finished(r, results_dir)]
    cache_dir = str(results_dir / FIT_CACHE) if cache else None
    if not pending:
        return [r.path(results_dir) for r in runs]
    start = code_provenance()  # the code this sweep runs: read now, before any run (its workers inherit it)
    if not allow_dirty and _is_project_results(results_dir) and str(start["git_commit"]).endswith("+changes"):
        raise ValueError(f"results_dir {str(results_dir)!r} is the project's committed results, and goalmap/ has "
                         f"uncommitted changes ({start['git_commit']}): commit them first, so that every result "
                         "names the code that made it, or pass allow_dirty=True (--allow-dirty)")
    pool = make_backend(backend, jobs, cache_dir, address=address, cpus_per_run=cpus_per_run,
                        max_retries=max_retries, start_method=start_method)
    if weights and not any(w is not None for w in weights.values()):
        weights = None  # nothing measured: count runs
    if weights:
        known = [w for w in weights.values() if w is not None]
        fill = float(np.mean(known)) if known else 1.0
        weight = {r.run_id: float(weights.get(r.run_id) or fill) for r in runs}
        todo = sum(weight[r.run_id] for r in pending)
        bar = tqdm(total=round(todo), desc=f"{len(pending)} runs", unit="s of compute", disable=not progress)
    else:
        weight = {r.run_id: 1 for r in runs}
        bar = tqdm(total=len(runs), initial=len(runs) - len(pending), desc="runs", disable=not progress)
    pending_ids = {r.run_id for r in pending}

    def tick(r):
        if weights and r.run_id not in pending_ids:
            return
        bar.update(round(weight[r.run_id]) if weights else 1)

    running: dict = {}  # run id -> run, submitted and not yet back
    failures: dict = {}
    aborted = True  # until the loop ends by itself: an interrupt (Ctrl-C, SIGTERM) stops the workers at once
    previous = _stop_on_sigterm()
    try:
        while pending or running:
            # claim and start what is free, up to the backend's slots
            for r in list(pending):
                if len(running) >= pool.slots:
                    break
                if finished(r, results_dir):  # another sweep finished it
                    pending.remove(r)
                    tick(r)
                    continue
                if not try_claim(r, results_dir):
                    continue  # another sweep has it
                pending.remove(r)
                if finished(r, results_dir):  # finished between our look and our claim
                    release(r, results_dir)
                    tick(r)
                    continue
                running[r.run_id] = r
                pool.submit(r, fn)
            for r, record, error in pool.wait(POLL if running else 0.0):
                running.pop(r.run_id)
                try:
                    if record is not None:
                        write_json_atomic(r.path(results_dir), record)  # stamped with its digest
                    else:
                        failures[r.run_id] = error
                        tqdm.write(f"run {r.run_id} ({r.experiment}, {r.task}, {r.method}, seed {r.seed}) "
                                   f"failed:\n{error}", file=sys.stderr)
                finally:
                    release(r, results_dir)
                tick(r)
            _refresh(running.values(), results_dir)
            if pending and not running:  # all that is left is claimed by other sweeps: wait for them
                time.sleep(POLL)
        aborted = False
    finally:
        pool.close(abort=aborted)
        for r in running.values():
            release(r, results_dir)
        bar.close()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    if failures:
        raise SweepError(failures)
    return [r.path(results_dir) for r in runs]


def _interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def _stop_on_sigterm():
    """In the main thread: SIGTERM stops the sweep as Ctrl-C does (its workers at once, its results kept);
    returns the handler it replaced (``None`` elsewhere)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    previous = signal.signal(signal.SIGTERM, _interrupt)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})  # a mask inherited from a launcher would hold it
    return previous


def _unique(values, what: str) -> tuple:
    """``values`` without repeats (a repeat is dropped with a warning)."""
    out = tuple(dict.fromkeys(values))
    if len(out) < len(tuple(values)):
        dup = sorted({str(v) for v in values if list(values).count(v) > 1})
        warnings.warn(f"{what} {', '.join(dup)} given more than once: each runs once", stacklevel=3)
    return out


def plan_runs(name: str, profile: str, *, tasks=None, methods=None, seeds=None) -> list[Run]:
    """Every run of experiment ``name`` on ``profile`` (optionally narrowed to some tasks, methods, seeds)."""
    from goalmap.tasks.profiles import get_profile

    exp = get_experiment(name)
    tasks = _unique(tasks or exp.task_names(profile), "task")
    methods = _unique(methods or exp.methods, "method")
    if seeds is None:
        seeds = (exp.seeds or {}).get(profile, get_profile(profile).seeds)
    seeds = tuple(check_seed(s, "seed") for s in _unique(seeds, "seed"))  # in [0, 2**32), named if not
    for t in tasks:
        load_optional(t)  # an arena goalmap registers once asked for by name (goalmap.envs.OPTIONAL_ENVIRONMENTS)
        if t not in exp.task_names():
            raise ValueError(f"task must be one of {exp.task_names()}, got {t!r}")
    for m in methods:
        if m not in exp.methods:
            raise ValueError(f"method must be one of {exp.methods} for {name}, got {m!r}")
    settings = {(t, m): exp.settings(t, m, profile) if exp.settings else {} for t in tasks for m in methods}
    configs = {t: config_dict(exp.config_for(profile, t)) for t in tasks}  # step budgets sized to each arena
    return [Run(name, t, m, int(s), profile, configs[t], settings[t, m])
            for t in tasks for m in methods for s in seeds]


def execute(run: Run) -> list:
    """Run one :class:`Run` with its experiment's runner (the sweep's worker function)."""
    import torch

    from goalmap.experiments import backends

    torch.set_num_threads(backends.THREADS_PER_RUN)  # one run per core, unless the Ray backend gives it more
    exp = get_experiment(run.experiment)
    if exp.settings is not None:
        now = json.loads(json.dumps(exp.settings(run.task, run.method, run.profile)))
        if now != run.settings:
            raise ValueError(f"run {run.run_id} was planned with other settings than this code has "
                             f"(plan the runs again with plan_runs)")
    cfg = config_from_dict(type(exp.config(run.profile)), run.config)
    return exp.runner(run.task, run.method, run.seed, run.profile, cfg)
