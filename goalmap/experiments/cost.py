"""What a sweep will cost before it runs: estimates from the results already measured.

``goalmap experiment NAME --dry-run`` (and ``goalmap experiment all
--dry-run``) prints the runs a sweep would do and an estimate of their cost.
The estimate of a run is the median ``wall_time_s`` of the results on record
for the same experiment, task, method and profile (any seed, any settings:
the cost of a run barely depends on its seed); failing that, of the same
task, method and profile in any experiment; failing that, it is unknown.
The results measured are those of the sweep's own folder and the project's
committed ``results/``. Finished runs cost nothing. The wall clock of ``jobs`` workers is estimated
by scheduling the pending runs longest first on ``jobs`` workers (LPT), a
close lower bound when the estimates are right.
"""

from __future__ import annotations

import heapq
import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from goalmap.core.tables import text_table
from goalmap.experiments.results import Run

__all__ = ["RunCost", "compute_markdown", "compute_spent", "cost_table", "estimate", "format_seconds", "measured_costs",
           "schedule"]


@dataclass(frozen=True)
class RunCost:
    """One run of a plan: whether it is finished, and what it is estimated to cost (seconds, or None)."""

    run: Run
    finished: bool
    seconds: float | None
    basis: str
    """Where the estimate comes from: ``"same runs"``, ``"other experiments"`` or ``"unknown"``."""


def measured_costs(*results_dirs) -> tuple[dict, dict]:
    """Median wall time of the results under ``results_dirs``: by (experiment, task, method, profile) and by
    (task, method, profile). Files that do not parse are skipped (the sweep itself validates them)."""
    exact, loose = defaultdict(list), defaultdict(list)
    paths = {p.resolve() for d in results_dirs for p in Path(d).glob("*/*.json")}
    for path in sorted(paths):
        try:
            r = json.loads(path.read_text())
            key = (r["experiment"], r["task"], r["method"], r["profile"])
            t = float(r["wall_time_s"])
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if np.isfinite(t) and t >= 0:
            exact[key].append(t)
            loose[key[1:]].append(t)
    return ({k: float(np.median(v)) for k, v in exact.items()}, {k: float(np.median(v)) for k, v in loose.items()})


def estimate(runs, results_dir, reference_dirs=()) -> list[RunCost]:
    """The :class:`RunCost` of every run of ``runs``: finished if in ``results_dir``, estimated from the
    results there and in ``reference_dirs`` (the committed results, say)."""
    exact, loose = measured_costs(results_dir, *reference_dirs)
    out = []
    for r in runs:
        done = r.path(results_dir).is_file()
        key = (r.experiment, r.task, r.method, r.profile)
        if key in exact:
            secs, basis = exact[key], "same runs"
        elif key[1:] in loose:
            secs, basis = loose[key[1:]], "other experiments"
        else:
            secs, basis = None, "unknown"
        out.append(RunCost(r, done, secs, basis))
    return out


def schedule(seconds, jobs: int) -> float:
    """Wall clock of running tasks of ``seconds`` on ``jobs`` workers, longest first (LPT)."""
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs!r}")
    workers = [0.0] * jobs
    for s in sorted(seconds, reverse=True):
        heapq.heappush(workers, heapq.heappop(workers) + s)
    return max(workers)


def format_seconds(s: float | None) -> str:
    """``3725`` -> ``1 h 02 min``; ``95`` -> ``1 min 35 s``; ``None`` -> ``?``."""
    if s is None:
        return "?"
    s = int(round(s))
    if s >= 3600:
        return f"{s // 3600} h {s % 3600 // 60:02d} min"
    if s >= 60:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s} s"


def cost_table(costs: list[RunCost], jobs: int) -> str:
    """The plan as a text table, one row per (experiment, task, method), then the totals."""
    groups = defaultdict(list)
    for c in costs:
        groups[(c.run.experiment, c.run.task, c.run.method)].append(c)
    rows = []
    for (exp, task, method), cs in groups.items():
        todo = [c for c in cs if not c.finished]
        each = cs[0].seconds
        rows.append([exp, task, method, len(cs), len(todo), format_seconds(each),
                     format_seconds(None if each is None else each * len(todo)), cs[0].basis])
    table = text_table(["experiment", "task", "method", "runs", "to do", "per run", "to do, total", "estimate from"],
                       rows)
    pending = [c for c in costs if not c.finished]
    known = [c.seconds for c in pending if c.seconds is not None]
    unknown = len(pending) - len(known)
    head = f"{len(costs)} runs, {len(costs) - len(pending)} finished, {len(pending)} to do"
    if pending and not known:  # no estimate at all: not "0 s"
        total = (f"{head}: no estimate of their cost, since none of these runs is among the results on record "
                 f"(the estimates are the median wall times of the same runs there)")
    elif unknown:
        total = (f"{head}: at least {format_seconds(sum(known))} of compute, about "
                 f"{format_seconds(schedule(known, jobs))} of wall clock with --jobs {jobs}, for the "
                 f"{len(known)} measured on record (and {unknown} runs never measured)")
    else:
        total = (f"{head}: {format_seconds(sum(known))} of compute, about {format_seconds(schedule(known, jobs))} "
                 f"of wall clock with --jobs {jobs}")
    return "\n".join([table, "", total])


def compute_spent(records: dict) -> list[dict]:
    """The compute the runs ``records`` (``experiment -> records``, as
    :func:`goalmap.report.report.load_full_results` returns) spent: one row per (experiment, method)
    ``{"experiment", "method", "runs", "seconds"}`` (the sum of the runs' ``wall_time_s``), in the
    experiments' order, then by method."""
    rows = []
    for name, runs in records.items():
        by = defaultdict(list)
        for r in runs:
            by[r["method"]].append(float(r["wall_time_s"]))
        rows += [{"experiment": name, "method": m, "runs": len(v), "seconds": float(sum(v))} for m, v in by.items()]
    return rows


def compute_markdown(rows: list[dict], *, label=str) -> str:
    """:func:`compute_spent` as Markdown: runs, compute and its share of the total per (experiment, method),
    then the total; ``label(method)`` names the methods."""
    from goalmap.core.tables import markdown_table
    from goalmap.experiments.registry import get_experiment

    total = sum(r["seconds"] for r in rows) or 1.0
    body = [[get_experiment(r["experiment"]).label, label(r["method"]), r["runs"],
             format_seconds(r["seconds"]), f"{r['seconds'] / total:.0%}"] for r in rows]
    body.append(["all", "", sum(r["runs"] for r in rows), format_seconds(sum(r["seconds"] for r in rows)), "100%"])
    return markdown_table(["experiment", "method", "runs", "compute (sum of wall times)", "share"], body)
