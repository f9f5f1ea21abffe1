"""Where a sweep's runs execute: this process, a pool of worker processes, or a Ray cluster.

A backend takes runs and hands back their records; it never writes a file.
The sweep (:func:`goalmap.experiments.runner.run_sweep`) writes each record
atomically into the results folder, on the machine it runs on, so that the
workers need no shared filesystem, and the same claims, resumption and
progress bar serve every backend.

- :class:`InlineBackend`: in this process, one run after the other (``jobs=1``).
- :class:`PoolBackend`: ``jobs`` worker processes on this machine (the default).
- :class:`RayBackend`: each run one Ray task (``--backend ray``), on a cluster
  given by ``address`` (or ``RAY_ADDRESS``), or on a Ray instance started here.
  A task whose worker dies (the process killed, the node lost) is run again by
  Ray, at most ``max_retries`` times; an exception raised by the run itself is
  not retried: it is the run's failure, reported with its traceback.

A backend's ``wait(timeout)`` returns ``(run, record, error)`` for each run
finished since the last call: ``record`` is the run's record, or ``None`` and
``error`` the traceback of its failure.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import tempfile
import threading
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor
from concurrent.futures import wait as wait_futures
from dataclasses import asdict
from pathlib import Path
from typing import Callable

from goalmap.core import timing
from goalmap.core.plugins import import_modules, registering_modules

__all__ = ["BACKENDS", "JOBS_ENV", "InlineBackend", "PoolBackend", "RayBackend", "default_jobs", "make_backend", "record_run"]

#: The backends a sweep can run on (the command line's ``--backend``).
BACKENDS = ("local", "ray")
#: Where a sweep keeps its shared fits (:mod:`goalmap.core.fit_cache`), inside its results folder.
FIT_CACHE = ".fit-cache"
#: Torch threads of one run (the Ray backend sets it to the run's CPUs).
THREADS_PER_RUN = 1
#: Seconds between two looks of a worker at its parent.
_WATCH = 0.5


def record_run(run, fn: Callable, cache_dir: str | None) -> dict:
    """Execute ``fn(run)`` and return the run's record (its curve, timings and provenance), unwritten."""
    from goalmap.core import fit_cache
    from goalmap.core.version import __version__
    from goalmap.experiments.results import provenance, stamp, validate_result

    timing.reset()
    before = dict(fit_cache.STATS)
    t0 = time.perf_counter()
    with fit_cache.using(cache_dir):
        curve = fn(run)
    wall = time.perf_counter() - t0
    used = {k: fit_cache.STATS[k] - before[k] for k in before}
    phases = {k: round(v, 3) for k, v in sorted(timing.totals().items())}
    phases["other"] = round(max(0.0, wall - sum(phases.values())), 3)
    record = {
        **asdict(run), "run_id": run.run_id, "curve": curve, "goalmap_version": __version__,
        "wall_time_s": wall, "phases": phases, "provenance": provenance(),
        **({"fit_cache": used} if any(used.values()) else {}),
    }
    return validate_result(stamp(record))


def _failure(exc: BaseException) -> str:
    return "".join(traceback.format_exception(exc)).rstrip()


class InlineBackend:
    """Runs execute in this process, one at a time, when submitted."""

    def __init__(self, cache_dir):
        self.cache_dir = cache_dir
        self.slots = 1
        self._done: list = []

    def submit(self, run, fn) -> None:
        try:
            self._done.append((run, record_run(run, fn, self.cache_dir), None))
        except Exception as exc:  # the run's failure: reported, and the sweep goes on
            self._done.append((run, None, _failure(exc)))

    def wait(self, timeout: float) -> list:
        done, self._done = self._done, []
        return done

    def close(self, abort: bool = False) -> None:
        pass


def _die_with(parent: int) -> None:
    """In a worker: end when the process ``parent`` ends."""
    try:  # Linux: the kernel sends SIGKILL when the parent dies
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)

    def watch():
        while True:
            time.sleep(_WATCH)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _start_worker(parent: int, modules: tuple) -> None:
    """A local worker's start: end with ``parent``, and import the modules that registered the sweep's records
    (:mod:`goalmap.core.plugins`: a spawned worker knows only what it imports)."""
    _die_with(parent)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a worker forked from a sweep that turned SIGTERM into an
    # interrupt (runner._stop_on_sigterm) ends on SIGTERM, as a worker should, instead of reporting it as a failure
    import_modules(modules)


