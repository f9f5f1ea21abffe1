"""PointMaze: Gymnasium-Robotics' maze of D4RL's maze2d, an arena no one here wrote, through the adapter.

## Description

A force-driven ball (MuJoCo) in Gymnasium-Robotics' ``PointMaze_UMaze-v3``
(arena ``pointmaze``: tasks ``pointmaze-goal``, ``pointmaze-traj``) and the
larger ``PointMaze_Medium-v3`` (arena ``pointmaze_medium``), wrapped by
:func:`goalmap.envs.adapter.from_gymnasium`: the benchmark keeps its own
physics, walls and observations, and goalmap adds a fixed start, five target
cells, two waypoints at bends of the corridors and a demonstrator that goes
along them (:mod:`~goalmap.envs.pointmaze.demonstrator`). Walls make a
trajectory instruction a choice of path: in the Medium maze, "pass the bend
at the bottom left, then reach the bottom cell" goes round the loop one way,
"pass the bend on the right" the other.

## Action Space

``Box(-1, 1, (2,))``: the force on the ball along ``x`` and ``y``, the
benchmark's own action (an action of 1 is 100 N on the 4.2 kg ball). No new
action space (experiment E3 does not run here).

## Observation Space

``Box(-inf, inf, (4,))``: the benchmark's ``observation``, the ball's position
and velocity, float32; controllers see all four (scaled by the record's
``obs_scale``). Trajectories, goals and the metric are the position, its first
two entries.

## Starting State

The benchmark's reset at a fixed cell, with its own noise (uniform within
0.25 m of the cell's centre) drawn from seed 0: every episode starts at the
same place. With ``start_noise > 0`` the reset's seed is the episode's.

## Episode End

The benchmark's own episode length: 300 steps (UMaze) or 600 (Medium), of
0.01 s each. Targets and walls never end an episode (the benchmark's
``continuing_task``).

## Arguments

``targets``, ``waypoints`` (``(k, 2)`` positions where the ball can be: at
least the ball's radius from every wall), ``start_noise`` (default 0).

Success is the benchmark's own radius, 0.45 m (cells are 1 m); 0.2 m is
reported beside it (:attr:`goalmap.Task.strict_threshold`). GEP draws its goals
uniformly where the ball can be, never inside a wall. Needs the
``[robotics]`` extra (``pip install -e '.[robotics]' in a clone of goalmap``); importing this
module registers nothing: :func:`register` does, and ``make_task`` calls it
when a PointMaze task is first asked for.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass

import numpy as np

try:
    with contextlib.redirect_stderr(io.StringIO()):  # its notice on import is about Adroit's rewards, not the maze
        import gymnasium_robotics
        from gymnasium_robotics.envs.maze import maps
except ImportError as exc:  # pragma: no cover - the extra is installed where the tests run
    raise ImportError("the PointMaze arenas need Gymnasium-Robotics: "
                      "pip install -e '.[robotics]' in a clone of goalmap") from exc
import gymnasium as gym

from goalmap.envs.base import DemoConfig, Environment, get_environment, register_environment
from goalmap.envs.adapter import from_gymnasium
from goalmap.envs.pointmaze.demonstrator import MAZE_GAINS, MAZE_HUMAN_CONFIG, corridor_demonstrator, settings
from goalmap.envs.pointmaze.maze import Maze

__all__ = ["GEOMETRY", "MAZES", "MazeLayout", "POINTMAZE", "POINTMAZE_MEDIUM", "make_benchmark", "register"]

gym.register_envs(gymnasium_robotics)

#: The benchmark's success radius (``PointMaze``'s ``compute_reward``: ``distance <= 0.45``).
SUCCESS_RADIUS = 0.45
#: The stricter radius reported beside it (ours: under half a cell).
STRICT_RADIUS = 0.2
#: The benchmark's time step (``point.xml``: 0.01 s, frame skip 1).
DT = 0.01


@dataclass(frozen=True)
class MazeLayout:
    """One maze as an arena: the benchmark's id and map, and our layout on it (cells ``(row, column)``)."""

    name: str
    """The arena's name (the first half of its task names)."""
    benchmark: str
    """Gymnasium-Robotics' id."""
    maze_map: str
    """The name of its map in ``gymnasium_robotics.envs.maze.maps``."""
    start: tuple
    """The start cell (ours: the benchmark's own reset cell where it names one)."""
    targets: tuple
    """The five target cells (ours)."""
    waypoints: tuple
    """The two waypoint cells (ours): bends of the corridors."""
    max_steps: int
    """Steps of an episode: the benchmark's ``max_episode_steps``."""
    obs_scale: float
    """Multiplier of the controllers' observations (ours: positions to about [-1, 1], speeds to a few units)."""
    budget_scale: int
    """Experiments' step budgets are multiplied by it (ours: episodes 6 and 12 times MassPoint's)."""
    title: str
    """The Gymnasium ids' stem: ``goalmap/<title>Goal-v0``."""


