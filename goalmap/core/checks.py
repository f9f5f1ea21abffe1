"""Argument checks shared by the whole library, one argument order: ``check_*(value, name, ...)``.

Each returns the checked value (converted where it says so) or raises a
``TypeError`` (wrong type) or ``ValueError`` (right type, bad value) whose
message names the argument.
"""

from __future__ import annotations

import math

import numpy as np


def check_int(value, name: str, low: int | None = None) -> int:
    """``value`` as an ``int`` (bools refused), at least ``low`` if given."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int, got {value!r}")
    if low is not None and value < low:
        raise ValueError(f"{name} must be >= {low}, got {value}")
    return int(value)


def check_positive_int(value, name: str) -> int:
    """``value`` as an ``int`` >= 1; a ``ValueError`` names ``name`` for anything else."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


#: Seeds lie in ``[0, SEED_LIMIT)``: what NumPy's and torch's generators all take.
SEED_LIMIT = 2**32


def check_seed(value, name: str = "seed") -> int:
    """A seed: an ``int`` in ``[0, 2**32)`` (bools refused), ``ValueError`` naming ``name`` otherwise."""
    value = check_int(value, name)
    if not 0 <= value < SEED_LIMIT:
        raise ValueError(f"{name} must lie in [0, 2**32), got {value}")
    return value


def check_bool(value, name: str) -> bool:
    """``value`` itself if it is a ``bool``."""
    if not isinstance(value, bool):
        raise TypeError(f"{name} must be a bool, got {value!r}")
    return value


def check_number(value, name: str) -> float:
    """``value`` as a finite ``float`` (bools refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not math.isfinite(value):
        raise TypeError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def check_choice(value, name: str, choices) -> str:
    """``value`` itself if it is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {tuple(choices)}, got {value!r}")
    return value


def check_instance(value, name: str, cls, what: str | None = None):
    """``value`` itself if it is an instance of ``cls``."""
    if not isinstance(value, cls):
        raise TypeError(f"{name} must be a {what or cls.__name__}, got {type(value).__name__}")
    return value
