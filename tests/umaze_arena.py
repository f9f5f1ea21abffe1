"""Gymnasium-Robotics' PointMaze_UMaze-v3 as a goalmap arena made from outside the library, through the public
adapter only (importing this module registers it as ``umaze``: a sweep's workers, spawned ones too, import it by
name). goalmap's own arena on the same maze is ``pointmaze`` (goalmap.envs.pointmaze)."""

from collections import deque

import gymnasium as gym
import gymnasium_robotics
import numpy as np

import goalmap
from goalmap.envs import DemoConfig
from goalmap.envs.adapter import from_gymnasium

gym.register_envs(gymnasium_robotics)
MAZE = np.array([[1, 1, 1, 1, 1], [1, 0, 0, 0, 1], [1, 1, 1, 0, 1], [1, 0, 0, 0, 1], [1, 1, 1, 1, 1]])  # U_MAZE
FREE = [(i, j) for i in range(5) for j in range(5) if MAZE[i, j] == 0]


def centre(cell):
    return np.array([cell[1] - 2.0, 2.0 - cell[0]])  # the maze's own frame: 1 m cells, centred


def cell_of(pos):
    return int(np.clip(round(2.0 - pos[1]), 0, 4)), int(np.clip(round(pos[0] + 2.0), 0, 4))


def route(a, b):
    """The cells from ``a`` to ``b`` along the corridors (breadth-first)."""
    prev, queue = {a: None}, deque([a])
    while queue:
        c = queue.popleft()
        for d in ((0, 1), (1, 0), (0, -1), (-1, 0)):
            n = (c[0] + d[0], c[1] + d[1])
            if MAZE[n] == 0 and n not in prev:
                prev[n], _ = c, queue.append(n)
    path = [b] if b in prev else [a]
    while prev.get(path[-1]) is not None:
        path.append(prev[path[-1]])
    return path[::-1]


def corridor_demonstrator(env, kind, waypoint, target):
    """Along the corridors: towards the next cell of the route to the aim, then the aim (a PD law on the ball)."""
    def act(env, aim, t):
        pos, vel = env.observed[:2], env.observed[2:]
        path = route(cell_of(pos), cell_of(aim))
        to = aim if len(path) < 2 else centre(path[1])
        return np.clip(3.0 * (to - pos) - 0.6 * vel, -1.0, 1.0)
    return act


def free_positions(rng, n):
    """Positions where the ball can be: uniform in a free cell, away from its walls."""
    cells = np.array([centre(FREE[k]) for k in rng.integers(len(FREE), size=n)])
    return cells + rng.uniform(-0.35, 0.35, size=(n, 2))


UMAZE = from_gymnasium(
    "umaze", lambda: gym.make("PointMaze_UMaze-v3", continuing_task=True, reset_target=False,
                                  max_episode_steps=1_000),
    observe=lambda o: np.asarray(o["observation"], dtype=np.float64),  # position and velocity: the controller's
    targets=[centre(c) for c in ((1, 1), (1, 3), (3, 3))], waypoints=[centre((1, 2)), centre((3, 2))],
    bounds=((-1.5, -1.5), (1.5, 1.5)), max_steps=150, success_threshold=0.45, demonstrator=corridor_demonstrator,
    demo_config=DemoConfig(action_noise=0.1, waypoint_jitter=0.05, switch_radius=0.3), sample_goals=free_positions,
    obs_scale=0.5, budget_scale=2, description="Gymnasium-Robotics' PointMaze, U maze (a force-driven ball)",
)
goalmap.register_environment(UMAZE, replace=True)
