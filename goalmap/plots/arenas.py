"""Arenas, trajectories and the metrics drawn on them (chapter 1; the drawing of an arena itself lives with
the environments, :mod:`goalmap.envs.drawing`)."""

from __future__ import annotations

import numpy as np

from goalmap.core import metrics
from goalmap.envs.drawing import arena_limits, draw_arena, instruction_colors, render_arena_rgb

__all__ = ["arena_limits", "draw_arena", "draw_goal_metric", "draw_instruction_panels", "draw_traj_metric",
           "draw_trajectories", "render_arena_rgb", "short_meaning"]


def draw_trajectories(ax, trajectories, *, color=None, colors=None, alpha=0.6, lw=1.0,
                      end_marker=True):
    """Draw each row's ``obs[:lengths + 1]`` (the steps it took) as one line.

    ``trajectories`` is a :class:`goalmap.Trajectories` (or ``Demos``).
    Colours: ``colors`` (one per row), else ``color`` (all rows), else the
    instruction colours when the rows carry ``instruction_indices`` (demos),
    else the first colour of the cycle. ``end_marker`` adds a dot at each
    ``o_T`` (all of them one scatter). Returns the lines, one per row.
    """
    obs, lengths = np.asarray(trajectories.obs), np.asarray(trajectories.lengths)
    n = len(obs)
    if color is not None and colors is not None:
        raise ValueError("give color or colors, not both")
    if colors is not None:
        colors = list(colors)
        if len(colors) != n:
            raise ValueError(f"colors must hold one colour per trajectory ({n}), got {len(colors)}")
    elif color is not None:
        colors = [color] * n
    elif getattr(trajectories, "instruction_indices", None) is not None:
        idx = np.asarray(trajectories.instruction_indices)
        palette = instruction_colors(int(idx.max()) + 1 if n else 0)
        colors = [palette[k] for k in idx]
    else:
        colors = ["C0"] * n
    lines = []
    for i in range(n):
        xy = obs[i, : lengths[i] + 1]
        (line,) = ax.plot(xy[:, 0], xy[:, 1], "-", color=colors[i], alpha=alpha, lw=lw, zorder=3)
        lines.append(line)
    if end_marker and n:
        final = metrics.final_obs(obs, lengths)
        ax.scatter(final[:, 0], final[:, 1], s=9, c=colors, alpha=min(1.0, alpha + 0.2),
                   zorder=4, linewidths=0, gid="ends")
    return lines


def short_meaning(task, k: int) -> str:
    """A panel title for instruction ``k``: ``"T3"`` or ``"W0 -> T3"``."""
    way, tgt = task.instruction_waypoints[k], task.instruction_targets[k]
    return f"T{tgt}" if way < 0 else f"W{way} \u2192 T{tgt}"


def draw_instruction_panels(axes, task, trajectories=None, *, instruction_indices=None, **kwargs):
    """One panel per instruction: the arena with the instruction highlighted and its rows.

    ``axes`` holds at least ``task.n_instructions`` axes (any shape); the
    panels left over are switched off. Rows of ``trajectories`` go to the
    panel of their instruction (``instruction_indices``, or the rows' own for
    demos), in that instruction's colour; ``kwargs`` go to
    :func:`draw_trajectories`. Returns the panels used.
    """
    axes = np.asarray(axes, dtype=object).ravel()
    n = task.n_instructions
    if len(axes) < n:
        raise ValueError(f"axes must hold at least {n} axes (one per instruction), got {len(axes)}")
    if trajectories is not None and instruction_indices is None:
        instruction_indices = getattr(trajectories, "instruction_indices", None)
        if instruction_indices is None:
            raise ValueError("instruction_indices is needed for trajectories that are not demos")
    palette = instruction_colors(n)
    for k in range(n):
        ax = axes[k]
        draw_arena(ax, task, instruction=k, labels=False)
        ax.set_title(short_meaning(task, k))
        ax.set_xticks([])
        ax.set_yticks([])
        if trajectories is not None:
            rows = np.flatnonzero(np.asarray(instruction_indices) == k)
            draw_trajectories(ax, trajectories.subset(rows), **{"color": palette[k], **kwargs})
    for ax in axes[n:]:
        ax.set_axis_off()
    return list(axes[:n])


