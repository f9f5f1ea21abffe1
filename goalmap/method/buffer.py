"""The buffer ``Z`` of goal-policy pairs (paper section 3.3).

The Goal Exploration Process stores here every controller it ran: the goal
reached (the trajectory's behavioural feature), the controller's flat
parameters and the trajectory itself (padded, with its length). The
goal-searching process reads it back: "which stored controller reached the
goal nearest ``g``?" (:meth:`Buffer.nearest`).

Nearest-goal search (ours, measured in ``benchmarks/gep_throughput.py``):
KD-trees (``scipy.spatial.cKDTree``) over blocks of the buffer whose sizes are
the binary decomposition of its length (the logarithmic method of Bentley and
Saxe), plus an exact scan of the fewer than :data:`TREE_BLOCK` newest
entries. A growing buffer rebuilds only small trees often and large ones
rarely, and a query looks at a handful of trees and a short tail. The blocks
depend only on the number of entries (:func:`tree_blocks`), so a query's
answer is a function of the buffer's contents alone: the same during
exploration, after :meth:`Buffer.head` and after :meth:`Buffer.load`.

Files (ours): one ``.npz`` archive holding the arrays and a JSON header
(format name and version, task name, config, steps), written to a temporary
file in the same directory and moved into place with ``os.replace``, so that a
crash never leaves a half-written buffer. Loading uses
``np.load(allow_pickle=False)``: no pickle anywhere.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from goalmap.core.checks import check_int
from goalmap.core.io import atomic_writer
from goalmap.core.trajectories import Trajectories

FORMAT_NAME = "goalmap.Buffer"
FORMAT_VERSION = 1
#: Smallest block of entries given its own KD-tree; fewer are scanned (ours).
TREE_BLOCK = 256
#: Query rows scanned at once by the brute-force part, to bound memory (ours).
_SCAN_ROWS = 256
_ARRAYS = ("goals", "params", "obs", "lengths", "step_counts")


def tree_blocks(n: int) -> list[tuple[int, int]]:
    """The ``(start, size)`` blocks of a buffer of ``n`` entries that carry a KD-tree.

    The binary decomposition of ``n // TREE_BLOCK``: blocks of ``TREE_BLOCK * 2**j``
    entries, largest first (the logarithmic method of Bentley and Saxe). The
    last ``n % TREE_BLOCK`` entries have no tree and are scanned.
    """
    blocks, start, chunks = [], 0, n // TREE_BLOCK
    for j in reversed(range(chunks.bit_length())):
        if chunks >> j & 1:
            size = TREE_BLOCK << j
            blocks.append((start, size))
            start += size
    return blocks


def _as_array(x, name: str, dtype, ndim: int) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a numeric array, got {type(x).__name__}") from exc
    if arr.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimensions, got shape {arr.shape}")
    return arr


def _json_normal(config) -> dict:
    """``config`` as it reads back from JSON (tuples become lists), or a TypeError."""
    if config is None:
        return {}
    if not isinstance(config, dict):
        raise TypeError(f"config must be a dict, got {type(config).__name__}")
    try:
        return json.loads(json.dumps(config, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"config must hold JSON values only (numbers, strings, lists, dicts): {exc}") from exc


class Buffer:
    """The buffer ``Z``: goals, parameters and trajectories of every controller run.

    Build one with :func:`goalmap.method.exploration.explore` (or
    :func:`~goalmap.method.exploration.random_search`), or directly::

        Buffer(task_name, goals, params, obs, lengths, steps, config, step_counts)

    where ``steps`` must equal ``lengths.sum()`` (the environment steps spent
    producing the stored entries) and ``step_counts`` (default: the running
    sum of ``lengths``) gives, per entry, the steps spent when it was added.

    The array attributes are views of the first ``len(buffer)`` rows of
    storage that grows geometrically, so adding entries is cheap; they are
    read-only (use :meth:`add`).
    """

    def __init__(self, task_name: str, goals, params, obs, lengths, steps: int, config: dict | None = None,
                 step_counts=None):
        if not isinstance(task_name, str):
            raise TypeError(f"task_name must be a str, got {type(task_name).__name__}")
        self.task_name = task_name
        self.config = _json_normal(config)
        goals = _as_array(goals, "goals", np.float64, 2)
        params = _as_array(params, "params", np.float64, 2)
        obs = _as_array(obs, "obs", np.float32, 3)
        lengths = _as_array(lengths, "lengths", np.int64, 1)
        n = len(goals)
        for name, arr in (("params", params), ("obs", obs), ("lengths", lengths)):
            if len(arr) != n:
                raise ValueError(f"{name} must have one row per goal ({n}), got {len(arr)}")
        if obs.shape[2] != 2:
            raise ValueError(f"obs must have shape (n, max_steps + 1, 2), got {obs.shape}")
        if n and (lengths.min() < 1 or lengths.max() >= obs.shape[1]):
            raise ValueError(f"lengths must lie in [1, {obs.shape[1] - 1}] (the steps of each row)")
        if not (np.all(np.isfinite(goals)) and np.all(np.isfinite(params))):
            raise ValueError("goals and params must be finite")
        check_int(steps, "steps")
        if int(steps) != int(lengths.sum()):
            raise ValueError(
                f"steps must equal lengths.sum() (the steps that produced the entries): {steps} != {int(lengths.sum())}"
            )
        if step_counts is None:
            step_counts = np.cumsum(lengths)
        step_counts = _as_array(step_counts, "step_counts", np.int64, 1)
        if len(step_counts) != n:
            raise ValueError(f"step_counts must have one entry per goal ({n}), got {len(step_counts)}")
        if n and (np.any(np.diff(step_counts) < 0) or step_counts[-1] > steps or step_counts[0] < lengths[0]):
            raise ValueError("step_counts must be non-decreasing, from at least lengths[0] to at most steps")
        self.goal_dim, self.param_dim, self.max_steps = goals.shape[1], params.shape[1], obs.shape[1] - 1
        self._n = 0
        self._cap = 0
        self._store = {
            "goals": np.empty((0, self.goal_dim)), "params": np.empty((0, self.param_dim)),
            "obs": np.empty((0, self.max_steps + 1, 2), np.float32), "lengths": np.empty(0, np.int64),
            "step_counts": np.empty(0, np.int64),
        }
        self._steps = 0
        self._tree_cache = {}  # (start, size) -> cKDTree over goals[start: start + size]
        self._put(goals, params, obs, lengths, step_counts)
        self._steps = int(steps)

    # -- storage ----------------------------------------------------------------------
    def _view(self, name: str) -> np.ndarray:
        v = self._store[name][: self._n]
        v.flags.writeable = False
        return v

    @property
    def goals(self) -> np.ndarray:
        """``(n, goal_dim)`` float64: the goal each entry reached (``task.goals`` of its trajectory)."""
        return self._view("goals")

    @property
    def params(self) -> np.ndarray:
        """``(n, param_dim)`` float64: each entry's controller parameters."""
        return self._view("params")

    @property
    def obs(self) -> np.ndarray:
        """``(n, max_steps + 1, 2)`` float32: each entry's observations, padded with the last one."""
        return self._view("obs")

    @property
    def lengths(self) -> np.ndarray:
        """``(n,)`` int64: the environment steps each entry took."""
        return self._view("lengths")

    @property
    def step_counts(self) -> np.ndarray:
        """``(n,)`` int64: environment steps spent in total when each entry was added."""
        return self._view("step_counts")

    @property
    def steps(self) -> int:
        """Environment steps spent in total (equals ``lengths.sum()``)."""
        return self._steps

    def __len__(self) -> int:
        return self._n

    def _put(self, goals, params, obs, lengths, step_counts):
        m = len(goals)
        if self._n + m > self._cap:
            cap = max(64, self._n + m, 2 * self._cap)
            for name, arr in self._store.items():
                new = np.empty((cap,) + arr.shape[1:], arr.dtype)
                new[: self._n] = arr[: self._n]
                self._store[name] = new
            self._cap = cap
        s = slice(self._n, self._n + m)
        for name, arr in zip(_ARRAYS, (goals, params, obs, lengths, step_counts)):
            self._store[name][s] = arr
        self._n += m

    def add(self, goals, params, trajectories: Trajectories) -> None:
        """Append entries: reached ``goals`` ``(m, goal_dim)``, ``params`` ``(m, param_dim)`` and their trajectories.

        ``steps`` grows by ``trajectories.lengths.sum()`` and each entry's
        ``step_counts`` is the running total after it.
        """
        goals = _as_array(goals, "goals", np.float64, 2)
        params = _as_array(params, "params", np.float64, 2)
        obs, lengths = trajectories.obs, trajectories.lengths
        m = len(goals)
        if goals.shape[1] != self.goal_dim or params.shape != (m, self.param_dim):
            raise ValueError(
                f"goals and params must have shapes (m, {self.goal_dim}) and (m, {self.param_dim}), "
                f"got {goals.shape} and {params.shape}"
            )
        if obs.shape != (m, self.max_steps + 1, 2):
            raise ValueError(f"trajectories must have obs of shape ({m}, {self.max_steps + 1}, 2), got {obs.shape}")
        counts = self._steps + np.cumsum(lengths)
        self._put(goals, params, obs, lengths, counts)
        self._steps += int(lengths.sum())

    def check_task(self, task) -> "Buffer":
        """Raise ``ValueError`` unless this buffer was made for ``task`` (name, goal, parameter and step sizes).

        Returns the buffer, so that ``Buffer.load(path).check_task(task)`` reads well.
        """
        expected = {"task_name": task.name, "goal_dim": task.goal_dim, "param_dim": task.param_dim,
                    "max_steps": task.max_steps}
        for name, value in expected.items():
            if getattr(self, name) != value:
                raise ValueError(f"buffer does not match task {task.name!r}: its {name} is "
                                 f"{getattr(self, name)!r}, the task's {value!r}")
        return self

    def trajectories(self) -> Trajectories:
        """The stored trajectories (views of the buffer's arrays)."""
        return Trajectories(self.obs, self.lengths)

    def head(self, budget_steps: int) -> "Buffer":
        """A copy of the buffer as it stood when ``budget_steps`` steps had been spent.

        The entries whose ``step_counts`` is at most ``budget_steps``. For a
        buffer made by :func:`~goalmap.method.exploration.explore`, this equals the
        buffer of the same run with that smaller budget (apart from
        ``config["budget_steps"]``), so one long run gives a whole curve.
        """
        check_int(budget_steps, "budget_steps")
        m = int(np.searchsorted(self.step_counts, budget_steps, side="right"))
        config = dict(self.config, budget_steps=int(budget_steps)) if "budget_steps" in self.config else self.config
        return Buffer(self.task_name, self.goals[:m].copy(), self.params[:m].copy(), self.obs[:m].copy(),
                      self.lengths[:m].copy(), int(self.lengths[:m].sum()), config, self.step_counts[:m].copy())

    # -- nearest-goal queries ---------------------------------------------------------
    def _trees(self):
        """The KD-trees of :func:`tree_blocks`, built on first use and kept while their block exists."""
        blocks = tree_blocks(self._n)
        goals = self._store["goals"]
        cache = {}
        for start, size in blocks:
            tree = self._tree_cache.get((start, size))
            cache[(start, size)] = cKDTree(goals[start: start + size]) if tree is None else tree
        self._tree_cache = cache
        return blocks

    def nearest(self, query_goals, k: int = 1):
        """The ``k`` buffer entries whose goals are nearest each query (Euclidean).

        ``query_goals`` is ``(m, goal_dim)``. Returns ``(dist, idx)``, both
        ``(m, k)``, nearest first. Distances are exact; among entries at
        exactly the same distance, which one comes first is fixed by the
        buffer's contents (deterministic) but otherwise unspecified.
        """
        q = _as_array(query_goals, "query_goals", np.float64, 2)
        if q.shape[1] != self.goal_dim:
            raise ValueError(f"query_goals must have shape (m, {self.goal_dim}), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError("query_goals must be finite")
        check_int(k, "k")
        if not 1 <= k <= self._n:
            raise ValueError(f"k must lie in [1, len(buffer) = {self._n}], got {k}")
        m = len(q)
        parts_d, parts_i = [], []
        for start, size in self._trees():  # one KD-tree per block, oldest first
            kt = min(k, size)
            d, i = self._tree_cache[(start, size)].query(q, k=kt)
            parts_d.append(np.reshape(d, (m, kt)))
            parts_i.append(np.reshape(i, (m, kt)).astype(np.int64) + start)
        scanned = self._n - self._n % TREE_BLOCK
        if scanned < self._n:  # exact scan of the newest entries, which have no tree yet
            tail = self._store["goals"][scanned: self._n]
            kt = min(k, len(tail))
            d = np.empty((m, kt))
            i = np.empty((m, kt), np.int64)
            for r in range(0, m, _SCAN_ROWS):
                dd = np.sqrt(((q[r: r + _SCAN_ROWS, None, :] - tail[None]) ** 2).sum(-1))
                if kt == 1:
                    j = np.argmin(dd, axis=1)[:, None]
                else:
                    j = np.argsort(dd, axis=1, kind="stable")[:, :kt]
                d[r: r + _SCAN_ROWS] = np.take_along_axis(dd, j, 1)
                i[r: r + _SCAN_ROWS] = j + scanned
            parts_d.append(d)
            parts_i.append(i)
        if len(parts_d) == 1:
            return parts_d[0], parts_i[0]
        d = np.concatenate(parts_d, axis=1)
        i = np.concatenate(parts_i, axis=1)
        order = np.argsort(d, axis=1, kind="stable")[:, :k]  # ties: the older entry first
        return np.take_along_axis(d, order, 1), np.take_along_axis(i, order, 1)

    # -- files ------------------------------------------------------------------------
    def _header(self) -> dict:
        return {
            "format": FORMAT_NAME, "version": FORMAT_VERSION, "task_name": self.task_name,
            "config": self.config, "steps": self._steps, "n": self._n, "goal_dim": self.goal_dim,
            "param_dim": self.param_dim, "max_steps": self.max_steps,
        }

    def save(self, path) -> Path:
        """Write the buffer to ``path`` (one ``.npz`` archive with a JSON header), atomically.

        Returns the path written. The file appears complete or not at all.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {name: self._view(name) for name in _ARRAYS}
        arrays["header"] = np.array(json.dumps(self._header(), sort_keys=True))
        with atomic_writer(path) as f:
            np.savez(f, **arrays)
        return path

    @classmethod
    def load(cls, path, data: bytes | None = None) -> "Buffer":
        """Read a buffer written by :meth:`save` (``data``: the file's bytes, already read; ``path`` then only
        names it).

        Raises ``FileNotFoundError`` for a missing file and ``ValueError`` for
        a truncated or corrupted file, another kind of file, another format
        version, or arrays that do not match the header.
        """
        path = Path(path)
        if data is None and not path.is_file():
            raise FileNotFoundError(f"no buffer file at {path}")
        bad = f"{path} is not a goalmap buffer file"
        try:
            z = np.load(path if data is None else io.BytesIO(data), allow_pickle=False)
        except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:  # not an .npz (a .npy, an image...)
            raise ValueError(f"{bad}, or it is truncated or corrupted ({type(exc).__name__})") from exc
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise ValueError(f"{bad} (a single array, not an .npz archive)")
        try:
            with z:
                if "header" not in z.files:
                    raise ValueError(f"{bad} (no header)")
                header = json.loads(str(z["header"][()]))
                if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
                    raise ValueError(f"{bad} (its header is not a goalmap buffer's)")
                if header.get("version") != FORMAT_VERSION:
                    raise ValueError(
                        f"{path} has buffer format version {header.get('version')!r}; "
                        f"this goalmap reads version {FORMAT_VERSION}"
                    )
                missing = [name for name in _ARRAYS if name not in z.files]
                if missing:
                    raise ValueError(f"{path} is missing the arrays {missing}")
                arrays = {name: z[name] for name in _ARRAYS}
        except (zipfile.BadZipFile, EOFError, OSError, KeyError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path} is truncated or corrupted and cannot be read as a buffer: {exc}") from exc
        except ValueError as exc:
            if str(path) in str(exc):
                raise
            raise ValueError(f"{path} is truncated or corrupted and cannot be read as a buffer: {exc}") from exc
        n = header.get("n")
        expected = {
            "goals": (n, header.get("goal_dim")), "params": (n, header.get("param_dim")),
            "obs": (n, (header.get("max_steps") or 0) + 1, 2), "lengths": (n,), "step_counts": (n,),
        }
        for name, shape in expected.items():
            if arrays[name].shape != shape:
                raise ValueError(f"{path}: array {name} has shape {arrays[name].shape}, the header says {shape}")
        try:
            return cls(header["task_name"], arrays["goals"], arrays["params"], arrays["obs"], arrays["lengths"],
                       header["steps"], header["config"], arrays["step_counts"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{path} holds an inconsistent buffer: {exc}") from exc

    def __repr__(self) -> str:
        return (f"Buffer({self.task_name!r}, entries={self._n}, steps={self._steps}, "
                f"goal_dim={self.goal_dim}, param_dim={self.param_dim})")
