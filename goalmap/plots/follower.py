"""Chapters 3 and 4: the encoders, ``Dist_phi`` over the arena, CEM step by step, and the instructions
followed (also the figure of ``goalmap follow``)."""

from __future__ import annotations

import numpy as np

from goalmap.core.trajectories import Trajectories
from goalmap.envs.drawing import draw_arena, instruction_colors, layout
from goalmap.plots.arenas import draw_instruction_panels, draw_trajectories, legend_under_axes, short_meaning
from goalmap.plots.exploration import goal_positions

__all__ = ["PICK_COLORS", "draw_cem_iterations", "draw_followed", "draw_heatmap", "draw_picks", "draw_reconstructions",
           "draw_score_bars", "draw_training_curves", "followed_figsize", "goal_grid"]

#: Colours of the rules of :func:`draw_picks`, in order (tab10 entries no method uses).
PICK_COLORS = ("#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf")


def goal_grid(task, resolution: int = 61, *, o_mid=None):
    """A grid of goals over the arena for heat maps: ``(xs, ys, goals)``.

    ``goals`` is ``(resolution**2, goal_dim)``, row-major over ``(ys, xs)``.
    A goal task's goal is the position; for a trajectory task the grid spans
    ``o_T`` and ``o_mid`` is held at the given ``(2,)`` point (for instance
    the instruction's waypoint).
    """
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or resolution < 2:
        raise ValueError(f"resolution must be an int >= 2, got {resolution!r}")
    low, high = (np.asarray(b, dtype=np.float64) for b in task.goal_bounds)
    xs = np.linspace(low[-2], high[-2], resolution)
    ys = np.linspace(low[-1], high[-1], resolution)
    xy = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    if task.goal_dim == 2:
        return xs, ys, xy
    if o_mid is None:
        raise ValueError(f"task {task.name!r} has {task.goal_dim}-D goals (o_mid, o_T): give o_mid")
    o_mid = np.asarray(o_mid, dtype=np.float64)
    if o_mid.shape != (2,):
        raise ValueError(f"o_mid must be one (x, y) point, got shape {o_mid.shape}")
    return xs, ys, np.concatenate([np.broadcast_to(o_mid, xy.shape), xy], axis=1)


def draw_heatmap(ax, task, values, xs, ys, *, instruction=None, cmap="magma_r", vmin=None, vmax=None,
                 reach_only=True):
    """A heat map of ``values`` (``len(ys) * len(xs)``, as from :func:`goal_grid`) under the arena.

    Cells outside an arena that is a disc (Reacher's reach, its record's
    ``disc``) are blanked when ``reach_only``. ``instruction`` is highlighted as in :func:`draw_arena`.
    Returns the mesh (``gid="heatmap"``).
    """
    values = np.asarray(values, dtype=np.float64)
    if values.size != len(xs) * len(ys):
        raise ValueError(f"values must hold len(ys) * len(xs) = {len(xs) * len(ys)} cells, got {values.size}")
    grid = values.reshape(len(ys), len(xs)).copy()
    env = layout(task)[0]
    if env.disc and reach_only:
        X, Y = np.meshgrid(xs, ys)
        grid[np.hypot(X, Y) > env.half_width] = np.nan
    # above the arena's filled background (Reacher's reach disc, zorder 0), below its drawing (zorder >= 1)
    mesh = ax.pcolormesh(xs, ys, grid, cmap=cmap, vmin=vmin, vmax=vmax, shading="nearest", zorder=0.5,
                         gid="heatmap", rasterized=True)
    draw_arena(ax, task, instruction=instruction, labels=False, route=False)
    return mesh


