"""Audit the committed results: rerun a sample of them and compare (``goalmap verify``).

A result's digest (:func:`goalmap.experiments.results.content_digest`) shows that a
file was not edited after its run wrote it; it cannot show that the run's
numbers are what the code computes. :func:`verify` reruns committed runs
from their own records (the same experiment, task, method, seed, profile,
config and settings, planned again by today's code) and compares the curves:

- **bit for bit** on the CPU model that made the run: every number of the
  curve equal;
- **within the tolerance** on another CPU model, where torch's and NumPy's
  kernels round differently: every mean score of the curve within
  :data:`TOLERANCE` (absolute) of the committed one (a per-instruction score
  may differ more: a follower may pick another entry of nearly the same
  distance);
- otherwise **differs**, with the largest differences.

A run whose settings today's code no longer plans cannot be rerun as it was,
and is said so.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from goalmap.experiments.results import Run, cpu_model, read_result

__all__ = ["TOLERANCE", "Check", "candidates", "compare", "verify"]

#: Largest absolute difference of a curve's mean score between a run and its rerun on another CPU model that
#: still agrees (ours). Measured by ``goalmap verify --sample 10 --max-seconds 3`` on committed runs made on an
#: Intel Xeon and rerun on an AMD EPYC: mean scores within 0.0064, per-instruction scores within 0.0196 (the
#: tolerance was set after seeing them).
TOLERANCE = 0.01


@dataclass(frozen=True)
class Check:
    """One committed run rerun: what it was, where it was made and rerun, and how the curves compare."""

    run_id: str
    experiment: str
    made_on: str
    rerun_on: str
    verdict: str
    """``"bit for bit"``, ``"within tolerance"``, ``"differs"`` or ``"not rerun"`` (with :attr:`why`)."""
    max_difference: float | None
    """Largest difference of a mean score of the curve."""
    max_instruction_difference: float | None
    """Largest difference of a per-instruction score."""
    seconds: float
    why: str = ""


def _largest(a, b) -> float:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        return math.inf
    return float(np.max(np.abs(a - b))) if a.size else 0.0


def compare(committed: list, rerun: list) -> tuple[bool, float, float]:
    """``(identical, largest |difference| of a mean score, of a per-instruction score)`` of two curves (``inf``
    where their shapes differ)."""
    if committed == rerun:
        return True, 0.0, 0.0
    if [p.get("steps") for p in committed] != [p.get("steps") for p in rerun]:
        return False, math.inf, math.inf
    means = _largest([p["score"] for p in committed], [p["score"] for p in rerun])
    each = _largest([s for p in committed for s in p.get("scores", [])], [s for p in rerun for s in p.get("scores", [])])
    return False, means, each


def candidates(results_dir, *, max_seconds: float | None = None) -> list[Path]:
    """The committed full-profile results under ``results_dir`` that took at most ``max_seconds`` to run."""
    out = []
    for p in sorted(Path(results_dir).glob("*/*.json")):
        try:
            data = read_result(p)
        except ValueError:
            continue  # not counted anywhere: goalmap report names it
        if data["profile"] == "full" and (max_seconds is None or data["wall_time_s"] <= max_seconds):
            out.append(p)
    return out


def verify(paths, *, tolerance: float = TOLERANCE, progress: bool = False) -> list[Check]:
    """Rerun the committed results ``paths`` and compare each with its file (module docstring)."""
    from tqdm import tqdm

    from goalmap.experiments.registry import get_experiment
    from goalmap.experiments.runner import execute, plan_runs

    here, checks = cpu_model(), []
    for p in tqdm(list(paths), desc="verify", disable=not progress):
        data = read_result(p)
        made_on = (data.get("provenance") or {}).get("cpu", "unknown")
        run = Run.of(data)
        planned = {r.run_id for r in plan_runs(run.experiment, run.profile, tasks=[run.task], methods=[run.method],
                                               seeds=[run.seed])} if run.experiment in _names() else set()
        if run.run_id not in planned:
            checks.append(Check(run.run_id, run.experiment, made_on, here, "not rerun", None, None, 0.0,
                                "today's code plans this run with other settings"))
            continue
        get_experiment(run.experiment)
        t0 = time.perf_counter()
        curve = execute(run)
        seconds = time.perf_counter() - t0
        same, diff, each = compare(data["curve"], curve)
        if same:
            verdict = "bit for bit"
        elif made_on != here and diff <= tolerance:
            verdict = "within tolerance"
        else:
            verdict = "differs"
        checks.append(Check(run.run_id, run.experiment, made_on, here, verdict, diff, each, seconds))
    return checks


def _names() -> tuple:
    from goalmap.experiments.registry import experiment_names

    return experiment_names()
