"""Figures of the book, by topic; every name is re-exported here (``goalmap.plots.draw_arena``).

Every drawing function takes a Matplotlib ``ax`` (or an array of axes) and
draws into it; nothing here imports ``pyplot``, so the package works on any
backend, headless included. The notebooks make the figures
(``plt.subplots``) and call these functions.

- :mod:`~goalmap.plots.style`: one colour and one label per method
  (:data:`METHOD_COLORS`, :func:`method_label`), instruction colours, saving.
- :mod:`~goalmap.plots.arenas`: arenas (drawn by :mod:`goalmap.envs.drawing`),
  trajectories, instruction panels, the metrics (chapter 1).
- :mod:`~goalmap.plots.exploration`: goals and exploration curves (chapter 2).
- :mod:`~goalmap.plots.follower`: heat maps, CEM, reconstructions, followed
  instructions (chapters 3 and 4).
- :mod:`~goalmap.plots.intermediate`: the 4-D goal space read from the trajectory (chapter 4).
- :mod:`~goalmap.plots.experiments`: the experiments' figures (chapters 6 to 9).
"""

from goalmap.core.tables import markdown_table
from goalmap.plots.arenas import (
    arena_limits,
    draw_arena,
    draw_goal_metric,
    draw_instruction_panels,
    draw_traj_metric,
    draw_trajectories,
    render_arena_rgb,
    short_meaning,
)
from goalmap.plots.experiments import (
    draw_experiment_panel,
    draw_oracle,
    figure_experiment,
    figure_other_layout,
    figure_steps_to_threshold,
    figure_trajectory_goals,
    legend_below,
    panel_grid,
    plain_log_ticks,
    wrap_text,
)
from goalmap.plots.exploration import draw_exploration_snapshots, draw_goals, draw_seed_curve, goal_positions
from goalmap.plots.follower import (
    draw_cem_iterations,
    draw_followed,
    draw_heatmap,
    draw_picks,
    draw_reconstructions,
    draw_score_bars,
    draw_training_curves,
    followed_figsize,
    goal_grid,
)
from goalmap.plots.intermediate import draw_distance_map, draw_relabelled, draw_two_leg_fit
from goalmap.plots.style import (
    ARENA_COLORS,
    METHOD_COLORS,
    METHOD_LABELS,
    VARIANT_COLORS,
    instruction_colors,
    method_color,
    method_label,
    record_text_sizes,
    save_figure,
    use_book_style,
)

__all__ = [
    "ARENA_COLORS", "METHOD_COLORS", "METHOD_LABELS", "VARIANT_COLORS", "arena_limits", "draw_arena", "draw_cem_iterations",
    "draw_distance_map", "draw_relabelled", "draw_two_leg_fit",
    "draw_experiment_panel", "draw_exploration_snapshots", "draw_followed", "followed_figsize", "draw_goal_metric", "draw_goals",
    "draw_heatmap", "draw_instruction_panels", "draw_oracle", "draw_picks", "draw_reconstructions", "draw_score_bars", "draw_seed_curve",
    "draw_traj_metric", "draw_trajectories", "draw_training_curves", "figure_experiment",
    "figure_other_layout", "figure_steps_to_threshold", "figure_trajectory_goals", "goal_grid", "goal_positions", "instruction_colors", "legend_below",
    "markdown_table", "method_color", "method_label", "panel_grid", "plain_log_ticks", "record_text_sizes",
    "render_arena_rgb", "save_figure", "short_meaning", "use_book_style", "wrap_text",
]