def draw_cem_iterations(axes, task, result, *, row: int = 0, iterations=None, background=None):
    """CEM (Algorithm 2) step by step for problem ``row`` of a recorded :class:`goalmap.method.cem.CEMResult`.

    One panel per iteration in ``iterations`` (default: up to as many as
    ``axes``, spread over the run): the samples (grey), the elites (the
    instruction's colour) and the refitted mean (a cross). Goals of more
    than two dimensions are drawn by their final-position half.
    ``background`` is ``(xs, ys, values)`` for a heat map under every panel.
    Returns the panels used.
    """
    hist = result.history
    if hist is None:
        raise ValueError("result has no history: run cem(..., record=True)")
    axes = np.asarray(axes, dtype=object).ravel()
    n_it = len(hist["samples"])
    if iterations is None:
        iterations = np.unique(np.linspace(0, n_it - 1, min(len(axes), n_it)).round().astype(int))
    iterations = [int(t) for t in iterations]
    if len(axes) < len(iterations) or any(not 0 <= t < n_it for t in iterations):
        raise ValueError(f"need one axis per iteration, each in [0, {n_it})")
    color = instruction_colors(max(task.n_instructions, row + 1))[row]
    for ax, t in zip(axes, iterations):
        if background is not None:
            draw_heatmap(ax, task, background[2], background[0], background[1])
        else:
            draw_arena(ax, task, labels=False)
        X = goal_positions(hist["samples"][t][row])
        E = goal_positions(hist["elites"][t][row])
        mu = goal_positions(hist["mu"][t][row][None])[0]
        ax.scatter(X[:, 0], X[:, 1], s=4, color="0.55", alpha=0.6, linewidths=0, zorder=4, gid="samples")
        ax.scatter(E[:, 0], E[:, 1], s=10, color=color, linewidths=0, zorder=5, gid="elites")
        ax.plot([mu[0]], [mu[1]], "x", color="black", ms=7, mew=2, zorder=6, gid="mu")
        sigma = float(np.max(hist["sigma"][t][row]))
        ax.set_title(f"iteration {t + 1}: max sigma {sigma:.3g}")
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in axes[len(iterations):]:
        ax.set_axis_off()
    return list(axes[: len(iterations)])


def draw_reconstructions(ax, task, trajectories, reconstructions, *, colors=None):
    """Trajectories (solid) and their autoencoder reconstructions (dashed), over the arena.

    ``reconstructions`` is ``(n, T + 1, 2)`` (``TrajectoryEncoder.reconstruct``);
    both are drawn over each row's valid steps. Returns ``ax``.
    """
    obs, lengths = np.asarray(trajectories.obs), np.asarray(trajectories.lengths)
    rec = np.asarray(reconstructions)
    if rec.shape != obs.shape:
        raise ValueError(f"reconstructions must have the trajectories' shape {obs.shape}, got {rec.shape}")
    colors = list(colors) if colors is not None else [f"C{i % 10}" for i in range(len(obs))]
    draw_arena(ax, task, labels=False)
    for i in range(len(obs)):
        L = lengths[i] + 1
        ax.plot(obs[i, :L, 0], obs[i, :L, 1], "-", color=colors[i], lw=1.4, alpha=0.9, zorder=3, gid="original")
        ax.plot(rec[i, :L, 0], rec[i, :L, 1], "--", color=colors[i], lw=1.2, alpha=0.9, zorder=3,
                gid="reconstruction")
    return ax


