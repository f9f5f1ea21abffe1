"""Where records registered from outside goalmap come from, so that every worker of a sweep knows them.

An arena, an encoder, a demonstrator, a variant of the method or an
experiment registered by a module of one's own (``register_environment(...)``
at its top level, say) exists in the process that imported that module. A
sweep's workers forked from it inherit it; spawned workers and a cluster's
do not. So every ``register_*`` function notes the module that called it
(:func:`note_registration`), and the workers import those modules
(:func:`import_modules`) before their first run: a registration reaches
every worker as long as its module can be imported by name there (a module
on the path, not ``__main__`` or a notebook).
"""

from __future__ import annotations

import importlib
import sys

__all__ = ["import_modules", "note_registration", "registering_modules"]

_MODULES: list[str] = []
_NOT_IMPORTABLE = ("__main__", "__mp_main__", "builtins")


def note_registration(depth: int = 2) -> None:
    """Note the module of the frame ``depth`` levels up (the caller of a ``register_*`` function), unless it is
    goalmap's own or cannot be imported by name."""
    name = sys._getframe(depth).f_globals.get("__name__", "")
    if name and not (name == "goalmap" or name.startswith("goalmap.")) and name not in _NOT_IMPORTABLE \
            and name not in _MODULES:
        _MODULES.append(name)


def registering_modules() -> tuple:
    """The modules outside goalmap that registered records in this process, in the order they did."""
    return tuple(_MODULES)


def import_modules(names) -> None:
    """Import each of ``names`` (in a worker: the modules that registered the sweep's records). A module that
    cannot be imported there is skipped with a warning: a run that needs its records then fails naming them."""
    import warnings

    for name in names:
        if name not in sys.modules:
            try:
                importlib.import_module(name)
            except ImportError as exc:
                warnings.warn(f"a sweep's worker could not import {name!r}, which registered records: {exc}",
                              stacklevel=2)