#: How local workers start (:mod:`multiprocessing`): ``fork`` (the platform's default here) copies this process,
#: records registered in it included; ``spawn`` and ``forkserver`` start afresh and import what registered them.
START_METHODS = ("fork", "spawn", "forkserver")


class PoolBackend:
    """``jobs`` worker processes on this machine, which end when this process ends (however it ends).

    ``start_method``: how they start (:data:`START_METHODS`; ``None``: the platform's default)."""

    def __init__(self, jobs: int, cache_dir, *, start_method: str | None = None):
        import multiprocessing

        if start_method is not None and start_method not in START_METHODS:
            raise ValueError(f"start_method must be one of {START_METHODS} or None, got {start_method!r}")
        self.cache_dir = cache_dir
        self.slots = jobs
        context = None if start_method is None else multiprocessing.get_context(start_method)
        self._pool = ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_start_worker,
                                         initargs=(os.getpid(), registering_modules()))
        self._running: dict = {}

    def submit(self, run, fn) -> None:
        self._running[self._pool.submit(record_run, run, fn, self.cache_dir)] = run

    def wait(self, timeout: float) -> list:
        if not self._running:
            return []
        done, _ = wait_futures(list(self._running), timeout=timeout, return_when=FIRST_COMPLETED)
        out = []
        for fut in done:
            run = self._running.pop(fut)
            try:
                out.append((run, fut.result(), None))
            except Exception as exc:
                out.append((run, None, _failure(exc)))
        return out

    def close(self, abort: bool = False) -> None:
        """Shut the workers down: after the runs in flight, or, with ``abort``, at once (they are killed; what
        they were computing is lost, what was written stays)."""
        for fut in self._running:
            fut.cancel()
        if abort:
            processes = list((getattr(self._pool, "_processes", None) or {}).values())
            for process in processes:
                process.kill()
            for process in processes:
                process.join(timeout=5)
        self._pool.shutdown(wait=not abort, cancel_futures=True)


# -- Ray ----------------------------------------------------------------------------------

#: What to install for the Ray backend.
RAY_EXTRA = "pip install -e '.[cluster]' in a clone of goalmap"


def import_ray():
    """The ``ray`` module, or an ImportError that names the extra to install."""
    try:
        import ray
    except ImportError as exc:
        raise ImportError(f"backend 'ray' needs Ray, which the [cluster] extra installs: {RAY_EXTRA}") from exc
    return ray


def _ray_record(run, fn, cache: dict | None, threads: int, modules: tuple = ()) -> dict:
    """A Ray task: one run, with the fit cache of its node (the sweep's own folder on the sweep's host), after
    importing the modules that registered the sweep's records."""
    global THREADS_PER_RUN
    THREADS_PER_RUN = threads
    import_modules(modules)
    cache_dir = None
    if cache is not None:
        cache_dir = cache["dir"] if socket.gethostname() == cache["host"] else \
            str(Path(tempfile.gettempdir()) / "goalmap-fit-cache")
    return record_run(run, fn, cache_dir)


#: Seconds a cluster's address has to answer before a sweep gives up on it (ours).
CONNECT_TIMEOUT = 10.0