def _sparse_log_labels(ax):
    """Label a log y axis with plain numbers, at 1, 2, 3 or 5 times a power of ten, as many as fit.

    Matplotlib's default labels up to four minor ticks per decade when the axis
    spans about one decade, and at the book's text size those labels overlap:
    here the labels are the densest of these sets whose neighbours stay two
    text heights apart, at the panel's size when it is drawn.
    """
    import matplotlib as mpl
    from matplotlib.font_manager import FontProperties
    from matplotlib.ticker import FuncFormatter

    sets = (((1, 2, 3, 4, 5, 6, 7, 8, 9), np.log10(10 / 9)), ((1, 2, 3, 5), np.log10(3 / 2)),
            ((1, 2, 5), np.log10(2)), ((1, 3), np.log10(3)), ((1,), 1.0))

    size = FontProperties(size=mpl.rcParams["ytick.labelsize"]).get_size()  # points, as the labels are drawn

    def label(v, _):
        lo, hi = sorted(ax.get_ylim())
        if v <= 0 or lo <= 0:
            return f"{v:g}"
        per_decade = ax.bbox.height / max(np.log10(hi / lo), 1e-9)  # pixels
        keep = next((k for k, gap in sets if gap * per_decade >= 2 * size * ax.figure.dpi / 72), (1,))
        lead = v / 10 ** np.floor(np.log10(v) + 1e-9)
        return f"{v:g}" if any(abs(lead - k) < 1e-6 for k in keep) else ""

    ax.yaxis.set_major_formatter(FuncFormatter(label))
    ax.yaxis.set_minor_formatter(FuncFormatter(label))


def draw_training_curves(ax, curves: dict, *, ylabel: str = "loss", log_y: bool = True, legend: bool = True):
    """One line per ``label -> values`` (one value per epoch), e.g. training and held-out loss.

    ``log_y`` draws the values on a log scale, labelled with plain numbers.
    ``legend=False`` leaves the legend out (several panels can share one,
    drawn from ``ax.get_legend_handles_labels()``). Returns the lines.
    """
    lines = []
    for label, values in curves.items():
        values = np.asarray(values, dtype=np.float64)
        (line,) = ax.plot(np.arange(1, len(values) + 1), values, label=label)
        lines.append(line)
    if log_y:
        ax.set_yscale("log")
        _sparse_log_labels(ax)
    ax.set_xlabel("epoch")
    ax.set_ylabel(ylabel)
    if legend:
        ax.legend(frameon=False)
    return lines


def followed_figsize(task) -> tuple[float, float]:
    """The size (inches) of :func:`draw_followed`'s figure with its legend: five panels a row."""
    n = task.n_instructions
    return 2.4 * min(5, n), 2.6 * int(np.ceil(n / 5)) + 0.7


def draw_followed(axes, task, trajectories, scores, *, demos=None, legend: bool = False):
    """Every instruction followed: one panel per instruction (see :func:`draw_instruction_panels`).

    Row ``k`` of ``trajectories`` is the followed trajectory of instruction
    ``k``, drawn in its colour, with ``scores[k]`` and whether it is a
    success in the title ("ok": the score is at most the task's
    success threshold, else "miss"); ``demos`` (optional) are drawn thin and grey
    underneath. ``legend`` adds, under the panels, a legend of the figure
    saying what the lines, the rings and "ok" mean (give the figure
    ``layout="constrained"`` to keep titles and legend inside it, as
    ``goalmap follow`` does). Returns the panels used.
    """
    scores = np.asarray(scores, dtype=np.float64)
    n = task.n_instructions
    if len(trajectories) != n or scores.shape != (n,):
        raise ValueError(f"need one trajectory and one score per instruction ({n}), got "
                         f"{len(trajectories)} and {scores.shape}")
    panels = draw_instruction_panels(axes, task)
    palette = instruction_colors(n)
    ok = task.success(scores)
    for k, ax in enumerate(panels):
        if demos is not None:
            rows = np.flatnonzero(np.asarray(demos.instruction_indices) == k)
            shown = Trajectories(np.asarray(demos.obs)[rows], np.asarray(demos.lengths)[rows])
            draw_trajectories(ax, shown, color="0.55", alpha=0.5, lw=0.7, end_marker=False)
        draw_trajectories(ax, trajectories.subset(np.array([k])), color=palette[k], alpha=0.95, lw=1.8)
        ax.set_title(f"{short_meaning(task, k)}: {scores[k]:.3f} {'ok' if ok[k] else 'miss'}")
    if legend and panels:
        _followed_legend(panels[0].figure, task, palette, demos is not None)
    return panels


