"""Where a run's time goes: named phases, timed exclusively, per process.

The library wraps its costly steps in :func:`phase` (exploration, rollouts,
demonstrations, the encoder's and ``Dist_phi``'s fits, the goal search,
evaluation, PPO and BC training). Phases nest and are timed *exclusively*:
while an inner phase runs, the outer one's clock stops, so the phases of a
run partition its time and add up to at most its wall time (the rest is
``"other"``). ``benchmarks/sweep_cost.py`` reads the totals with
:func:`totals` after :func:`reset`.

Timing costs two ``perf_counter`` calls per phase and never changes what is
computed.
"""

from __future__ import annotations

import time
from collections import defaultdict
from contextlib import contextmanager

__all__ = ["phase", "reset", "totals"]

_totals: dict = defaultdict(float)
_stack: list = []  # [name, start of its current slice]


@contextmanager
def phase(name: str):
    """Time the block as phase ``name`` (exclusive of the phases nested in it)."""
    now = time.perf_counter()
    if _stack:  # pause the enclosing phase
        outer = _stack[-1]
        _totals[outer[0]] += now - outer[1]
    _stack.append([name, now])
    try:
        yield
    finally:
        now = time.perf_counter()
        inner = _stack.pop()
        _totals[inner[0]] += now - inner[1]
        if _stack:  # resume the enclosing phase
            _stack[-1][1] = now


def reset() -> None:
    """Forget the totals so far (phases running now keep their start)."""
    _totals.clear()


def totals() -> dict:
    """``{phase: seconds}`` since the last :func:`reset`, phases running now excluded."""
    return dict(_totals)
