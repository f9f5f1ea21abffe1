"""What a reader sees of a layout: each target's colour and each point's place among its kind.

The sentences of :mod:`goalmap.language.grammar` name targets and waypoints
the way the arena figures show them (:mod:`goalmap.envs.drawing`):

- **labels**: ``T0``, ``T1``, ... next to the targets, ``W0``, ``W1`` next
  to the waypoints;
- **colours**: target ``i`` is drawn in the ``i``-th instruction colour
  (:func:`goalmap.envs.drawing.instruction_colors`, tab10: blue, orange,
  green, red, purple, ...), which is the colour of its instruction in a goal
  task's figures; a trajectory task's targets keep the same colours (ours).
  A colour that two targets share (more than ten targets) is not a name;
- **places**: where a point lies among the points of its kind (targets among
  targets, waypoints among waypoints), read from the layout's coordinates,
  so another layout (``make_task(name, targets=...)``) gets its own words.

A place is one of these *relations*, each kept only when it is unambiguous
(:func:`relations`):

- ``"extreme:<d>"``: the point farthest in direction ``d`` (``left``,
  ``right``, ``top``, ``bottom``, ``top-left``, ``top-right``,
  ``bottom-left``, ``bottom-right``), ahead of the next one by at least the
  tolerance; a diagonal is also required to lie on that side of the points'
  centre on both axes, by the tolerance. With two points the same relation
  is spoken as a side (``"the left gate"``);
- ``"rank:<side>:<r>"``: the ``r``-th (2 or 3) from the ``left``,
  ``right``, ``top`` or ``bottom``, with a gap of at least the tolerance to
  each neighbour along that axis (from the nearer side only);
- ``"middle"``: the middle one from left to right (an odd count, gaps on
  both sides);
- ``"only"``: the one point of its kind.

The tolerance is :data:`MARGIN` times the layout's diameter (its largest
distance between two points).
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.colors import TABLEAU_COLORS, to_rgb

from goalmap.core.checks import check_int
from goalmap.envs.drawing import instruction_colors

__all__ = ["DIRECTIONS", "MARGIN", "RANK_WORDS", "as_points", "color_names", "relations", "target_colors"]

#: The tolerance of a place, as a fraction of the layout's diameter (ours).
MARGIN = 0.08

_S = 1 / math.sqrt(2)
#: The eight directions of an extreme, as unit vectors ``(x, y)`` (``y`` up, as drawn).
DIRECTIONS = {
    "left": (-1.0, 0.0), "right": (1.0, 0.0), "top": (0.0, 1.0), "bottom": (0.0, -1.0),
    "top-left": (-_S, _S), "top-right": (_S, _S), "bottom-left": (-_S, -_S), "bottom-right": (_S, -_S),
}
#: The ranks spoken, by number.
RANK_WORDS = {2: "second", 3: "third"}

_AXES = {"left": (0, 1), "right": (0, -1), "bottom": (1, 1), "top": (1, -1)}  # side: (axis, sort sign)


def target_colors(n: int) -> list[tuple[float, float, float, float]]:
    """The RGBA colour of each of ``n`` targets: target ``i`` has instruction colour ``i``."""
    return instruction_colors(check_int(n, "n", 0))


def _name_of(rgba) -> str:
    rgb = np.asarray(to_rgb(rgba))
    names = {name.removeprefix("tab:"): np.asarray(to_rgb(hexa)) for name, hexa in TABLEAU_COLORS.items()}
    return min(names, key=lambda k: float(np.abs(names[k] - rgb).sum()))


def color_names(n: int) -> list[str | None]:
    """The colour name of each of ``n`` targets (``"blue"``, ``"orange"``, ...), ``None`` where shared."""
    names = [_name_of(c) for c in target_colors(n)]
    return [name if names.count(name) == 1 else None for name in names]


def as_points(points, name: str = "points") -> np.ndarray:
    """``points`` as a float64 ``(k, 2)`` array, or a ``TypeError``/``ValueError`` naming ``name``."""
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of (x, y) points, got {points!r}") from exc
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite array of shape (k, 2), got shape {arr.shape}")
    return arr


def relations(points, margin: float = MARGIN) -> list[list[str]]:
    """For each point, its unambiguous places among ``points`` (see the module docstring), in a fixed order."""
    pts = as_points(points)
    if isinstance(margin, bool) or not isinstance(margin, (int, float)) or not 0 <= margin < 1:
        raise ValueError(f"margin must be a number in [0, 1), got {margin!r}")
    n = len(pts)
    out: list[list[str]] = [[] for _ in range(n)]
    if n == 1:
        out[0].append("only")
        return out
    if n == 0:
        return out
    diameter = float(np.max(np.linalg.norm(pts[:, None] - pts[None], axis=-1)))
    tol = max(margin * diameter, 1e-12)
    centre = pts.mean(axis=0)
    for name, d in DIRECTIONS.items():
        proj = pts @ np.asarray(d)
        order = np.argsort(-proj, kind="stable")
        best, second = order[0], order[1]
        if proj[best] - proj[second] < tol:
            continue
        if d[0] and d[1] and not all((pts[best, a] - centre[a]) * np.sign(d[a]) >= tol for a in (0, 1)):
            continue  # a corner must lie in that corner of the group
        out[best].append(f"extreme:{name}")
    for side, (axis, sign) in _AXES.items():
        coord = pts[:, axis]
        order = np.argsort(sign * coord, kind="stable")  # nearest the side first
        sorted_c = coord[order]
        for r in RANK_WORDS:
            if r > (n + 1) // 2 or (n % 2 == 1 and axis == 0 and r == (n + 1) // 2):
                continue  # spoken from the nearer side only; the middle of an odd row is "middle"
            if r == n - r + 1:
                continue
            k = r - 1
            if abs(sorted_c[k] - sorted_c[k - 1]) >= tol and (k + 1 >= n or abs(sorted_c[k + 1] - sorted_c[k]) >= tol):
                out[order[k]].append(f"rank:{side}:{r}")
    if n % 2 == 1 and n >= 3:
        order = np.argsort(pts[:, 0], kind="stable")
        k = n // 2
        xs = pts[order, 0]
        if xs[k] - xs[k - 1] >= tol and xs[k + 1] - xs[k] >= tol:
            out[order[k]].append("middle")
    return out
