"""A maze's geometry, read from Gymnasium-Robotics' own map: its cells, its walls, where the ball can be and the
corridors' shortest routes (plain NumPy: no simulator here).

The benchmark's frame: cells of 1 m (``maze_size_scaling = 1``), the maze centred on the origin, row ``i`` from
the top and column ``j`` from the left, so that cell ``(i, j)`` is centred at
``(j + 0.5 - width / 2, height / 2 - i - 0.5)`` (``Maze.cell_rowcol_to_xy`` of Gymnasium-Robotics).
"""

from __future__ import annotations

from collections import deque

import numpy as np

__all__ = ["BALL_RADIUS", "Maze"]

#: The ball's radius in the benchmark's model (``point.xml``: a sphere of size 0.1): its centre stays this far
#: from every wall.
BALL_RADIUS = 0.1


class Maze:
    """The geometry of one maze map (a list of rows, ``1`` a wall; any other entry is a free cell)."""

    def __init__(self, maze_map):
        rows = [[1 if c == 1 else 0 for c in row] for row in maze_map]
        self.walls = np.array(rows, dtype=bool)
        """``(height, width)``: whether each cell is a wall."""
        self.height, self.width = self.walls.shape
        self.free_cells = [(i, j) for i in range(self.height) for j in range(self.width) if not self.walls[i, j]]
        """The free cells, row by row."""
        self._wall_boxes = np.array([(*self.centre((i, j)) - 0.5, *self.centre((i, j)) + 0.5)
                                     for i in range(self.height) for j in range(self.width) if self.walls[i, j]])

    # -- cells and positions ---------------------------------------------------------------
    def centre(self, cell) -> np.ndarray:
        """The centre ``(x, y)`` of ``cell = (i, j)``."""
        i, j = cell
        return np.array([j + 0.5 - self.width / 2, self.height / 2 - i - 0.5])

    def cell_of(self, position) -> tuple:
        """The cell ``(i, j)`` that holds ``position`` (clipped to the map)."""
        x, y = np.asarray(position, dtype=np.float64)[:2]
        i = int(np.clip(np.floor(self.height / 2 - y), 0, self.height - 1))
        j = int(np.clip(np.floor(x + self.width / 2), 0, self.width - 1))
        return i, j

    @property
    def bounds(self) -> tuple:
        """``(low, high)`` of the positions inside the outer wall (the map's border is wall)."""
        half = np.array([self.width / 2 - 1.0, self.height / 2 - 1.0])
        return -half, half

    def wall_distance(self, positions) -> np.ndarray:
        """``(n,)``: the distance of each position ``(n, 2)`` from the nearest wall (0 inside one)."""
        p = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        lo, hi = self._wall_boxes[:, :2], self._wall_boxes[:, 2:]
        gap = np.maximum(np.maximum(lo[None] - p[:, None], p[:, None] - hi[None]), 0.0)
        return np.linalg.norm(gap, axis=-1).min(axis=1)

    def free(self, positions, radius: float = BALL_RADIUS) -> np.ndarray:
        """``(n,)``: whether the ball can be centred at each position: at least ``radius`` from every wall."""
        return self.wall_distance(positions) >= radius

    def sample(self, rng: np.random.Generator, n: int, radius: float = BALL_RADIUS) -> np.ndarray:
        """``(n, 2)`` positions uniform over where the ball can be (:meth:`free`), by rejection from :attr:`bounds`
        (every draw from ``rng``, in batches of ``2 n``: the same ``rng`` state gives the same positions)."""
        low, high = self.bounds
        out = np.zeros((0, 2))
        while len(out) < n:
            draw = rng.uniform(low, high, size=(2 * max(int(n), 1), 2))
            out = np.concatenate([out, draw[self.free(draw, radius)]])
        return out[:n]

    # -- corridors -------------------------------------------------------------------------
    def route(self, a, b) -> list:
        """The cells from ``a`` to ``b`` along the corridors, both included: a shortest route (breadth-first, the
        neighbours tried right, down, left, up: the same route every time)."""
        a, b = tuple(a), tuple(b)
        for c in (a, b):
            if c not in self.free_cells:
                raise ValueError(f"cell {c} is a wall or off the map, not a free cell of this maze")
        prev, queue = {a: None}, deque([a])
        while queue and b not in prev:
            c = queue.popleft()
            for d in ((0, 1), (1, 0), (0, -1), (-1, 0)):
                n = (c[0] + d[0], c[1] + d[1])
                if 0 <= n[0] < self.height and 0 <= n[1] < self.width and not self.walls[n] and n not in prev:
                    prev[n] = c
                    queue.append(n)
        if b not in prev:
            raise ValueError(f"cell {b} cannot be reached from {a}")
        path = [b]
        while prev[path[-1]] is not None:
            path.append(prev[path[-1]])
        return path[::-1]

    def wall_rectangles(self) -> np.ndarray:
        """``(k, 4)``: ``(x_low, y_low, x_high, y_high)`` of every wall cell (for drawing)."""
        return self._wall_boxes.copy()
