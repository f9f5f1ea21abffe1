"""Summaries of results: curves aggregated across seeds, and steps to the success threshold."""

from __future__ import annotations

from collections import defaultdict

import numpy as np


def mean_curve(records: list[dict], x: str = "steps", *, interval: str = "bootstrap") -> dict:
    """Mean score and 95% interval across the records' seeds, point by point.

    The records' curves are aligned point by point (the i-th point of every
    seed's curve is the same grid point: the same budget, or the same number
    of demonstrations), and ``x`` is the mean of their ``x`` values: the
    environment steps of BC's demonstrations, for instance, differ a little
    from seed to seed. Curves of unequal lengths are cut to the shortest.
    Returns :func:`curve_of`'s dict (``interval`` as there), and ``"demos"`` when every point names its
    demonstrations.
    """
    n_runs = len(records)
    n_points = min((len(r["curve"]) for r in records), default=0)
    if n_points == 0:
        empty = np.zeros(0)
        return {"x": empty, "mean": empty, "low": empty, "high": empty, "n": n_runs}
    xs = np.array([[r["curve"][i][x] for i in range(n_points)] for r in records], dtype=np.float64)
    ys = np.array([[r["curve"][i]["score"] for i in range(n_points)] for r in records], dtype=np.float64)
    success = np.array([[r["curve"][i].get("success", np.nan) for i in range(n_points)] for r in records],
                       dtype=np.float64)
    out = curve_of(xs.mean(axis=0), ys, success, seeds=[r.get("seed") for r in records], interval=interval)
    if all("demos" in r["curve"][i] for r in records for i in range(n_points)):
        out["demos"] = np.array([records[0]["curve"][i]["demos"] for i in range(n_points)])
    return out


#: The intervals :func:`curve_of` can give: the percentile bootstrap (every judgement and figure), or
#: Student's t (the rules of experiments C1 and C2, written with it before their runs).
INTERVALS = ("bootstrap", "t")


def curve_of(x, ys, success=None, seeds=None, *, interval: str = "bootstrap") -> dict:
    """A curve over seeds from per-seed scores ``ys`` ``(seeds, points)`` at budgets ``x``.

    ``{"x", "mean", "low", "high", "n", "ys", "seeds", "success", "success_ys", "success_low",
    "success_high"}``: the mean score and its 95% interval (the exact percentile bootstrap over seeds,
    :func:`goalmap.experiments.judging.bootstrap_bounds`; zero width for one seed), and the same of the
    success rates ``success`` (same shape; NaN where a record has none, and then the rate is NaN).
    ``interval="t"``: Student's t interval of the score instead (the rate's stays the bootstrap's).
    """
    from goalmap.experiments.judging import bootstrap_bounds

    if interval not in INTERVALS:
        raise ValueError(f"interval must be one of {INTERVALS}, got {interval!r}")
    ys = np.atleast_2d(np.asarray(ys, dtype=np.float64))
    success = np.full_like(ys, np.nan) if success is None else np.atleast_2d(np.asarray(success, dtype=np.float64))
    if success.shape != ys.shape:
        raise ValueError(f"success must have the shape of ys {ys.shape}, got {success.shape}")
    low, high = bootstrap_bounds(ys)
    if interval == "t" and len(ys) > 1:
        from scipy import stats

        half = stats.t.ppf(0.975, len(ys) - 1) * ys.std(axis=0, ddof=1) / np.sqrt(len(ys))
        low, high = ys.mean(axis=0) - half, ys.mean(axis=0) + half
    s_low, s_high = bootstrap_bounds(success)
    return {"x": np.asarray(x, dtype=np.float64), "mean": ys.mean(axis=0), "low": low, "high": high,
            "n": len(ys), "ys": ys, "seeds": list(seeds) if seeds is not None else list(range(len(ys))),
            "success": success.mean(axis=0), "success_ys": success, "success_low": s_low, "success_high": s_high}


def steps_to_threshold(curve: dict, threshold: float):
    """The first x from which the curve *does the task* on average at every larger budget; ``None`` if none.

    Doing the task: the mean score at most ``threshold`` and, where the records hold success rates, at least
    :data:`goalmap.experiments.judging.SUCCESS_RATE` of the instructions followed on average
    (:func:`goalmap.experiments.judging.does_task`). A dip below the threshold that comes back above is not
    a reach (:func:`goalmap.experiments.judging.reaches_by`).
    """
    from goalmap.experiments.judging import does_task, reaches_by

    if len(curve["x"]) == 0:
        return None
    x = reaches_by(curve["x"], does_task(curve, threshold, "mean"))
    return None if x is None else int(round(x))


def group(records: list[dict], keys=("experiment", "task", "method")) -> dict:
    """Records grouped by the given keys."""
    out = defaultdict(list)
    for r in records:
        out[tuple(r[k] for k in keys)].append(r)
    return dict(out)


def threshold_table(records: list[dict], thresholds: dict, x: str = "steps") -> list[dict]:
    """For every (experiment, task, method): seeds, final mean score, and steps to threshold.

    ``thresholds`` maps a task name to its success threshold.
    """
    rows = []
    for (exp, task, method), recs in sorted(group(records).items()):
        c = mean_curve(recs, x)
        if len(c["x"]) == 0:
            continue
        rows.append({
            "experiment": exp, "task": task, "method": method, "seeds": len(recs),
            "final_steps": int(c["x"][-1]), "final_score": float(c["mean"][-1]),
            "steps_to_threshold": steps_to_threshold(c, thresholds[task]),
        })
    return rows


def thresholds() -> dict:
    """Success threshold of every task goalmap has: every registered task's, and the optional arenas' whose
    extra is installed (:data:`goalmap.envs.OPTIONAL_ENVIRONMENTS`, registered here if they are not yet)."""
    from goalmap.envs import get_environment, split_task_name, task_names
    from goalmap.envs.base import OPTIONAL_ENVIRONMENTS, load_optional

    for arena in OPTIONAL_ENVIRONMENTS:
        try:
            load_optional(arena)
        except ImportError:  # the extra is not installed: no such task to draw
            pass
    return {name: get_environment(split_task_name(name)[0]).success_threshold for name in task_names(optional=True)}


def threshold_markdown(records: list[dict], x_unit: str = "steps", label=str) -> str:
    """The steps-to-threshold table of ``records`` as Markdown, one row per (task, method).

    ``label(method)`` names each method (default: its id, as the command line
    takes it; the book passes :func:`goalmap.plots.method_label`).
    """
    from goalmap.core.tables import markdown_table

    rows = []
    for r in threshold_table(records, thresholds()):
        reached = r["steps_to_threshold"]
        rows.append([r["task"], label(r["method"]), r["seeds"], f"{r['final_score']:.3f} at {r['final_steps']:,}",
                     f"{reached:,}" if reached is not None else "not reached within the budget"])
    return markdown_table(["task", "method", "seeds", f"final mean score (at {x_unit})",
                           f"{x_unit} to threshold"], rows)