#: UMaze (5 by 5, seven free cells in a U): the start at the end of the bottom arm (D4RL's maze2d-umaze reset
#: cell), the waypoints at the U's two bends, the targets every other cell but the near bend (seven cells hold
#: no more than a start, five targets and one bend; the far bend is waypoint 1 and target 2 both).
UMAZE = MazeLayout(
    name="pointmaze", benchmark="PointMaze_UMaze-v3", maze_map="U_MAZE", start=(3, 1),
    targets=((3, 2), (2, 3), (1, 3), (1, 2), (1, 1)), waypoints=((3, 3), (1, 3)), max_steps=300,
    obs_scale=0.5, budget_scale=2, title="PointMazeUMaze",
)
#: Medium (8 by 8): the start at the top left (the benchmark's ``MEDIUM_MAZE_DIVERSE_G`` reset cell); targets
#: its three goal cells and two more; the waypoints at bends on either side of the loop round the middle, whose
#: two ways to the bottom cell (target 3) are as long: the waypoint says which.
MEDIUM = MazeLayout(
    name="pointmaze_medium", benchmark="PointMaze_Medium-v3", maze_map="MEDIUM_MAZE", start=(1, 1),
    targets=((2, 6), (4, 6), (6, 5), (6, 3), (5, 1)), waypoints=((6, 1), (5, 4)), max_steps=600,
    obs_scale=0.3, budget_scale=4, title="PointMazeMedium",
)
MAZES = {m.name: m for m in (UMAZE, MEDIUM)}


def make_benchmark(layout: MazeLayout, **kwargs) -> gym.Env:
    """The benchmark's environment, its map marked with our start (``r``) and targets (``g``: the cells its own
    goal is drawn from, which no goalmap task reads), a continuing task that never ends before our steps."""
    marked = [list(row) for row in getattr(maps, layout.maze_map)]
    for i, j in layout.targets:
        marked[i][j] = maps.GOAL
    marked[layout.start[0]][layout.start[1]] = maps.RESET
    options = dict(maze_map=marked, continuing_task=True, reset_target=False, max_episode_steps=layout.max_steps)
    return gym.make(layout.benchmark, **{**options, **kwargs})


def _draw(name: str, maze: Maze):
    def draw(ax, cfg):
        """The maze's walls; returns the start."""
        from matplotlib import patches

        from goalmap.envs.drawing import ARENA_COLORS

        for x0, y0, x1, y1 in maze.wall_rectangles():
            ax.add_patch(patches.Rectangle((x0, y0), x1 - x0, y1 - y0, fc=ARENA_COLORS["wall"], ec="none",
                                           alpha=0.85, gid="wall", zorder=1))
        return np.asarray(get_environment(name).start, dtype=np.float64)

    return draw


#: Each maze's geometry (:class:`~goalmap.envs.pointmaze.maze.Maze`), by arena name.
GEOMETRY = {m.name: Maze(getattr(maps, m.maze_map)) for m in MAZES.values()}


def _record(layout: MazeLayout) -> Environment:
    maze = GEOMETRY[layout.name]
    return from_gymnasium(
        layout.name, lambda: make_benchmark(layout),
        observe=lambda o: np.asarray(o["observation"], dtype=np.float64),  # position and velocity
        targets=[maze.centre(c) for c in layout.targets], waypoints=[maze.centre(c) for c in layout.waypoints],
        bounds=maze.bounds, max_steps=layout.max_steps, success_threshold=SUCCESS_RADIUS,
        strict_threshold=STRICT_RADIUS, free=maze.free, sample_goals=maze.sample, draw=_draw(layout.name, maze),
        demonstrator=corridor_demonstrator(maze, layout.max_steps, DT), demonstrator_draws=True,
        demo_config=DemoConfig(action_noise=0.1, waypoint_jitter=0.0, target_jitter=0.0, switch_radius=0.0),
        demonstrator_settings=settings(MAZE_HUMAN_CONFIG, MAZE_GAINS), obs_scale=layout.obs_scale,
        budget_scale=layout.budget_scale, r_touch=STRICT_RADIUS, title=layout.title,
        ppo={"reward": "benchmark"},  # the benchmark's own dense reward (PointMaze_*Dense-v3): exp(-distance)
        description=f"Gymnasium-Robotics' {layout.benchmark} (a force-driven ball in a maze)",
    )


POINTMAZE = _record(UMAZE)
POINTMAZE_MEDIUM = _record(MEDIUM)


def register() -> tuple:
    """Register both mazes (again, after an ``unregister_environment``); returns their records."""
    return tuple(register_environment(r, replace=True) for r in (POINTMAZE, POINTMAZE_MEDIUM))