def legend_under_axes(ax, **kwargs):
    """``ax``'s legend under the panel, below its tick labels if it has any (inside, it would hide the arena).

    ``kwargs`` go to ``ax.legend``. Returns the legend.
    """
    import matplotlib as mpl
    from matplotlib.font_manager import FontProperties
    from matplotlib.transforms import ScaledTranslation

    rc, gap = mpl.rcParams, 2.0  # points
    if len(ax.get_xticks()) and ax.xaxis.get_tick_params().get("labelbottom", True):
        gap += rc["xtick.major.size"] + rc["xtick.major.pad"] + 1.3 * FontProperties(size=rc["xtick.labelsize"]).get_size()
    below = ax.transAxes + ScaledTranslation(0, -gap / 72, ax.figure.dpi_scale_trans)
    return ax.legend(**{"loc": "upper center", "bbox_to_anchor": (0.5, 0.0), "bbox_transform": below,
                        "frameon": False, "handlelength": 1.5, "borderaxespad": 0.0, **kwargs})


def _one_row(trajectories, row):
    return trajectories.subset(np.array([row]))


def draw_goal_metric(ax, task, trajectories, instruction: int, *, row: int = 0):
    """The goal task's metric on one trajectory: ``o_T`` and its distance to the target.

    Draws the arena with ``instruction`` highlighted, row ``row`` of
    ``trajectories``, ``o_T`` and the line from ``o_T`` to the instructed
    target, labelled with its length. Returns the score, ``task.score``.
    """
    one = _one_row(trajectories, row)
    _, tgt = task.instruction_points([instruction])
    score = float(task.score(one, np.array([instruction]))[0])
    draw_arena(ax, task, instruction=instruction, route=False)
    draw_trajectories(ax, one, color="0.3", alpha=0.9, end_marker=False)
    o_T = one.final[0]
    ax.plot(*zip(o_T, tgt[0]), ":", color="tab:red", lw=1.8, zorder=5, gid="distance",
            label=f"$\\|o_T - \\mathrm{{target}}\\|$ = {score:.3f}")
    ax.plot([o_T[0]], [o_T[1]], "o", color="tab:red", ms=5, zorder=6, gid="o_T")
    ax.annotate("$o_T$", o_T, textcoords="offset points", xytext=(5, -14), color="tab:red")
    legend_under_axes(ax)
    return score


def draw_traj_metric(ax, task, trajectories, instruction: int, *, row: int = 0):
    """The trajectory task's metric on one trajectory: ``t*``, ``d1`` and ``d2``.

    Draws the arena with ``instruction`` highlighted, row ``row`` of
    ``trajectories``, ``o_{t*}`` (the closest approach to the waypoint) with
    the line ``d1`` to the waypoint, and the closest approach to the target
    at or after ``t*`` with the line ``d2``. The terms come from
    :func:`goalmap.core.metrics.traj_terms`. Returns ``{"t_star", "t_target",
    "d1", "d2", "score"}``.
    """
    one = _one_row(trajectories, row)
    way, tgt = task.instruction_points([instruction])
    if np.isnan(way).any():
        raise ValueError(f"task {task.name!r} has no waypoints: draw_traj_metric needs a trajectory task")
    d1, d2, t_star = metrics.traj_terms(one.obs, one.lengths, way, tgt)
    d1, d2, t_star = float(d1[0]), float(d2[0]), int(t_star[0])
    obs, T = one.obs[0].astype(np.float64), int(one.lengths[0])
    t_target = t_star + int(np.argmin(np.linalg.norm(obs[t_star : T + 1] - tgt[0], axis=1)))
    score = float(task.score(one, np.array([instruction]))[0])
    draw_arena(ax, task, instruction=instruction, route=False)
    draw_trajectories(ax, one, color="0.3", alpha=0.9, end_marker=False)
    for t, point, name, d, c in ((t_star, way[0], "d_1", d1, "tab:purple"),
                                 (t_target, tgt[0], "d_2", d2, "tab:red")):
        at = f"$t^*$ = {t}" if name == "d_1" else f"t = {t}"
        ax.plot(*zip(obs[t], point), ":", color=c, lw=1.8, zorder=5, gid=name, label=f"${name}$ = {d:.3f} at {at}")
        ax.plot([obs[t, 0]], [obs[t, 1]], "o", color=c, ms=5, zorder=6, gid=f"o_{name}")
        ax.annotate(f"${name}$", (obs[t] + point) / 2, textcoords="offset points", xytext=(5, -4), color=c)
    legend_under_axes(ax)
    return {"t_star": t_star, "t_target": t_target, "d1": d1, "d2": d2, "score": score}
