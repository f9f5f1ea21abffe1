"""Chapter 2: the goals a Goal Exploration Process reached, and its curves."""

from __future__ import annotations

import numpy as np

from goalmap.envs.drawing import draw_arena
from goalmap.plots.style import METHOD_COLORS

__all__ = ["draw_exploration_snapshots", "draw_goals", "draw_seed_curve", "goal_positions"]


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


def draw_exploration_snapshots(axes, task, buffer, at_steps, *, s=4.0, cmap="viridis", ticks=True):
    """One panel per step count: the arena and the goals the buffer held after that many steps.

    ``axes`` holds at least ``len(at_steps)`` axes; ``buffer`` is a
    :class:`goalmap.method.buffer.Buffer` of ``task``. Each goal is coloured by the
    step count at which it was reached (one colour scale over all panels), so
    the later panels show where exploration went last. Each title gives the
    step count and the number of goals, on two lines; ``ticks=False`` drops the
    axis ticks (for panels too narrow for them). Returns the scatters.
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
        ax.set_title(f"{steps:,} steps\n{m} goals")
        if not ticks:
            ax.set_xticks([])
            ax.set_yticks([])
    for ax in axes[len(at):]:
        ax.set_axis_off()
    return out


def draw_seed_curve(ax, steps, values, *, label=None, color=None, level=0.95, log_x=True):
    """A curve over seeds: the mean of the rows of ``values`` and a ``level`` interval band (the percentile
    bootstrap of the mean, :func:`goalmap.experiments.judging.bootstrap_bounds`, as every curve of the book).

    ``values`` is ``(n_seeds, len(steps))``; with one seed, no band. Returns
    the mean line.
    """
    from goalmap.experiments.judging import bootstrap_bounds

    steps = np.asarray(steps, dtype=np.float64)
    values = np.atleast_2d(np.asarray(values, dtype=np.float64))
    if values.shape[1] != len(steps):
        raise ValueError(f"values must have shape (n_seeds, {len(steps)}), got {values.shape}")
    mean = values.mean(axis=0)
    (line,) = ax.plot(steps, mean, "-", color=color, label=label, lw=1.6, zorder=3)
    n = len(values)
    if n > 1:
        low, high = bootstrap_bounds(values, level)
        ax.fill_between(steps, low, high, color=line.get_color(), alpha=0.2, lw=0, zorder=2, gid="interval")
    if log_x:
        ax.set_xscale("log")
    ax.set_xlabel("environment steps")
    return line
