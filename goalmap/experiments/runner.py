"""Run experiment sweeps: one process per run, results written atomically, resumable.

A *run* is one (experiment, task, method, seed, config). Its id is derived
from all of these, so a changed config makes a new run; a finished run is a
JSON file ``results/<experiment>/<run-id>.json`` and a rerun of the sweep
skips it, so an interrupted sweep resumes and loses nothing.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

from goalmap.experiments.registry import config_dict, config_from_dict, get_experiment
from goalmap.io import write_json_atomic

#: Keys every results file holds (the schema checked by :func:`validate_result`).
RESULT_KEYS = {
    "experiment": str, "task": str, "method": str, "seed": int, "profile": str, "config": dict,
    "curve": list, "goalmap_version": str, "wall_time_s": float, "run_id": str,
}


@dataclass(frozen=True)
class Run:
    """One run of a sweep."""

    experiment: str
    """Experiment name, e.g. ``data-efficiency``."""
    task: str
    """A ``make_task`` name."""
    method: str
    """``ours``, ``ppo``, ``bc`` or a variant such as ``ours-sigma0.01``."""
    seed: int
    """Seed of every random draw of the run."""
    profile: str
    """``quick`` or ``full``."""
    config: dict = field(default_factory=dict, hash=False, compare=False)
    """Everything else the run depends on (budgets, grids, hyperparameters), JSON-able."""

    @property
    def run_id(self) -> str:
        """``<task>-<method>-s<seed>-<hash>``: the hash covers the whole run, config included."""
        blob = json.dumps([self.experiment, self.task, self.method, self.seed, self.profile, self.config],
                          sort_keys=True, default=str)
        digest = hashlib.sha256(blob.encode()).hexdigest()[:10]
        return f"{self.task}-{self.method}-s{self.seed}-{digest}"

    def path(self, results_dir) -> Path:
        """Where the run's result lives."""
        return Path(results_dir) / self.experiment / f"{self.run_id}.json"


def validate_result(data: dict) -> dict:
    """Check a results record against the schema; return it or raise ``ValueError``."""
    if not isinstance(data, dict):
        raise ValueError(f"a result must be a JSON object, got {type(data).__name__}")
    for key, typ in RESULT_KEYS.items():
        if key not in data:
            raise ValueError(f"result is missing the key {key!r}")
        ok = isinstance(data[key], (int, float)) if typ is float else isinstance(data[key], typ)
        if not ok or (typ is int and isinstance(data[key], bool)):
            raise ValueError(f"result key {key!r} must be {typ.__name__}, got {data[key]!r}")
    for point in data["curve"]:
        if not (isinstance(point, dict) and {"steps", "score"} <= set(point)):
            raise ValueError(f"curve points must hold 'steps' and 'score', got {point!r}")
    return data


def load_results(results_dir, experiment: str | None = None) -> list[dict]:
    """Every valid result under ``results_dir`` (optionally of one experiment), sorted by run id."""
    root = Path(results_dir)
    pattern = f"{experiment}/*.json" if experiment else "*/*.json"
    out = []
    for p in sorted(root.glob(pattern)):
        with open(p) as f:
            out.append(validate_result(json.load(f)))
    return out


def _execute(run: Run, fn: Callable[[Run], list], results_dir: str) -> str:
    from goalmap.version import __version__

    t0 = time.perf_counter()
    curve = fn(run)
    record = {
        **asdict(run), "run_id": run.run_id, "curve": curve, "goalmap_version": __version__,
        "wall_time_s": time.perf_counter() - t0,
    }
    write_json_atomic(run.path(results_dir), validate_result(record))
    return run.run_id


def run_sweep(runs: list[Run], fn: Callable[[Run], list], *, results_dir="results", jobs: int | None = None,
              progress: bool = True) -> list[Path]:
    """Execute every run of ``runs`` not yet finished, ``jobs`` at a time in separate processes.

    ``fn(run)`` returns the run's curve (a list of ``{"steps", "score", ...}``
    points) and must be a module-level function (it is sent to the workers).
    Returns the paths of all the sweep's results, finished before or now.
    """
    from tqdm import tqdm

    todo = [r for r in runs if not r.path(results_dir).exists()]
    jobs = jobs or os.cpu_count() or 1
    bar = tqdm(total=len(runs), initial=len(runs) - len(todo), desc="runs", disable=not progress)
    if jobs == 1:
        for r in todo:
            _execute(r, fn, str(results_dir))
            bar.update()
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(_execute, r, fn, str(results_dir)) for r in todo]
            for fut in as_completed(futures):
                fut.result()
                bar.update()
    bar.close()
    return [r.path(results_dir) for r in runs]


def plan_runs(name: str, profile: str, *, tasks=None, methods=None, seeds=None) -> list[Run]:
    """Every run of experiment ``name`` on ``profile`` (optionally narrowed to some tasks, methods, seeds)."""
    from goalmap.profiles import get_profile

    exp = get_experiment(name)
    cfg = exp.config(profile)
    tasks = tuple(tasks or exp.task_names())
    methods = tuple(methods or exp.methods)
    seeds = tuple(get_profile(profile).seeds if seeds is None else seeds)
    for t in tasks:
        if t not in exp.task_names():
            raise ValueError(f"task must be one of {exp.task_names()}, got {t!r}")
    for m in methods:
        if m not in exp.methods:
            raise ValueError(f"method must be one of {exp.methods} for {name}, got {m!r}")
    return [Run(name, t, m, int(s), profile, config_dict(cfg)) for t in tasks for m in methods for s in seeds]


def execute(run: Run) -> list:
    """Run one :class:`Run` with its experiment's runner (the sweep's worker function)."""
    import torch

    torch.set_num_threads(1)  # one run per core
    exp = get_experiment(run.experiment)
    cfg = config_from_dict(type(exp.config(run.profile)), run.config)
    return exp.runner(run.task, run.method, run.seed, run.profile, cfg)
