"""Drawing an arena: its fixed parts (from its record), its targets and waypoints, an instruction.

Every function draws into a Matplotlib ``ax``; nothing here imports
``pyplot``, so it works on any backend, headless included (MassPoint's
``render()`` draws with :func:`render_arena_rgb` on an offscreen Agg canvas).
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps, patches
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from goalmap.core.checks import check_int
from goalmap.envs.base import Environment, get_environment

#: Colours of the arena's fixed parts.
ARENA_COLORS = {
    "wall": "0.2",
    "reach": "0.94",
    "arm": "0.55",
    "target": "0.15",
    "waypoint": "0.45",
    "start": "black",
}
#: Colour of the path in :func:`render_arena_rgb`.
PATH_COLOR = "#1f77b4"


def instruction_colors(n: int) -> list[tuple[float, float, float, float]]:
    """``n`` RGBA colours, one per instruction index: tab10, repeated after ten."""
    check_int(n, "n", 0)
    cmap = colormaps["tab10"]
    return [tuple(cmap(k % 10)) for k in range(n)]


def layout(task_or_env):
    """``(environment, cfg, targets, waypoints, task)`` of a Task, an env or a wrapped env."""
    obj = task_or_env
    if not hasattr(obj, "cfg") and hasattr(obj, "unwrapped"):
        obj = obj.unwrapped  # a gym.make(...) env: its wrappers hide the attributes
    env = getattr(obj, "environment", None)
    if not isinstance(env, Environment):
        name = getattr(obj, "environment_name", None)
        if name is None or not hasattr(obj, "cfg"):
            raise TypeError(
                f"task_or_env must be a goalmap Task or a goalmap environment, got {type(task_or_env).__name__}"
            )
        env = get_environment(name)
    task = obj if hasattr(obj, "instruction_points") else None
    return env, obj.cfg, np.asarray(obj.targets), np.asarray(obj.waypoints), task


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
    return layout(task_or_env)[0].limits


def draw_arena(ax, task_or_env, *, instruction=None, labels=True, route=True):
    """Draw an arena: its fixed parts, the start, the targets and the waypoints.

    ``task_or_env`` is a :class:`goalmap.Task` or a goalmap environment (its
    ``.unwrapped`` or the ``gym.make`` wrapper). The fixed parts come from the
    environment's record (:attr:`goalmap.envs.Environment.draw`): MassPoint's
    walled square and the start with its heading, Reacher's reachable disc and
    the arm in its start pose. Targets are drawn at their touch radius
    ``r_touch``, to scale, with a marker at their centre; waypoints with
    diamonds. ``labels`` writes ``T0``, ``T1``, ... and ``W0``, ``W1`` next to
    them, as in the task's meanings ("pass waypoint 0, then reach target 3").

    ``instruction`` (an index) highlights what that instruction asks for:
    rings around its waypoint and target in the instruction's colour, a
    dashed route start -> waypoint -> target (unless ``route=False``), and,
    with ``labels``, its meaning as the title.

    Returns ``ax``. The artists carry ``gid`` ``"wall"``, ``"reach"``,
    ``"start"``, ``"target"``, ``"waypoint"``, ``"instruction"``.
    """
    env, cfg, targets, waypoints, task = layout(task_or_env)
    if instruction is not None:  # validated before anything is drawn
        way, tgt, meaning = _instruction(task, targets, waypoints, instruction)
    low, high = env.limits
    scale = high / 1.08  # label offsets in units of the arena's size
    start = np.asarray(env.draw(ax, cfg), dtype=np.float64)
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
            ax.text(p[0] + off, p[1] + off, f"T{i}", color=ARENA_COLORS["target"], zorder=6)
        for j, p in enumerate(waypoints):
            ax.text(p[0] + off, p[1] - off, f"W{j}", va="top", color=ARENA_COLORS["waypoint"], zorder=6)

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
            ax.set_title(meaning)

    ax.set_xlim(low, high)
    ax.set_ylim(low, high)
    ax.set_aspect("equal")
    ax.set_xticks(list(env.ticks))
    ax.set_yticks(list(env.ticks))
    return ax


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
        ax.plot(path[:, 0], path[:, 1], "-", color=PATH_COLOR, lw=1.5, zorder=5)
        ax.plot([path[-1, 0]], [path[-1, 1]], "o", color=PATH_COLOR, ms=6, zorder=6)
    canvas.draw()
    rgb = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    fig.clear()
    return rgb
