"""The experiments' figures (chapters 6 to 9, the reproduction report), drawn from results records.

Each experiment figure is a grid over the experiment's tasks, the mean over
seeds with a 95% interval, log-scale steps and the success threshold; titles
and axis labels come from the experiment's record
(:mod:`goalmap.experiments.registry`).

Every figure is drawn at the book's column width
(:data:`~goalmap.plots.style.BOOK_WIDTH_IN`), so that its text, at the
book's size, is shown as large as the body text: more rows rather than a
wider figure (:func:`panel_grid`), one legend below the panels in as many
columns as fit (:func:`legend_below`), long labels wrapped (:func:`wrap_text`).
"""

from __future__ import annotations

import json

import numpy as np

from goalmap.plots.style import BOOK_WIDTH_IN, method_color, method_label, save_figure

__all__ = ["draw_experiment_panel", "draw_oracle", "figure_experiment", "figure_other_layout", "figure_steps_to_threshold",
           "figure_trajectory_goals", "legend_below", "panel_grid", "plain_log_ticks", "wrap_text"]


#: Seeds needed for a curve's 95% interval to be drawn (with 2, an interval over seeds says next to nothing: Student's t is about 13 times
#: the seeds' spread: a band over the whole panel that says nothing).
MIN_BAND_SEEDS = 3
#: Height of a row of panels (inches) in :func:`panel_grid`, two panels a row at the column's width.
ROW_HEIGHT_IN = 2.5


# -- layout at the book's column width: more rows, not wider figures ------------------------------------------

def _text_renderer(dpi: float = 72.0):
    """A renderer to measure text with, off any canvas (at 72 dpi, widths in points)."""
    from matplotlib.backends.backend_agg import RendererAgg

    return RendererAgg(8, 8, dpi)


def wrap_text(text: str, width_in: float, size: float | None = None) -> str:
    """``text`` broken into lines at most ``width_in`` inches wide at ``size`` points (default ``font.size``)."""
    import matplotlib as mpl
    from matplotlib.font_manager import FontProperties

    prop = FontProperties(size=size if size is not None else mpl.rcParams["font.size"])
    renderer = _text_renderer()
    lines = []
    for word in text.split():
        trial = f"{lines[-1]} {word}" if lines else word
        if lines and renderer.get_text_width_height_descent(trial, prop, ismath=False)[0] <= width_in * 72:
            lines[-1] = trial
        else:
            lines.append(word)
    return "\n".join(lines)


