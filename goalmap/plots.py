"""Figures of the book: arenas, trajectories, metrics, and the colours they share.

Every drawing function takes a Matplotlib ``ax`` (or an array of axes) and
draws into it; nothing here imports ``pyplot``, so the module works on any
backend, headless included (the environments' ``render()`` uses
:func:`render_arena_rgb` on an offscreen Agg canvas). The notebooks make the
figures (``plt.subplots``) and call these functions.

The file is organised in sections, one per kind of figure; the figures of a
later chapter go in a section of their own at the end.

- Colours: :data:`METHOD_COLORS`, :func:`instruction_colors`.
- Arenas: :func:`draw_arena`.
- Trajectories: :func:`draw_trajectories`, :func:`draw_instruction_panels`.
- Metrics (chapter 1): :func:`draw_goal_metric`, :func:`draw_traj_metric`.
- Rendering: :func:`render_arena_rgb`.
- Tables: :func:`markdown_table`.
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps, patches
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from goalmap import metrics
from goalmap.envs import reacher
from goalmap.envs.masspoint import MassPointConfig
from goalmap.envs.reacher import ReacherConfig

# =====================================================================================
# Colours
# =====================================================================================

#: One colour per method, the same in every figure of the book (tab10 entries).
METHOD_COLORS = {
    "ours": "#1f77b4",  # tab:blue
    "ppo": "#ff7f0e",  # tab:orange
    "bc": "#2ca02c",  # tab:green
    "random": "#7f7f7f",  # tab:gray
}

#: Colours of the arena's fixed parts.
ARENA_COLORS = {
    "wall": "0.2",
    "reach": "0.94",
    "arm": "0.55",
    "target": "0.15",
    "waypoint": "0.45",
    "start": "black",
}


def instruction_colors(n: int) -> list[tuple[float, float, float, float]]:
    """``n`` RGBA colours, one per instruction index: tab10, repeated after ten."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise TypeError(f"n must be an int, got {n!r}")
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    cmap = colormaps["tab10"]
    return [tuple(cmap(k % 10)) for k in range(n)]


# =====================================================================================
# Arenas
# =====================================================================================


def _layout(task_or_env):
    """``(kind, cfg, targets, waypoints, task)`` of a Task, an env or a wrapped env."""
    obj = task_or_env
    if not hasattr(obj, "cfg") and hasattr(obj, "unwrapped"):
        obj = obj.unwrapped  # a gym.make(...) env: its wrappers hide the attributes
    cfg = getattr(obj, "cfg", None)
    if isinstance(cfg, MassPointConfig):
        kind = "masspoint"
    elif isinstance(cfg, ReacherConfig):
        kind = "reacher"
    else:
        raise TypeError(
            f"task_or_env must be a goalmap Task or a goalmap environment, got {type(task_or_env).__name__}"
        )
    task = obj if hasattr(obj, "instruction_points") else None
    return kind, cfg, np.asarray(obj.targets), np.asarray(obj.waypoints), task


def _instruction(task, targets, waypoints, k):
    """``(waypoint or None, target, meaning)`` of instruction ``k``.

    A Task knows its instructions; an environment does not, and then the
    order of :class:`goalmap.Task` is assumed: goal task, instruction ``k``
    is target ``k``; trajectory task, waypoint ``k // n_targets`` then
    target ``k % n_targets``.
    """
    nt, nw = len(targets), len(waypoints)
    n = task.n_instructions if task is not None else (nt if nw == 0 else nt * nw)
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
        raise TypeError(f"instruction must be an int (an instruction index), got {k!r}")
    if not 0 <= k < n:
        raise ValueError(f"instruction must lie in [0, {n}), got {k}")
    if task is not None:
        way, tgt = task.instruction_points([k])
        way = None if np.isnan(way).any() else way[0]
        return way, tgt[0], task.meanings[k]
    if nw == 0:
        return None, targets[k], f"reach target {k}"
    j, i = divmod(int(k), nt)
    return waypoints[j], targets[i], f"pass waypoint {j}, then reach target {i}"