def check_reachable(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Refuse at once a ``host:port`` cluster address where nothing answers within ``timeout`` seconds
    (Ray itself would retry for minutes). ``"auto"`` and ``ray://`` addresses are left to Ray."""
    if address == "auto" or "://" in address:
        return
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit() or not host:
        raise ValueError(f"--address must be host:port (or 'auto'), got {address!r}")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            return
    except OSError as exc:
        raise ValueError(f"--address {address}: no Ray cluster answers there within {timeout:g} s ({exc}); start "
                         f"one with 'ray start --head' on that machine, or leave --address out to run on this one") \
            from None


class RayBackend:
    """Each run one Ray task with ``cpus_per_run`` CPUs, retried up to ``max_retries`` times if its worker dies.

    ``address``: the cluster to join (``"127.0.0.1:6379"``, ``"auto"``, or
    ``None`` for ``RAY_ADDRESS``, and without it a Ray instance started here
    with ``jobs * cpus_per_run`` CPUs). ``jobs``: runs at a time (default: the
    cluster's CPUs over ``cpus_per_run``). A Ray instance this backend
    started is shut down by :meth:`close`; a cluster it joined is left running.
    """

    def __init__(self, jobs: int | None, cache_dir, *, address: str | None = None, cpus_per_run: int = 1,
                 max_retries: int = 3):
        if not isinstance(cpus_per_run, int) or isinstance(cpus_per_run, bool) or cpus_per_run < 1:
            raise ValueError(f"cpus_per_run must be a positive integer, got {cpus_per_run!r}")
        if not isinstance(max_retries, int) or isinstance(max_retries, bool) or max_retries < 0:
            raise ValueError(f"max_retries must be a non-negative integer, got {max_retries!r}")
        ray = import_ray()
        self._ray, self._running = ray, {}
        address = address or os.environ.get("RAY_ADDRESS") or None
        self._owned = not ray.is_initialized()
        if self._owned:
            opts = {"include_dashboard": False, "log_to_driver": False, "logging_level": "warning"}
            if address:
                check_reachable(address)
                ray.init(address=address, **opts)
            else:
                ray.init(num_cpus=(jobs or os.cpu_count() or 1) * cpus_per_run, **opts)
        cpus = int(ray.cluster_resources().get("CPU", 0))
        if cpus < cpus_per_run:
            self.close()
            raise ValueError(f"cpus_per_run={cpus_per_run} is more than the cluster's {cpus} CPUs")
        self.slots = jobs or max(1, cpus // cpus_per_run)
        self._cache = None if cache_dir is None else {"dir": str(cache_dir), "host": socket.gethostname()}
        self._threads = cpus_per_run
        self._task = ray.remote(_ray_record).options(num_cpus=cpus_per_run, max_retries=max_retries,
                                                     retry_exceptions=False)

    def submit(self, run, fn) -> None:
        self._running[self._task.remote(run, fn, self._cache, self._threads, registering_modules())] = run

    def wait(self, timeout: float) -> list:
        if not self._running:
            return []
        done, _ = self._ray.wait(list(self._running), num_returns=1, timeout=timeout)
        out = []
        for ref in done:
            run = self._running.pop(ref)
            try:
                out.append((run, self._ray.get(ref), None))
            except Exception as exc:  # the run raised (RayTaskError holds its traceback), or its retries ran out
                out.append((run, None, self._failure(exc)))
        return out

    def _failure(self, exc: BaseException) -> str:
        if not isinstance(exc, self._ray.exceptions.RayTaskError):
            return _failure(exc)  # e.g. a worker that died more often than max_retries
        where, _, frames = re.sub(r"\x1b\[[0-9;]*m", "", str(exc)).partition("\n")  # without terminal colours
        return f"Traceback (most recent call last), in {where}:\n{frames}"

    def close(self, abort: bool = False) -> None:
        """Cancel what is in flight (always at once) and shut down a Ray instance started here."""
        for ref in self._running:
            try:
                self._ray.cancel(ref, force=True)
            except Exception:  # already finished, or the cluster is gone
                pass
        self._running.clear()
        if self._owned and self._ray.is_initialized():
            self._ray.shutdown()


#: The environment variable that sets how many runs a sweep executes at once when it is not told
#: (default: one per core). The test suite sets it to 1: its own workers already fill the cores.
JOBS_ENV = "GOALMAP_JOBS"


def default_jobs() -> int:
    """Runs at a time when a sweep is not told: :data:`JOBS_ENV` if set, else one per core."""
    raw = os.environ.get(JOBS_ENV, "").strip()
    if not raw:
        return os.cpu_count() or 1
    try:
        jobs = int(raw)
    except ValueError:
        jobs = 0
    if jobs < 1:
        raise ValueError(f"${JOBS_ENV} must be a positive whole number, got {raw!r}")
    return jobs


def make_backend(backend: str, jobs: int | None, cache_dir, *, address=None, cpus_per_run: int = 1,
                 max_retries: int = 3, start_method: str | None = None):
    """The backend named ``backend`` (one of :data:`BACKENDS`)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "ray":
        return RayBackend(jobs, cache_dir, address=address, cpus_per_run=cpus_per_run, max_retries=max_retries)
    if address is not None:
        raise ValueError("address is for backend 'ray' only")
    jobs = jobs or default_jobs()
    return InlineBackend(cache_dir) if jobs == 1 else PoolBackend(jobs, cache_dir, start_method=start_method)