def panel_grid(fig, n: int, *, cols: int = 2, row_height: float = ROW_HEIGHT_IN, extra_height: float = 1.0,
               xlabel: str | None = None, ylabel: str | None = None, **subplot_kw):
    """``n`` panels on ``fig``, ``cols`` a row, at the book's column width; returns them (a list).

    The figure is sized :data:`~goalmap.plots.style.BOOK_WIDTH_IN` wide and
    ``row_height`` per row plus ``extra_height`` (titles, shared labels): its
    text is shown at its own size. The axes left over in the last row are
    switched off; with ``sharex``, the panels above them keep their tick
    labels. The panels are drawn in a subfigure of ``fig``
    (``panels[0].figure``), which holds the shared ``xlabel`` and ``ylabel``
    (wrapped to the width), so that a legend of ``fig`` below them
    (:func:`legend_below`) and its title above stay clear of them.
    ``subplot_kw`` go to ``subplots`` (``sharex=True``, ...).
    """
    cols = max(1, min(cols, n))
    rows = -(-n // cols)
    fig.set_size_inches(BOOK_WIDTH_IN, row_height * rows + extra_height)
    panels = fig.subfigures(1, 1)
    axes = list(panels.subplots(rows, cols, squeeze=False, **subplot_kw).ravel())
    for ax in axes[n:]:
        ax.set_axis_off()
    if subplot_kw.get("sharex") not in (None, False, "none", "row"):
        for ax in axes[max(0, n - cols):n]:  # nothing drawn below these: their tick labels stay
            ax.tick_params(axis="x", labelbottom=True)
    if xlabel:
        panels.supxlabel(wrap_text(xlabel, BOOK_WIDTH_IN - 0.2))
    if ylabel:
        panels.supylabel(wrap_text(ylabel, row_height * rows))
    return axes[:n]


def legend_below(fig, handles=None, labels=None, *, max_cols: int = 4, **kwargs):
    """One legend for the whole figure, below its panels, in as many columns as fit in its width.

    ``handles`` and ``labels`` default to those of every axis of ``fig``,
    each label once. The columns are the most (up to ``max_cols``, the same
    number of entries in each) whose legend fits within the figure's width,
    one column for long labels; the figure grows by the legend's height.
    Needs a figure with ``layout="constrained"``. Returns the legend.
    """
    if handles is None:
        found = {}
        for ax in fig.axes:
            for h, lab in zip(*ax.get_legend_handles_labels()):
                found.setdefault(lab, h)
        handles, labels = list(found.values()), list(found)
    if not handles:
        return None
    n = len(handles)
    renderer = _text_renderer(fig.dpi)
    room = fig.get_figwidth() * fig.dpi - 0.1 * fig.dpi
    options = {"loc": "outside lower center", "frameon": False, "columnspacing": 1.2, "handlelength": 1.6, **kwargs}
    for ncols in range(min(n, max_cols), 0, -1):
        if ncols > 1 and ncols != -(-n // -(-n // ncols)):
            continue  # as many rows with fewer columns: keep the columns even
        legend = fig.legend(handles, labels, ncols=ncols, **options)
        box = legend.get_window_extent(renderer)
        if box.width <= room or ncols == 1:
            break
        legend.remove()
    fig.set_figheight(fig.get_figheight() + box.height / fig.dpi)
    return legend


def plain_log_ticks(axis):
    """Plain numbers (0.01, 0.2) on a log axis: at every decade where three or more are in view, else at 1,
    2, 5 per decade (or every digit, where that gives fewer than two). Call it once the axis' data are drawn."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    low, high = sorted(axis.axes.get_ylim() if axis.axis_name == "y" else axis.axes.get_xlim())
    for subs, enough in (((1.0,), 3), ((1.0, 2.0, 5.0), 2), (tuple(range(1, 10)), 0)):
        locator = LogLocator(subs=subs)
        if low <= 0 or sum(low <= t <= high for t in locator.tick_values(low, high)) >= enough:
            break
    axis.set_major_locator(locator)
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def draw_experiment_panel(ax, records, task_name: str, threshold: float, *, x: str = "steps"):
    """One panel: every method's curve on ``task_name`` (mean; 95% interval from :data:`MIN_BAND_SEEDS`
    seeds), and the threshold."""
    from goalmap.experiments.summary import group, mean_curve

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


def figure_experiment(records, experiment: str, thresholds: dict, *, save_to=None, tasks=None, overlay=None,
                      row_height: float = ROW_HEIGHT_IN):
    """The figure of ``experiment``: a grid over its tasks, two panels a row, at the book's column width.

    The panels share their x axis; the axes' labels, the legend (each
    method, the overlay's lines, the dashed success threshold) and the title
    are the figure's, once. ``thresholds`` maps task names to success
    thresholds. ``overlay(ax, task_name, records)`` (optional) draws more on
    each panel, before the legend is gathered; ``row_height`` is the height
    of a row of panels, in inches. With ``save_to`` (a path
    without suffix) the figure is also written as PNG and SVG. Returns the
    matplotlib figure.
    """
    import matplotlib as mpl
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from goalmap.experiments.registry import get_experiment

    exp = get_experiment(experiment)
    tasks = list(tasks or exp.task_names())
    recs = [r for r in records if r["experiment"] == experiment]
    fig = Figure(layout="constrained")
    axes = panel_grid(fig, len(tasks), sharex=True, row_height=row_height, extra_height=1.1, xlabel=exp.x_label,
                      ylabel="score (lower is better)")
    for ax, task_name in zip(axes, tasks):
        draw_experiment_panel(ax, recs, task_name, thresholds[task_name])
        ax.set_ylabel("")  # the figure's, once
        if overlay is not None:
            overlay(ax, task_name, [r for r in recs if r["task"] == task_name])
        plain_log_ticks(ax.yaxis)
    handles, labels = {}, {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            key = lab.split(" (n=")[0]
            handles.setdefault(key, h)
            labels.setdefault(key, lab)
    threshold = Line2D([], [], color="k", ls="--", lw=0.8)
    legend_below(fig, [*handles.values(), threshold], [*labels.values(), "success threshold"])
    fig.suptitle(wrap_text(exp.heading, BOOK_WIDTH_IN - 0.2, mpl.rcParams["figure.titlesize"]))
    return save_figure(fig, save_to)


def figure_steps_to_threshold(rows, *, save_to=None):
    """Steps to the success threshold of every experiment, task and method, on one log axis.

    ``rows`` are :func:`goalmap.report.report.steps_data`'s. One panel
    per experiment, stacked, each with its methods' legend under its axis'
    label. A filled marker is the first budget from which the mean score
    stays at or below the threshold; an open marker with an arrow is a method
    that did not reach it within its budget, drawn at that budget; rows not
    yet measured are left blank.
    """
    import matplotlib as mpl
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from goalmap.experiments.registry import get_experiment

    experiments = list(dict.fromkeys(r["experiment"] for r in rows))
    xlabels = [wrap_text(get_experiment(exp).x_label + " to the threshold", BOOK_WIDTH_IN - 1.6)
               for exp in experiments]
    heights = [1.2 + 0.33 * len({r["task"] for r in rows if r["experiment"] == exp}) + 0.25 * label.count("\n")
               for exp, label in zip(experiments, xlabels)]
    fig = Figure(figsize=(BOOK_WIDTH_IN, 0.6 + sum(heights)), layout="constrained")
    panels = np.atleast_1d(fig.subfigures(len(experiments), 1, height_ratios=heights))
    for panel, exp, xlabel in zip(panels, experiments, xlabels):
        ax = panel.subplots()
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
        ax.set_title(get_experiment(exp).heading, loc="left")
        ax.set_xlabel(xlabel)
        proxies = [Line2D([], [], ls="", marker="o", ms=7, color=method_color(m), label=method_label(m))
                   for m in methods]
        panel.legend(handles=proxies, loc="outside lower center", ncols=len(proxies), frameon=False,
                     handletextpad=0.3, columnspacing=1.5)
    fig.suptitle(wrap_text("Steps to the success threshold (open marker and arrow: not reached within the budget)",
                           BOOK_WIDTH_IN - 0.2, mpl.rcParams["figure.titlesize"]))
    return save_figure(fig, save_to)


def draw_oracle(ax, records):
    """The oracle of T1 ``records`` of one task (the best buffer entry per instruction, mean over seeds).

    The variants that explore alike share a buffer and so an oracle: one line
    for the uniform GEP's buffer (black, dash-dot) and one per focused GEP
    (grey, dotted and dashed), where there are such records.
    """
    from goalmap.experiments.catalog.trajectory_goals import VARIANTS, oracle_curve, variant

    groups = {}
    for r in records:
        if r["method"] in VARIANTS:
            groups.setdefault(json.dumps(dict(variant(r["method"]).exploration), sort_keys=True), []).append(r)
    styles = iter([dict(color="0.5", ls=":"), dict(color="0.35", ls="--"), dict(color="0.65", ls=(0, (5, 1, 1, 1)))])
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
    return figure_experiment(records, "trajectory-goals", thresholds, save_to=save_to, row_height=3.4,
                             overlay=lambda ax, task_name, recs: draw_oracle(ax, recs))


def figure_other_layout(records, default_records, thresholds: dict, *, save_to=None):
    """Experiment T2's figure: ours on the other layout against GEP steps, with the oracle of its buffers
    (black, dash-dot) and, thin and grey, the same method's mean on the default layout (``default_records``,
    T1's runs of it), where there are such records."""
    from goalmap.experiments.catalog.trajectory_goals import oracle_curve
    from goalmap.experiments.summary import mean_curve

    def overlay(ax, task_name, recs):
        if not recs:
            return
        c = oracle_curve(recs)
        ax.plot(c["x"], c["mean"], color="k", ls="-.", lw=1.4, label=f"oracle (n={len(recs)})", gid="oracle")
        mine = [r for r in default_records if r["task"] == task_name]
        if mine:
            d = mean_curve(mine)
            ax.plot(d["x"], d["mean"], color="0.55", lw=1.2, label=f"ours, default layout (n={len(mine)})",
                    gid="default-layout")

    return figure_experiment(records, "other-layout", thresholds, save_to=save_to, row_height=3.4, overlay=overlay)
