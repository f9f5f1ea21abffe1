"""Axis-aligned boxes ``(low, high)``: goal bounds and observation bounds, and the map to ``[-1, 1]``.

The networks of :mod:`goalmap.method.distance` and :mod:`goalmap.method.encoders` see their
inputs scaled from such a box to ``[-1, 1]`` per coordinate; the map and its
inverse live here, once.
"""

from __future__ import annotations

import numpy as np


def as_bounds(bounds) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` as two float64 arrays; a ``TypeError`` if ``bounds`` is not such a pair.

    Shapes are the caller's to check: they depend on what the box bounds.
    """
    try:
        low, high = (np.asarray(b, dtype=np.float64) for b in bounds)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"bounds must be a pair (low, high) of arrays, got {bounds!r}") from exc
    return low, high


def to_unit(x, bounds):
    """``x`` mapped from the box ``bounds`` to ``[-1, 1]`` per coordinate."""
    low, high = bounds
    return (x - (low + high) / 2) / ((high - low) / 2)


def from_unit(u, bounds):
    """The inverse of :func:`to_unit`."""
    low, high = bounds
    return u * ((high - low) / 2) + (low + high) / 2