def arena_limits(task_or_env) -> tuple[float, float]:
    """The ``(low, high)`` axis limits that show the whole arena, on both axes."""
    kind, _, _, _, _ = _layout(task_or_env)
    if kind == "masspoint":
        return -1.08, 1.08
    reach = sum(reacher.link_lengths(reacher.load_model()))
    return -1.13 * reach, 1.13 * reach


def draw_arena(ax, task_or_env, *, instruction=None, labels=True, route=True):
    """Draw an arena: its bounds, the start, the targets and the waypoints.

    ``task_or_env`` is a :class:`goalmap.Task` or a goalmap environment (its
    ``.unwrapped`` or the ``gym.make`` wrapper). MassPoint: the walled square
    ``[-1, 1]^2`` and the start with its heading. Reacher: the disc the
    fingertip can reach, the arm's base and the arm in its start pose.
    Targets are drawn at their touch radius ``r_touch``, to scale, with a
    marker at their centre; waypoints with diamonds. ``labels`` writes
    ``T0``, ``T1``, ... and ``W0``, ``W1`` next to them, as in the task's
    meanings ("pass waypoint 0, then reach target 3").

    ``instruction`` (an index) highlights what that instruction asks for:
    rings around its waypoint and target in the instruction's colour, a
    dashed route start -> waypoint -> target (unless ``route=False``), and,
    with ``labels``, its meaning as the title.

    Returns ``ax``. The artists carry ``gid`` ``"wall"``, ``"reach"``,
    ``"start"``, ``"target"``, ``"waypoint"``, ``"instruction"``.
    """
    kind, cfg, targets, waypoints, task = _layout(task_or_env)
    if instruction is not None:  # validated before anything is drawn
        way, tgt, meaning = _instruction(task, targets, waypoints, instruction)
    low, high = arena_limits(task_or_env)
    scale = 1.0 if kind == "masspoint" else high / 1.08  # offsets in arena units
    if kind == "masspoint":
        a = cfg.arena
        ax.add_patch(patches.Rectangle((-a, -a), 2 * a, 2 * a, fill=False, lw=2.5,
                                       ec=ARENA_COLORS["wall"], gid="wall", zorder=1))
        start = np.asarray(cfg.start, dtype=np.float64)
        heading = np.array([np.cos(cfg.start_heading), np.sin(cfg.start_heading)])
        ax.annotate("", xy=start + 0.16 * heading, xytext=start, zorder=4,
                    arrowprops=dict(arrowstyle="->", color=ARENA_COLORS["start"], lw=1.2))
    else:
        l1, l2 = reacher.link_lengths(reacher.load_model())
        ax.add_patch(patches.Circle((0.0, 0.0), l1 + l2, fc=ARENA_COLORS["reach"], ec="0.6",
                                    ls="--", lw=0.8, gid="reach", zorder=0))
        elbow = reacher.fingertip(reacher.START_QPOS, (l1, 0.0))
        start = reacher.fingertip(reacher.START_QPOS, (l1, l2))
        ax.plot([0.0, elbow[0], start[0]], [0.0, elbow[1], start[1]], "-",
                color=ARENA_COLORS["arm"], lw=3, solid_capstyle="round", zorder=1, gid="arm")
        ax.plot([0.0], [0.0], "o", color=ARENA_COLORS["wall"], ms=7, zorder=2, gid="base")
    ax.plot([start[0]], [start[1]], "s", color=ARENA_COLORS["start"], ms=5, zorder=5, gid="start")

    for p in targets:
        ax.add_patch(patches.Circle(p, cfg.r_touch, fc=ARENA_COLORS["target"], alpha=0.25,
                                    ec=ARENA_COLORS["target"], lw=0.8, gid="target", zorder=2))
    ax.plot(targets[:, 0], targets[:, 1], "o", color=ARENA_COLORS["target"], ms=2.5,
            zorder=3, gid="target-centres")
    if len(waypoints):
        ax.plot(waypoints[:, 0], waypoints[:, 1], "D", mfc="white", mec=ARENA_COLORS["waypoint"],
                mew=1.2, ms=5, zorder=3, gid="waypoint")
    if labels:
        off = 0.07 * scale
        for i, p in enumerate(targets):
            ax.text(p[0] + off, p[1] + off, f"T{i}", fontsize=7, color=ARENA_COLORS["target"],
                    zorder=6)
        for j, p in enumerate(waypoints):
            ax.text(p[0] + off, p[1] - 1.6 * off, f"W{j}", fontsize=7,
                    color=ARENA_COLORS["waypoint"], zorder=6)

    if instruction is not None:
        color = instruction_colors(int(instruction) + 1)[int(instruction)]
        ring = max(2.0 * cfg.r_touch, 0.05 * scale)
        points = [start] + ([way] if way is not None else []) + [tgt]
        if route:
            ax.plot(*np.asarray(points).T, "--", color=color, lw=1.0, alpha=0.8, zorder=2,
                    gid="instruction")
        for p in points[1:]:
            ax.add_patch(patches.Circle(p, ring, fill=False, ec=color, lw=2.0, zorder=4,
                                        gid="instruction"))
        if labels:
            ax.set_title(meaning, fontsize=8)

    ax.set_xlim(low, high)
    ax.set_ylim(low, high)
    ax.set_aspect("equal")
    ticks = [-1, 0, 1] if kind == "masspoint" else [-0.2, 0, 0.2]
    ax.set_xticks(ticks)
    ax.set_yticks(ticks)
    ax.tick_params(labelsize=7)
    return ax


