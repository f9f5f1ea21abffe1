"""A content-addressed cache of fits, shared by the runs of one sweep (ours: it changes no result, only how
often the same fit is done).

The experiments fit the same thing many times: every follower of Experiment 1
on a trajectory task is fitted again, at the same budgets of the same
exploration, by Experiment 4 (its ``sigma = 0.1``) and by T1 (its paper's
goal), and T1's goal spaces each refit the same autoencoder on the same
buffer prefixes. A fit is a pure function of its inputs (every random draw
flows from its seed), so a sweep can do each one once:

- :func:`encoder_fit`: a fitted trajectory encoder, keyed by the encoder's
  name and settings, the seed, the observation bounds and the trajectories'
  bytes;
- :func:`point`: a scored point of a follower's curve, keyed by what made it
  (the task, the follower's settings, the seed, the buffer prefix's bytes and
  the demonstrations' bytes);
- :func:`arrays`: any other pure computation that returns arrays, keyed by
  its fields: the Reacher demonstrator's plan of a trajectory instruction
  (about 7 s each, paid once per process before), keyed by the layout, the
  instruction and the planner's settings.

Every key also holds the library's :func:`~goalmap.core.version.code_hash`,
so changed code never reads an old entry. A key holds the *data itself*
(its sha256), never a budget or a name: a fit on a smaller budget can only
be found again by the same bytes, so nothing of a larger budget can leak
into it. Entries are written atomically (JSON last, holding the sha256 of
its weights file), each under a lock of its own (workers that need the same
entry at once compute it once); an entry that does not read back whole is a
miss, and is written again.

The cache is off unless a sweep turns it on with :func:`using`; the runner
does so with a folder inside its results folder (``<results>/.fit-cache``,
never read as results). The environment variable ``GOALMAP_PLAN_CACHE``
(:data:`PLAN_CACHE_ENV`) names a folder that keeps :func:`arrays` (the
demonstrators' plans) for every process that sees it, inside a sweep or
not: the test suite, the notebooks and their sweeps then plan each Reacher
instruction once, not once per process or per sweep. Nothing here changes a result: a hit returns what
the fit would have returned, bit for bit (``tests/test_fit_cache.py``).
"""

from __future__ import annotations

import hashlib
import io
import json
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from goalmap.core.io import sha256_file, torch_load_state, torch_save_atomic, write_bytes_atomic, write_json_atomic
from goalmap.core.version import code_hash

__all__ = ["PLAN_CACHE_ENV", "active", "arrays", "digest", "encoder_fit", "entry_key", "plan_folder", "point", "using"]

_ACTIVE: Path | None = None
STATS = {"hits": 0, "misses": 0}
"""Hits and misses of this process (for tests and the sweep's report)."""


def active() -> Path | None:
    """The folder of the cache in use, or ``None`` (off)."""
    return _ACTIVE


@contextmanager
def using(directory):
    """Turn the cache on, in ``directory``, for the block (``None``: leave it off)."""
    global _ACTIVE
    previous = _ACTIVE
    _ACTIVE = None if directory is None else Path(directory)
    try:
        yield _ACTIVE
    finally:
        _ACTIVE = previous


def digest(*arrays) -> str:
    """sha256 of the arrays' dtypes, shapes and bytes, in order."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def entry_key(kind: str, fields: dict) -> str:
    """The key of an entry of ``kind`` made from ``fields`` (JSON-ready) by this version of the library."""
    return _key(kind, fields)


def _key(kind: str, fields: dict) -> str:
    text = json.dumps({"kind": kind, "code": code_hash(), **fields}, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _folder(kind: str) -> Path:
    return _ACTIVE / kind


def _settings(config) -> dict:
    from dataclasses import asdict, is_dataclass

    return asdict(config) if is_dataclass(config) else dict(config or {})


def _entry(path: Path, read, compute, write, errors=(OSError, ValueError, KeyError)):
    """``read()`` if the entry at ``path`` reads back, else ``compute()``, stored by ``write(value)``.

    Under a lock per entry: a worker that needs an entry another is computing waits for it, then reads it,
    so a sweep's workers that need the same fit at once do it once."""
    from filelock import FileLock

    path.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(f"{path}.lock"):
        if path.is_file():
            try:
                value = read()
                STATS["hits"] += 1
                return value
            except errors as exc:
                warnings.warn(f"fit cache: entry {path.name} does not read back ({exc}); computing again",
                              stacklevel=3)
        STATS["misses"] += 1
        value = compute()
        write(value)
        return value


def encoder_fit(cls, trajectories, bounds, *, config, seed: int, fit):
    """``fit()`` (the fit of encoder class ``cls``), or the cached encoder of the same inputs."""
    if _ACTIVE is None:
        return fit()
    low, high = (np.asarray(b, dtype=np.float64) for b in bounds)
    key = _key("encoder", {"encoder": cls.name, "config": _settings(config), "seed": int(seed),
                           "data": digest(trajectories.obs, trajectories.lengths, low, high)})
    meta = _folder("encoders") / f"{key}.json"
    weights = meta.with_suffix(".pt")

    def read():
        header = json.loads(meta.read_text())
        state_dict = None
        if header["weights"] is not None:
            if sha256_file(weights) != header["weights"]:
                raise ValueError("weights do not match their sha256")
            state_dict = torch_load_state(weights)
        return cls.from_state(header["state"], state_dict)

    def write(encoder):  # the weights first, then the JSON that holds their sha256
        w = encoder.weights()
        if w is not None:
            torch_save_atomic(w, weights)
        write_json_atomic(meta, {"state": encoder.state(), "weights": None if w is None else sha256_file(weights)},
                          allow_nan=False)

    return _entry(meta, read, fit, write, errors=(OSError, ValueError, KeyError, TypeError, RuntimeError))


def point(fields: dict, compute):
    """``compute()`` (a JSON-ready dict: a point of a curve), or the cached point of the same ``fields``."""
    if _ACTIVE is None:
        return compute()
    path = _folder("points") / f"{_key('point', fields)}.json"
    return _entry(path, lambda: json.loads(path.read_text()), compute,
                  lambda value: write_json_atomic(path, value, allow_nan=False))


#: The environment variable naming a folder where :func:`arrays` keeps its entries, inside a sweep and outside.
PLAN_CACHE_ENV = "GOALMAP_PLAN_CACHE"


def plan_folder() -> Path | None:
    """The folder named by :data:`PLAN_CACHE_ENV`, or ``None`` when it is not set."""
    import os

    return Path(os.environ[PLAN_CACHE_ENV]) if os.environ.get(PLAN_CACHE_ENV) else None


def arrays(kind: str, fields: dict, compute):
    """``compute()`` (a tuple of arrays), or the cached arrays of the same ``kind`` and ``fields``.

    In the folder named by :data:`PLAN_CACHE_ENV` when it is set (so that a sweep reads the plans that the
    processes before it made, and leaves its own to the ones after), else in the sweep's cache
    (:func:`using`), else none."""
    root = plan_folder() or _ACTIVE
    if root is None:
        return compute()
    path = root / kind / f"{_key(kind, fields)}.npz"

    def read():
        with np.load(path, allow_pickle=False) as f:
            return tuple(f[f"a{i}"] for i in range(len(f.files)))

    def write(value):
        buf = io.BytesIO()
        np.savez(buf, **{f"a{i}": a for i, a in enumerate(value)})
        write_bytes_atomic(path, buf.getvalue())

    return _entry(path, read, lambda: tuple(np.asarray(a) for a in compute()), write)
