"""Target and waypoint layouts: the defaults of each arena and their validation.

The paper places "five targets in fixed positions away from the agent" and, for
the trajectory task, "two added targets" used as waypoints. The positions
themselves are not given; the defaults below are ours and are always
overridable through ``targets=`` / ``waypoints=``.
"""

from __future__ import annotations

import numpy as np


def _polar(radius: float, degrees: list[float]) -> np.ndarray:
    angles = np.deg2rad(np.asarray(degrees, dtype=np.float64))
    return np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)


#: MassPoint targets (ours): an arc in the upper half of the arena.
MASSPOINT_TARGETS = np.array(
    [(-0.7, 0.2), (-0.4, 0.7), (0.0, 0.5), (0.4, 0.7), (0.7, 0.2)], dtype=np.float64
)
#: MassPoint waypoints (ours): left and right of the start, below the targets.
MASSPOINT_WAYPOINTS = np.array([(-0.4, -0.3), (0.4, -0.3)], dtype=np.float64)

#: Reacher targets (ours): radius 0.15 at 60, 120, 180, 240 and 300 degrees.
REACHER_TARGETS = _polar(0.15, [60, 120, 180, 240, 300])
#: Reacher waypoints (ours): radius 0.18 at 90 and 270 degrees. Nearer the base
#: (radius 0.1) the arm must fold its elbow, and within the paper's 15 steps
#: half of the "waypoint, then target" instructions become unreachable, even
#: for a planner that knows the simulator; at 0.18 all but about one are.
REACHER_WAYPOINTS = _polar(0.18, [90, 270])

#: A second layout per trajectory task (ours), to check off the default layout a choice made on it
#: (experiment T2, :mod:`goalmap.experiments.catalog.other_layout`). MassPoint: targets on a wider ring, two on
#: the lower sides, waypoints just above the middle of the arena; Reacher: targets and waypoints turned
#: to other angles. The scripted demonstrator succeeds on every instruction of both (measured over 20
#: demonstrations per instruction: MassPoint all 20 on each; Reacher at least 15 on each, all 20 on 8 of 10).
OTHER_LAYOUTS = {
    "masspoint": {"targets": np.array([(-0.8, -0.4), (-0.55, 0.55), (0.0, 0.85), (0.55, 0.55), (0.8, -0.4)]),
                  "waypoints": np.array([(-0.25, 0.0), (0.25, 0.0)])},
    "reacher": {"targets": _polar(0.15, [30, 100, 170, 240, 310]), "waypoints": _polar(0.18, [135, 315])},
}


#: The most targets, or waypoints, a layout may hold (ours: a follower's figure has one panel per instruction,
#: and demonstrations, fits and rollouts grow with them).
MAX_POINTS = 50


def validate_layout(
    points, *, name: str, low: float, high: float, start, min_start_distance: float,
    max_radius: float | None = None,
) -> np.ndarray:
    """Return ``points`` as a float64 ``(k, 2)`` array or raise a clear error.

    A layout is malformed when it is not a non-empty list of 2-D points, holds
    a non-finite value, holds more than :data:`MAX_POINTS` points, has a point outside ``[low, high]^2`` (or, with
    ``max_radius``, farther than that from the origin: an arm's reach), two
    coincident points, or a point within ``min_start_distance`` of the start
    (an episode would end before it began).
    """
    try:
        flat = np.asarray(points, dtype=object).ravel()
    except (TypeError, ValueError):  # a ragged list: refused below
        flat = []
    if any(isinstance(v, (bool, np.bool_)) for v in flat):
        raise TypeError(f"{name} must hold numbers, not booleans, got {points!r}")
    try:
        arr = np.array(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of (x, y) points, got {points!r}") from exc
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise ValueError(f"{name} must have shape (k, 2) with k >= 1, got shape {arr.shape}")
    if len(arr) > MAX_POINTS:
        raise ValueError(f"{name} holds {len(arr)} points, more than goalmap takes ({MAX_POINTS}, "
                         f"goalmap.envs.layouts.MAX_POINTS)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if np.any(arr < low) or np.any(arr > high):
        raise ValueError(f"{name} must lie inside [{low}, {high}]^2, got {arr.tolist()}")
    if max_radius is not None and np.any(np.linalg.norm(arr, axis=1) > max_radius):
        far = arr[np.linalg.norm(arr, axis=1) > max_radius]
        raise ValueError(f"{name} {far.tolist()} lie beyond the reach {max_radius:.3f} from the base: unreachable")
    if len(arr) > 1:
        gaps = np.linalg.norm(arr[:, None] - arr[None], axis=-1) + np.eye(len(arr))
        if gaps.min() < 1e-9:
            raise ValueError(f"{name} holds coincident points: {arr.tolist()}")
    start = np.asarray(start, dtype=np.float64)
    too_close = np.linalg.norm(arr - start, axis=1) <= min_start_distance
    if np.any(too_close):
        raise ValueError(
            f"{name} {arr[too_close].tolist()} lie within {min_start_distance} of the start "
            f"{start.tolist()}: the episode would end at once"
        )
    return arr
