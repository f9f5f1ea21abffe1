"""Summaries of results: curves aggregated across seeds, and steps to the success threshold."""

from __future__ import annotations

from collections import defaultdict

import numpy as np


def mean_curve(records: list[dict], x: str = "steps") -> dict:
    """Mean score and 95% interval across the records' seeds, point by point.

    The records' curves are aligned point by point (the i-th point of every
    seed's curve is the same grid point: the same budget, or the same number
    of demonstrations), and ``x`` is the mean of their ``x`` values: the
    environment steps of BC's demonstrations, for instance, differ a little
    from seed to seed. Curves of unequal lengths are cut to the shortest.
    Returns ``{"x", "mean", "low", "high", "n", "ys", "success"}`` (Student's t
    interval, zero width for a single seed; ``ys`` the per-seed scores
    ``(seeds, points)``; ``success`` the mean success rate, NaN where a record
    has none), and ``"demos"`` when every point names its demonstrations.
    """
    from scipy import stats

    n_runs = len(records)
    n_points = min((len(r["curve"]) for r in records), default=0)
    xs = np.array([[r["curve"][i][x] for i in range(n_points)] for r in records], dtype=np.float64)
    ys = np.array([[r["curve"][i]["score"] for i in range(n_points)] for r in records], dtype=np.float64)
    if n_points == 0:
        empty = np.zeros(0)
        return {"x": empty, "mean": empty, "low": empty, "high": empty, "n": n_runs}
    mean = ys.mean(axis=0)
    if n_runs > 1:
        half = stats.t.ppf(0.975, n_runs - 1) * ys.std(axis=0, ddof=1) / np.sqrt(n_runs)
    else:
        half = np.zeros_like(mean)
    success = np.array([[r["curve"][i].get("success", np.nan) for i in range(n_points)] for r in records],
                       dtype=np.float64).mean(axis=0)
    out = {"x": xs.mean(axis=0), "mean": mean, "low": mean - half, "high": mean + half, "n": n_runs,
           "ys": ys, "success": success}
    if all("demos" in r["curve"][i] for r in records for i in range(n_points)):
        out["demos"] = np.array([records[0]["curve"][i]["demos"] for i in range(n_points)])
    return out


def steps_to_threshold(curve: dict, threshold: float):
    """The first x from which the mean score *stays* at most ``threshold`` at every larger budget; ``None`` if none.

    A dip below the threshold that comes back above is not a reach
    (:func:`goalmap.experiments.judging.reaches_by`).
    """
    from goalmap.experiments.judging import reaches_by

    if len(curve["x"]) == 0:
        return None
    x = reaches_by(curve["x"], curve["mean"], threshold)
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
    """Success threshold of every registered task name."""
    from goalmap.envs import get_environment, split_task_name, task_names

    return {name: get_environment(split_task_name(name)[0]).success_threshold for name in task_names()}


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
