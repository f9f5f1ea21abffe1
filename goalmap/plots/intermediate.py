"""Figures of the 4-D goal space read from the trajectory (chapter 4): the two-leg rule, the relabelled
buffer, and ``Dist_phi``'s map around the demonstrations."""

from __future__ import annotations

import numpy as np

from goalmap.envs.drawing import draw_arena, instruction_colors

__all__ = ["draw_distance_map", "draw_relabelled", "draw_two_leg_fit"]


def draw_two_leg_fit(ax, task, demos, row: int):
    """Demonstration ``row`` of ``demos``, its two legs ``o_0 -> v -> o_T`` and ``v`` (the two-leg rule), with
    the instruction's waypoint ringed. Returns ``v``."""
    from goalmap.method.via import intermediate_points

    k = int(demos.instruction_indices[row])
    color = instruction_colors(task.n_instructions)[k]
    draw_arena(ax, task, instruction=k, labels=False, route=False)
    one = demos.subset([row])
    v, _ = intermediate_points(one)
    path = one.obs[0, : one.lengths[0] + 1]
    ax.plot(path[:, 0], path[:, 1], "o-", color=color, ms=2.5, lw=1.4, zorder=6, gid="demonstration",
            label="demonstration (its steps)")
    ax.plot([path[0, 0], v[0, 0], path[-1, 0]], [path[0, 1], v[0, 1], path[-1, 1]], "--", color="black", lw=1.1,
            zorder=7, gid="two-legs", label="its best two legs")
    ax.plot([v[0, 0]], [v[0, 1]], "*", color="black", ms=12, zorder=8, gid="v", label="$v$")
    return v[0]


def draw_relabelled(ax, task, buffer, entry: int, pairs=((0, 15), (10, 30), (20, 45), (5, 50)), matched=None):
    """Buffer entry ``entry``'s path and a few of its relabelled goals ``(o_t, o_t')``, each an arrow from
    ``o_t`` to ``o_t'`` (steps clipped to the path's end); ``matched``, a 4-D goal, drawn in black (the one
    GSP matched)."""
    draw_arena(ax, task, labels=False)
    L = int(buffer.lengths[entry])
    path = buffer.obs[entry, : L + 1]
    ax.plot(path[:, 0], path[:, 1], "-", color="0.35", lw=1.4, zorder=5, gid="buffer-path", label="a stored path")
    for n, (t, u) in enumerate(pairs):
        t, u = min(t, L), min(u, L)
        ax.annotate("", xy=path[u], xytext=path[t], zorder=7,
                    arrowprops=dict(arrowstyle="->", color="#2ca02c", lw=1.3, shrinkA=0, shrinkB=0))
        ax.plot(*path[[t, u]].T, "o", color="#2ca02c", ms=4, zorder=8, gid="relabelled",
                label="goals $(o_t, o_{t'})$ it reached" if n == 0 else None)
    if matched is not None:
        m = np.asarray(matched, dtype=np.float64).reshape(2, 2)
        ax.annotate("", xy=m[1], xytext=m[0], zorder=9,
                    arrowprops=dict(arrowstyle="->", color="black", lw=1.8, shrinkA=0, shrinkB=0))
        ax.plot(*m.T, "o", color="black", ms=5, zorder=10, gid="matched", label="the goal GSP matched")


def draw_distance_map(ax, follower, task, demos, instruction: int, *, resolution: int = 80):
    """``Dist_phi(c, (v, e))`` for instruction ``instruction``'s code over a grid of ``v`` in the arena, with
    ``e`` fixed at the mean end of its demonstrations; their ``v`` marked. Returns the image."""
    from goalmap.method.via import via_goals

    mine = demos.subset(np.flatnonzero(demos.instruction_indices == instruction))
    goals = via_goals(mine.trajectories())
    end = goals[:, 2:].mean(axis=0)
    low, high = task.obs_bounds
    xs, ys = np.linspace(low[0], high[0], resolution), np.linspace(low[1], high[1], resolution)
    X, Y = np.meshgrid(xs, ys)
    grid = np.column_stack([X.ravel(), Y.ravel(), np.tile(end, (X.size, 1))])
    code = np.asarray(task.instructions[instruction: instruction + 1], dtype=np.float64)
    Z = follower.distance(np.repeat(code, len(grid), axis=0), grid).reshape(X.shape)
    im = ax.imshow(Z, origin="lower", extent=(low[0], high[0], low[1], high[1]), cmap="viridis_r", zorder=0,
                   interpolation="bilinear")
    draw_arena(ax, task, instruction=instruction, labels=False, route=False)
    ax.plot(goals[:, 0], goals[:, 1], "*", color="white", mec="black", ms=10, zorder=8, gid="demo-v",
            label="the demonstrations' $v$")
    return im
