"""The experiments' figures (chapters 6 to 9, the reproduction report), drawn from results records.

Each experiment figure is a grid over the experiment's tasks, the mean over
seeds with a 95% interval, log-scale steps and the success threshold; titles
and axis labels come from the experiment's record
(:mod:`goalmap.experiments.registry`).
"""

from __future__ import annotations

import json

import numpy as np

from goalmap.experiments.registry import get_experiment
from goalmap.experiments.summary import group, mean_curve
from goalmap.plots.style import method_color, method_label, save_figure

__all__ = ["draw_experiment_panel", "draw_oracle", "figure_experiment", "figure_steps_to_threshold",
           "figure_trajectory_goals"]


#: Seeds needed for a curve's 95% interval to be drawn (with 2, Student's t interval is about 13 times
#: the seeds' spread: a band over the whole panel that says nothing).
MIN_BAND_SEEDS = 3


def draw_experiment_panel(ax, records, task_name: str, threshold: float, *, x: str = "steps"):
    """One panel: every method's curve on ``task_name`` (mean; 95% interval from :data:`MIN_BAND_SEEDS`
    seeds), and the threshold."""
    mine = [r for r in records if r["task"] == task_name]
    for (method,), recs in sorted(group(mine, keys=("method",)).items()):
        c = mean_curve(recs, x)
        if len(c["x"]) == 0:
            continue
        color = method_color(method)
        ax.plot(c["x"], c["mean"], "-o", ms=3, lw=1.6, color=color,
                label=f"{method_label(method)} (n={c['n']})", gid=f"curve-{method}")
        if c["n"] >= MIN_BAND_SEEDS:  # on a log axis a lower edge at or below 0 is drawn a decade below the mean
            low = np.where(c["low"] > 0, c["low"], c["mean"] / 10)
            ax.fill_between(c["x"], low, c["high"], color=color, alpha=0.2, lw=0, gid="interval")
    ax.axhline(threshold, color="k", ls="--", lw=0.8, gid="threshold")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_title(task_name)
    ax.set_ylabel("score (lower is better)")
    ax.grid(True, which="major", alpha=0.3)