def _followed_legend(fig, task, palette, demos: bool):
    """The legend of :func:`draw_followed`'s figure, under its panels."""
    from matplotlib.lines import Line2D

    from goalmap.envs.drawing import ARENA_COLORS

    asks = "waypoint and target" if task.kind == "traj" else "target"
    handles = [Line2D([], [], color=palette[0], lw=1.8, marker="o", ms=3,
                      label="followed, in its instruction's colour (end: dot)")]
    if demos:
        handles.append(Line2D([], [], color="0.55", alpha=0.7, lw=0.9, label="demonstrations"))
    handles += [
        Line2D([], [], ls="none", marker="o", ms=9, mfc="none", mec=palette[0], mew=2.0,
               label=f"the instructed {asks} (ring)"),
        Line2D([], [], ls="none", marker="o", ms=7, mfc=ARENA_COLORS["target"], alpha=0.35,
               mec=ARENA_COLORS["target"], label="targets, at their touch radius"),
        Line2D([], [], ls="none", label=f"ok: score \u2264 {task.success_threshold:g} (success); miss: above"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 3), frameon=False,
               handlelength=1.6, fontsize="small")


def draw_score_bars(ax, task, scores: dict):
    """Grouped bars: ``label -> (n_instructions,)`` scores per instruction, and the success threshold.

    The legend is beside the panel, on its right, where it hides no bar."""
    n = task.n_instructions
    width = 0.8 / max(1, len(scores))
    bars = []
    for i, (label, values) in enumerate(scores.items()):
        values = np.asarray(values, dtype=np.float64)
        if values.shape != (n,):
            raise ValueError(f"scores[{label!r}] must have shape ({n},), got {values.shape}")
        bars.append(ax.bar(np.arange(n) + (i - (len(scores) - 1) / 2) * width, values, width, label=label))
    ax.axhline(task.success_threshold, color="0.3", ls="--", lw=1, label="success threshold")
    ax.set_xticks(np.arange(n))
    ax.set_xticklabels([short_meaning(task, k) for k in range(n)], rotation=45 if n > 5 else 0)
    ax.set_ylabel("score (lower is better)")
    ax.legend(frameon=False, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)  # beside the bars
    return bars


def draw_picks(axes, task, buffer, demos, picks: dict, scores=None):
    """Per instruction, the buffer trajectories that several rules pick, over the demonstrations.

    ``picks`` maps a rule's name to ``(n_instructions,)`` buffer indices (as
    :func:`goalmap.method.analysis.reference_picks` returns); ``scores``, the
    ``(n_instructions, len(buffer))`` metric (:func:`goalmap.method.analysis.buffer_scores`),
    adds each pick's score to the legend. Demonstrations are thin and grey;
    the rules' picks are drawn in :data:`PICK_COLORS`, with a legend under each
    panel. Returns the panels.
    """
    if len(picks) > len(PICK_COLORS):
        raise ValueError(f"picks holds {len(picks)} rules; at most {len(PICK_COLORS)} can be drawn")
    panels = draw_instruction_panels(axes, task)
    tr = buffer.trajectories()
    for k, ax in enumerate(panels):
        rows = np.flatnonzero(np.asarray(demos.instruction_indices) == k)
        shown = Trajectories(np.asarray(demos.obs)[rows], np.asarray(demos.lengths)[rows])
        draw_trajectories(ax, shown, color="0.45", alpha=0.6, lw=0.7, end_marker=False)
        for (rule, idx), color in zip(picks.items(), PICK_COLORS):
            (line,) = draw_trajectories(ax, tr.subset(np.array([idx[k]])), color=color, alpha=0.95, lw=1.6)
            label = rule if scores is None else f"{rule}: {scores[k, idx[k]]:.2f}"
            line.set_label(label)
        legend_under_axes(ax, handlelength=1.2)
    return panels