# =====================================================================================
# Trajectories
# =====================================================================================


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
        ax.set_title(short_meaning(task, k), fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
        if trajectories is not None:
            rows = np.flatnonzero(np.asarray(instruction_indices) == k)
            draw_trajectories(ax, trajectories.subset(rows), **{"color": palette[k], **kwargs})
    for ax in axes[n:]:
        ax.set_axis_off()
    return list(axes[:n])


# =====================================================================================
# Metrics (chapter 1)
# =====================================================================================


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
    ax.plot(*zip(o_T, tgt[0]), ":", color="tab:red", lw=1.8, zorder=5, gid="distance")
    ax.plot([o_T[0]], [o_T[1]], "o", color="tab:red", ms=5, zorder=6, gid="o_T")
    ax.annotate("$o_T$", o_T, textcoords="offset points", xytext=(5, -10), fontsize=9,
                color="tab:red")
    mid = (o_T + tgt[0]) / 2
    ax.annotate(f"$\\|o_T - \\mathrm{{target}}\\|$ = {score:.3f}", mid, textcoords="offset points",
                xytext=(6, 6), fontsize=8, color="tab:red")
    return score


def draw_traj_metric(ax, task, trajectories, instruction: int, *, row: int = 0):
    """The trajectory task's metric on one trajectory: ``t*``, ``d1`` and ``d2``.

    Draws the arena with ``instruction`` highlighted, row ``row`` of
    ``trajectories``, ``o_{t*}`` (the closest approach to the waypoint) with
    the line ``d1`` to the waypoint, and the closest approach to the target
    at or after ``t*`` with the line ``d2``. The terms come from
    :func:`goalmap.metrics.traj_terms`. Returns ``{"t_star", "t_target",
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
        ax.plot(*zip(obs[t], point), ":", color=c, lw=1.8, zorder=5, gid=name)
        ax.plot([obs[t, 0]], [obs[t, 1]], "o", color=c, ms=5, zorder=6, gid=f"o_{name}")
        label = f"$t^*$ = {t}" if name == "d_1" else f"t = {t}"
        ax.annotate(f"{label}\n${name}$ = {d:.3f}", (obs[t] + point) / 2, textcoords="offset points",
                    xytext=(6, -4), fontsize=8, color=c)
    return {"t_star": t_star, "t_target": t_target, "d1": d1, "d2": d2, "score": score}


# =====================================================================================
# Rendering (the environments' render())
# =====================================================================================


def render_arena_rgb(env, path, *, size: int = 400) -> np.ndarray:
    """An ``(size, size, 3)`` uint8 image of the arena and the path so far.

    ``env`` is a goalmap environment (MassPoint's ``render()`` calls this),
    ``path`` the positions ``(k, 2)`` visited since the reset (may be empty).
    Drawn with :func:`draw_arena` on an offscreen Agg canvas.
    """
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 16:
        raise ValueError(f"size must be an int >= 16 (pixels), got {size!r}")
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    fig = Figure(figsize=(size / 100, size / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    draw_arena(ax, env, labels=True)
    ax.set_axis_off()
    if len(path):
        ax.plot(path[:, 0], path[:, 1], "-", color=METHOD_COLORS["ours"], lw=1.5, zorder=5)
        ax.plot([path[-1, 0]], [path[-1, 1]], "o", color=METHOD_COLORS["ours"], ms=6, zorder=6)
    canvas.draw()
    rgb = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    fig.clear()
    return rgb


# =====================================================================================
# Tables
# =====================================================================================


def markdown_table(header, rows) -> str:
    """A Markdown table (for ``IPython.display.Markdown``) from a header and rows of cells."""
    header = [str(h) for h in header]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        cells = [str(c) for c in r]
        if len(cells) != len(header):
            raise ValueError(f"every row must have {len(header)} cells, got {len(cells)}: {cells}")
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


# =====================================================================================
# Figures of later chapters: add a section per chapter below.
# =====================================================================================


# --- exploration ---
# Chapter 2: the goals a Goal Exploration Process reached, and its curves.


def goal_positions(goals) -> np.ndarray:
    """The positions drawn for ``(n, goal_dim)`` goals: the last two columns.

    A goal task's goal is ``o_T``; a trajectory task's is ``(o_mid, o_T)``,
    and its final-position half ``o_T`` is what the figures draw.
    """
    goals = np.asarray(goals, dtype=np.float64)
    if goals.ndim != 2 or goals.shape[1] < 2:
        raise ValueError(f"goals must have shape (n, goal_dim) with goal_dim >= 2, got {goals.shape}")
    return goals[:, -2:]


def draw_goals(ax, goals, *, c=None, color=None, s=4.0, alpha=0.8, cmap="viridis", vmin=None, vmax=None,
               label=None):
    """Scatter goals (their final-position half, see :func:`goal_positions`) into ``ax``.

    ``c`` colours by value through ``cmap`` (e.g. the step count at which
    each goal was reached), else ``color`` (default: the method colour of
    ``"ours"``). Draw the arena first with :func:`draw_arena`. Returns the
    scatter (``gid="goals"``).
    """
    xy = goal_positions(goals)
    if c is not None and color is not None:
        raise ValueError("give c or color, not both")
    kw = {"c": np.asarray(c), "cmap": cmap, "vmin": vmin, "vmax": vmax} if c is not None else {
        "color": METHOD_COLORS["ours"] if color is None else color}
    return ax.scatter(xy[:, 0], xy[:, 1], s=s, alpha=alpha, linewidths=0, zorder=4, gid="goals",
                      label=label, **kw)


def draw_exploration_snapshots(axes, task, buffer, at_steps, *, s=4.0, cmap="viridis"):
    """One panel per step count: the arena and the goals the buffer held after that many steps.

    ``axes`` holds at least ``len(at_steps)`` axes; ``buffer`` is a
    :class:`goalmap.buffer.Buffer` of ``task``. Each goal is coloured by the
    step count at which it was reached (one colour scale over all panels), so
    the later panels show where exploration went last. Returns the scatters.
    """
    axes = np.asarray(axes, dtype=object).ravel()
    at = [int(a) for a in at_steps]
    if len(axes) < len(at):
        raise ValueError(f"axes must hold at least {len(at)} axes (one per step count), got {len(axes)}")
    counts = np.asarray(buffer.step_counts)
    vmax = max(at) if at else 1
    out = []
    for ax, steps in zip(axes, at):
        m = int(np.searchsorted(counts, steps, side="right"))
        draw_arena(ax, task, labels=False)
        out.append(draw_goals(ax, buffer.goals[:m], c=counts[:m], s=s, cmap=cmap, vmin=0, vmax=vmax))
        ax.set_title(f"{steps:,} steps: {m} goals", fontsize=8)
    for ax in axes[len(at):]:
        ax.set_axis_off()
    return out


def draw_seed_curve(ax, steps, values, *, label=None, color=None, level=0.95, log_x=True):
    """A curve over seeds: the mean of the rows of ``values`` and a ``level`` t-interval band.

    ``values`` is ``(n_seeds, len(steps))``; with one seed, no band. Returns
    the mean line.
    """
    from scipy import stats

    steps = np.asarray(steps, dtype=np.float64)
    values = np.atleast_2d(np.asarray(values, dtype=np.float64))
    if values.shape[1] != len(steps):
        raise ValueError(f"values must have shape (n_seeds, {len(steps)}), got {values.shape}")
    mean = values.mean(axis=0)
    (line,) = ax.plot(steps, mean, "-", color=color, label=label, lw=1.6, zorder=3)
    n = len(values)
    if n > 1:
        half = stats.t.ppf(0.5 + level / 2, n - 1) * values.std(axis=0, ddof=1) / np.sqrt(n)
        ax.fill_between(steps, mean - half, mean + half, color=line.get_color(), alpha=0.2, lw=0,
                        zorder=2, gid="interval")
    if log_x:
        ax.set_xscale("log")
    ax.set_xlabel("environment steps")
    return line


# --- experiments ---
# One function per figure of the paper. Each draws a 2 x 2 grid (MassPoint and
# Reacher, goal and trajectory task) from results records (see
# goalmap.experiments.runner), the mean over seeds with a 95% interval,
# log-scale steps and the success threshold, and can save PNG and SVG.

EXPERIMENT_TITLES = {
    "data-efficiency": "Data efficiency (E1, paper Fig. 2)",
    "instruction-swap": "Unfamiliar instruction set (E2, paper Fig. 3)",
    "action-swap": "New action space (E3, paper Fig. 4)",
    "noise-ablation": "GEP noise ablation (E4, paper section 4.5)",
}
EXPERIMENT_XLABELS = {
    "data-efficiency": "environment steps (ours: GEP; PPO: training; BC: demonstrations)",
    "instruction-swap": "adaptation steps (ours, BC: new demonstrations; PPO: training)",
    "action-swap": "environment steps in the new action space",
    "noise-ablation": "GEP environment steps",
}
NOISE_COLORS = {"ours-sigma0.01": "#9ecae1", "ours-sigma0.1": "#1f77b4", "ours-sigma0.5": "#08306b"}


def method_color(method: str):
    """The colour of a method (noise variants of ours in shades of ours' colour)."""
    return NOISE_COLORS.get(method) or METHOD_COLORS.get(method.split("-")[0], "#7f7f7f")


def method_label(method: str) -> str:
    """``ours-sigma0.5`` -> ``ours, sigma = 0.5``; ``ppo`` -> ``PPO``."""
    if method.startswith("ours-sigma"):
        return "ours, $\\sigma$ = " + method.removeprefix("ours-sigma")
    return {"ours": "ours", "ppo": "PPO", "bc": "BC"}.get(method, method)


def save_figure(fig, save_to=None):
    """Write ``fig`` to ``save_to`` + ``.png`` and ``.svg`` (``save_to`` a path without suffix; ``None``:
    nothing) and return it."""
    if save_to is not None:
        from pathlib import Path

        save_to = Path(save_to)
        save_to.parent.mkdir(parents=True, exist_ok=True)
        for suffix in (".png", ".svg"):
            fig.savefig(save_to.with_suffix(suffix), dpi=120)
    return fig


def draw_experiment_panel(ax, records, task_name: str, threshold: float, *, x: str = "steps"):
    """One panel: every method's curve on ``task_name`` (mean, 95% interval), and the threshold."""
    from goalmap.experiments.summary import group, mean_curve

    mine = [r for r in records if r["task"] == task_name]
    for (method,), recs in sorted(group(mine, keys=("method",)).items()):
        c = mean_curve(recs, x)
        if len(c["x"]) == 0:
            continue
        color = method_color(method)
        ax.plot(c["x"], c["mean"], "-o", ms=3, lw=1.6, color=color,
                label=f"{method_label(method)} (n={c['n']})", gid=f"curve-{method}")
        if c["n"] > 1:
            ax.fill_between(c["x"], c["low"], c["high"], color=color, alpha=0.2, lw=0, gid="interval")
    ax.axhline(threshold, color="k", ls="--", lw=0.8, gid="threshold")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_title(task_name)
    ax.set_ylabel("score (lower is better)")
    ax.grid(True, which="major", alpha=0.3)


def figure_experiment(records, experiment: str, thresholds: dict, *, save_to=None, tasks=None):
    """The figure of ``experiment``: a 2 x 2 grid over the four tasks.

    ``thresholds`` maps task names to success thresholds. With ``save_to`` (a
    path without suffix) the figure is also written as PNG and SVG. Returns
    the matplotlib figure.
    """
    from matplotlib.figure import Figure

    from goalmap.tasks import TASK_NAMES

    tasks = list(tasks or TASK_NAMES)
    recs = [r for r in records if r["experiment"] == experiment]
    fig = Figure(figsize=(10, 7.5), layout="constrained")
    axes = fig.subplots(2, 2, squeeze=False).ravel()
    for ax, task_name in zip(axes, tasks):
        draw_experiment_panel(ax, recs, task_name, thresholds[task_name])
        ax.set_xlabel(EXPERIMENT_XLABELS.get(experiment, "steps"), fontsize=8)
    handles, labels = {}, {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            key = lab.split(" (n=")[0]
            handles.setdefault(key, h)
            labels.setdefault(key, lab)
    if handles:
        fig.legend(list(handles.values()), list(labels.values()), loc="outside lower center",
                   ncols=len(handles), frameon=False)
    fig.suptitle(EXPERIMENT_TITLES.get(experiment, experiment) + "  (dashed: success threshold)")
    return save_figure(fig, save_to)


def figure_steps_to_threshold(rows, *, save_to=None):
    """Steps to the success threshold of every experiment, task and method, on one log axis.

    ``rows`` are :func:`goalmap.experiments.report.steps_data`'s. A filled
    marker is where the mean score first reaches the threshold; an open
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
        ax.set_title(EXPERIMENT_TITLES.get(exp, exp), fontsize=10, loc="left")
        ax.set_xlabel(EXPERIMENT_XLABELS.get(exp, "steps") + " to the threshold", fontsize=8)
        from matplotlib.lines import Line2D

        proxies = [Line2D([], [], ls="", marker="o", ms=7, color=method_color(m), label=method_label(m))
                   for m in methods]
        ax.legend(handles=proxies, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False, fontsize=8)
    fig.suptitle("Steps to the success threshold (open marker and arrow: not reached within the budget)",
                 fontsize=10)
    return save_figure(fig, save_to)


def figure_data_efficiency(records, thresholds, **kw):
    """E1 (paper Fig. 2): score against environment steps, ours vs PPO vs BC."""
    return figure_experiment(records, "data-efficiency", thresholds, **kw)


def figure_instruction_swap(records, thresholds, **kw):
    """E2 (paper Fig. 3): score against adaptation data after switching instruction sets."""
    return figure_experiment(records, "instruction-swap", thresholds, **kw)


def figure_action_swap(records, thresholds, **kw):
    """E3 (paper Fig. 4): score against environment steps in the new action space."""
    return figure_experiment(records, "action-swap", thresholds, **kw)


def figure_noise_ablation(records, thresholds, **kw):
    """E4 (paper section 4.5): ours' score against GEP steps for each noise level."""
    return figure_experiment(records, "noise-ablation", thresholds, **kw)


# --- follower ---
# Chapters 3 and 4: the encoders, Dist_phi over the arena, CEM step by step, and the
# instructions followed (also the figure of ``goalmap follow``).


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

    Reacher cells the fingertip cannot reach are blanked when
    ``reach_only``. ``instruction`` is highlighted as in :func:`draw_arena`.
    Returns the mesh (``gid="heatmap"``).
    """
    values = np.asarray(values, dtype=np.float64)
    if values.size != len(xs) * len(ys):
        raise ValueError(f"values must hold len(ys) * len(xs) = {len(xs) * len(ys)} cells, got {values.size}")
    grid = values.reshape(len(ys), len(xs)).copy()
    kind, _, _, _, _ = _layout(task)
    if kind == "reacher" and reach_only:
        reach = sum(reacher.link_lengths(reacher.load_model()))
        X, Y = np.meshgrid(xs, ys)
        grid[np.hypot(X, Y) > reach] = np.nan
    mesh = ax.pcolormesh(xs, ys, grid, cmap=cmap, vmin=vmin, vmax=vmax, shading="nearest", zorder=0,
                         gid="heatmap", rasterized=True)
    draw_arena(ax, task, instruction=instruction, labels=False, route=False)
    return mesh


def draw_cem_iterations(axes, task, result, *, row: int = 0, iterations=None, background=None):
    """CEM (Algorithm 2) step by step for problem ``row`` of a recorded :class:`goalmap.cem.CEMResult`.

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
        ax.set_title(f"iteration {t + 1}: max sigma {sigma:.3g}", fontsize=8)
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


def draw_training_curves(ax, curves: dict, *, ylabel: str = "loss", log_y: bool = True):
    """One line per ``label -> values`` (one value per epoch), e.g. training and held-out loss."""
    lines = []
    for label, values in curves.items():
        values = np.asarray(values, dtype=np.float64)
        (line,) = ax.plot(np.arange(1, len(values) + 1), values, label=label)
        lines.append(line)
    if log_y:
        ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel(ylabel)
    ax.legend(frameon=False, fontsize=8)
    return lines


def draw_followed(axes, task, trajectories, scores, *, demos=None):
    """Every instruction followed: one panel per instruction (see :func:`draw_instruction_panels`).

    Row ``k`` of ``trajectories`` is the followed trajectory of instruction
    ``k``, drawn in its colour, with ``scores[k]`` and whether it is a
    success in the title; ``demos`` (optional) are drawn thin and grey
    underneath. Returns the panels used.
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
            from goalmap.tasks import Trajectories  # demos' observations only

            rows = np.flatnonzero(np.asarray(demos.instruction_indices) == k)
            shown = Trajectories(np.asarray(demos.obs)[rows], np.asarray(demos.lengths)[rows])
            draw_trajectories(ax, shown, color="0.55", alpha=0.5, lw=0.7, end_marker=False)
        draw_trajectories(ax, trajectories.subset(np.array([k])), color=palette[k], alpha=0.95, lw=1.8)
        ax.set_title(f"{short_meaning(task, k)}: {scores[k]:.3f} {'ok' if ok[k] else 'miss'}", fontsize=8)
    return panels


def draw_score_bars(ax, task, scores: dict):
    """Grouped bars: ``label -> (n_instructions,)`` scores per instruction, and the success threshold."""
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
    ax.set_xticklabels([short_meaning(task, k) for k in range(n)], rotation=45 if n > 5 else 0, fontsize=7)
    ax.set_ylabel("score (lower is better)")
    ax.legend(frameon=False, fontsize=7)
    return bars