def figure_experiment(records, experiment: str, thresholds: dict, *, save_to=None, tasks=None, overlay=None):
    """The figure of ``experiment``: a grid over its tasks, two panels a row.

    ``thresholds`` maps task names to success thresholds. ``overlay(ax,
    task_name, records)`` (optional) draws more on each panel, before the
    legend is gathered. With ``save_to`` (a path without suffix) the figure is
    also written as PNG and SVG. Returns the matplotlib figure.
    """
    from matplotlib.figure import Figure

    exp = get_experiment(experiment)
    tasks = list(tasks or exp.task_names())
    recs = [r for r in records if r["experiment"] == experiment]
    cols = min(2, len(tasks))
    lines = int(np.ceil(len(tasks) / cols))
    fig = Figure(figsize=(5 * cols, 3.75 * lines), layout="constrained")
    axes = fig.subplots(lines, cols, squeeze=False).ravel()
    for ax in axes[len(tasks):]:
        ax.set_axis_off()
    for ax, task_name in zip(axes, tasks):
        draw_experiment_panel(ax, recs, task_name, thresholds[task_name])
        if overlay is not None:
            overlay(ax, task_name, [r for r in recs if r["task"] == task_name])
        ax.set_xlabel(exp.x_label, fontsize=8)
    handles, labels = {}, {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            key = lab.split(" (n=")[0]
            handles.setdefault(key, h)
            labels.setdefault(key, lab)
    if handles:
        longest = max(len(lab) for lab in labels.values())
        fig.legend(list(handles.values()), list(labels.values()), loc="outside lower center",
                   ncols=min(len(handles), 4 if longest <= 24 else 3 if longest <= 34 else 2), frameon=False)
    fig.suptitle(exp.heading + "  (dashed: success threshold)")
    return save_figure(fig, save_to)


def figure_steps_to_threshold(rows, *, save_to=None):
    """Steps to the success threshold of every experiment, task and method, on one log axis.

    ``rows`` are :func:`goalmap.experiments.report.steps_data`'s. A filled
    marker is the first budget from which the mean score stays at or below the threshold; an open
    marker with an arrow is a method that did not reach it within its
    budget, drawn at that budget; rows not yet measured are left blank.
    """
    from matplotlib.figure import Figure

    experiments = list(dict.fromkeys(r["experiment"] for r in rows))
    fig = Figure(figsize=(10, 2.2 + 1.9 * len(experiments)), layout="constrained")
    axes = fig.subplots(len(experiments), 1, squeeze=False).ravel()
    for ax, exp in zip(axes, experiments):
        mine = [r for r in rows if r["experiment"] == exp]
        tasks = list(dict.fromkeys(r["task"] for r in mine))
        methods = list(dict.fromkeys(r["method"] for r in mine))
        for j, m in enumerate(methods):
            dy = (j - (len(methods) - 1) / 2) * 0.22
            for i, t in enumerate(tasks):
                r = next(r for r in mine if r["task"] == t and r["method"] == m)
                if r["budget"] is None:
                    continue
                y = i + dy
                color = method_color(m)
                if r["steps"] is not None:
                    ax.plot([r["steps"]], [y], "o", color=color, ms=7, gid=f"reached-{m}")
                else:
                    ax.plot([r["budget"]], [y], "o", mfc="white", mec=color, mew=1.5, ms=7,
                            gid=f"not-reached-{m}")
                    ax.annotate("", xy=(r["budget"] * 1.8, y), xytext=(r["budget"] * 1.08, y),
                                arrowprops={"arrowstyle": "->", "color": color, "lw": 1.2})
        ax.set_yticks(range(len(tasks)), tasks)
        ax.set_ylim(len(tasks) - 0.5, -0.5)
        ax.set_xscale("log")
        ax.set_xlim(20, 6e5)
        ax.grid(True, axis="x", which="major", alpha=0.3)
        ax.set_title(get_experiment(exp).heading, fontsize=10, loc="left")
        ax.set_xlabel(get_experiment(exp).x_label + " to the threshold", fontsize=8)
        from matplotlib.lines import Line2D

        proxies = [Line2D([], [], ls="", marker="o", ms=7, color=method_color(m), label=method_label(m))
                   for m in methods]
        ax.legend(handles=proxies, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False, fontsize=8)
    fig.suptitle("Steps to the success threshold (open marker and arrow: not reached within the budget)",
                 fontsize=10)
    return save_figure(fig, save_to)


def draw_oracle(ax, records):
    """The oracle of T1 ``records`` of one task (the best buffer entry per instruction, mean over seeds).

    The variants that explore alike share a buffer and so an oracle: one line
    for the uniform GEP's buffer (black, dash-dot) and one per focused GEP
    (grey, dotted and dashed), where there are such records.
    """
    from goalmap.experiments.trajectory_goals import VARIANTS, oracle_curve

    groups = {}
    for r in records:
        if r["method"] in VARIANTS:
            groups.setdefault(json.dumps(VARIANTS[r["method"]][1], sort_keys=True), []).append(r)
    styles = iter([dict(color="0.5", ls=":"), dict(color="0.35", ls="--")])
    for key, mine in sorted(groups.items(), key=lambda kv: (kv[0] != "{}", kv[0])):
        if key == "{}":
            style, label = dict(color="k", ls="-."), "oracle"
        else:
            style, label = next(styles), "oracle, " + method_label(mine[0]["method"]).removeprefix("ours, latent h, ")
        seeds = {r["seed"]: r for r in mine}  # one buffer per seed
        c = oracle_curve(list(seeds.values()))
        ax.plot(c["x"], c["mean"], lw=1.4, label=f"{label} (n={len(seeds)})", gid="oracle", **style)


def figure_trajectory_goals(records, thresholds: dict, *, save_to=None):
    """Experiment T1's figure: every goal space's score against GEP steps, with the oracle as a line."""
    return figure_experiment(records, "trajectory-goals", thresholds, save_to=save_to,
                             overlay=lambda ax, task_name, recs: draw_oracle(ax, recs))
