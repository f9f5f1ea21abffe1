"""Result files: one run, its id, the schema every file is checked against, and where it came from.

A *run* is one (experiment, task, method, seed, profile, config); its id
hashes all of these, so a changed config makes a new run. A finished run is
the JSON file ``results/<experiment>/<run-id>.json``. Every file is checked
when it is read (:func:`read_result`): the schema, a non-empty curve of
finite scores, and the run id, which must be the hash of the fields the file
holds and the name it is filed under, and the file's **digest**: the
sha256 of everything else it holds (curve, settings, provenance, times;
:func:`content_digest`), which :func:`stamp` writes into every new result. A
number edited by hand, in valid JSON, no longer matches it. A file that fails
names itself in the error; the sweep runner moves it aside
(:func:`quarantine`) and runs it again, and ``goalmap report`` lists it as not
counted.

Each new result also records its provenance (:func:`provenance`): the hash
of the library's code, the git commit when run from a checkout, the versions
of Python and of the libraries the numbers depend on, the CPU and the thread
count.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import subprocess
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from goalmap.core.version import code_hash  # re-exported: which code made a result

#: Keys every results file holds (the schema checked by :func:`validate_result`).
RESULT_KEYS = {
    "experiment": str, "task": str, "method": str, "seed": int, "profile": str, "config": dict,
    "curve": list, "goalmap_version": str, "wall_time_s": float, "run_id": str,
}
#: Keys a results file may hold besides (results made before provenance was recorded lack them).
OPTIONAL_KEYS = {"provenance": dict, "settings": dict, "phases": dict, "fit_cache": dict}
"""``phases``: seconds per phase of the run (:mod:`goalmap.core.timing`), where its wall time went;
``fit_cache``: the fits the run found done by an earlier run of its sweep (:mod:`goalmap.core.fit_cache`)."""


@dataclass(frozen=True)
class Run:
    """One run of a sweep."""

    experiment: str
    """Experiment name, e.g. ``data-efficiency``."""
    task: str
    """A ``make_task`` name."""
    method: str
    """``ours``, ``ppo``, ``bc`` or a variant such as ``ours-sigma0.01``."""
    seed: int
    """Seed of every random draw of the run."""
    profile: str
    """``quick`` or ``full``."""
    config: dict = field(default_factory=dict, hash=False, compare=False)
    """The experiment's config (budgets, grids), JSON-able: what its runner is called with."""
    settings: dict = field(default_factory=dict, hash=False, compare=False)
    """Every other setting the run depends on, JSON-able: the task (layout, physics, instructions)
    and the method's (follower, exploration, PPO or BC). Recorded and hashed, so that a changed
    default makes a new run."""

    @property
    def run_id(self) -> str:
        """``<task>-<method>-s<seed>-<hash>``: the hash covers the whole run, config and settings included."""
        fields_ = [self.experiment, self.task, self.method, self.seed, self.profile, self.config]
        if self.settings:
            fields_.append(self.settings)
        blob = json.dumps(fields_, sort_keys=True, default=str)
        digest = hashlib.sha256(blob.encode()).hexdigest()[:10]
        return f"{self.task}-{self.method}-s{self.seed}-{digest}"

    def path(self, results_dir) -> Path:
        """Where the run's result lives."""
        return Path(results_dir) / self.experiment / f"{self.run_id}.json"

    @classmethod
    def of(cls, record: dict) -> "Run":
        """The run a result record says it is."""
        return cls(record["experiment"], record["task"], record["method"], record["seed"], record["profile"],
                   record["config"], record.get("settings") or {})


def curve_point(steps, scores, task, **extra) -> dict:
    """One point of a curve: ``steps``, the mean ``score`` and ``success`` rate over ``scores`` (one per
    instruction, by ``task``'s metric and threshold), the ``scores`` themselves, and ``extra`` fields."""
    import numpy as np

    scores = np.asarray(scores, dtype=np.float64)
    return {"steps": int(steps), "score": float(scores.mean()), "success": float(task.success(scores).mean()),
            "scores": scores.tolist(), **extra}


def content_digest(data: dict) -> str:
    """The sha256 of a results record without its ``digest`` field (its JSON, keys sorted)."""
    body = {k: v for k, v in data.items() if k != "digest"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def stamp(record: dict) -> dict:
    """``record`` with its ``digest`` (:func:`content_digest`): what every results file holds."""
    return {**{k: v for k, v in record.items() if k != "digest"}, "digest": content_digest(record)}


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def validate_result(data, *, path=None, run: Run | None = None) -> dict:
    """Check a results record; return it or raise ``ValueError`` (naming ``path`` when given).

    The schema (:data:`RESULT_KEYS`), a non-empty curve whose points hold
    finite ``steps`` and ``score`` (and finite per-instruction ``scores``),
    a run id that is the hash of the record's own fields, the file name
    ``<run id>.json`` when ``path`` is given, the fields of ``run`` when
    given (the run it was filed for), and the digest of its content
    (:func:`content_digest`).
    """
    where = f"{path}: " if path is not None else ""

    def fail(msg):
        raise ValueError(f"{where}{msg}")

    if not isinstance(data, dict):
        fail(f"a result must be a JSON object, got {type(data).__name__}")
    for key, typ in {**RESULT_KEYS, **{k: t for k, t in OPTIONAL_KEYS.items() if k in data}}.items():
        if key not in data:
            fail(f"result is missing the key {key!r}")
        ok = isinstance(data[key], (int, float)) if typ is float else isinstance(data[key], typ)
        if not ok or (typ is int and isinstance(data[key], bool)):
            fail(f"result key {key!r} must be {typ.__name__}, got {data[key]!r}")
    if not data["curve"]:
        fail("the curve is empty")
    for point in data["curve"]:
        if not (isinstance(point, dict) and {"steps", "score"} <= set(point)):
            fail(f"curve points must hold 'steps' and 'score', got {point!r}")
        if not (_finite(point["steps"]) and _finite(point["score"])):
            fail(f"curve points must hold finite steps and scores, got {point!r}")
        if "scores" in point and not (isinstance(point["scores"], list) and all(map(_finite, point["scores"]))):
            fail(f"per-instruction scores must be finite numbers, got {point['scores']!r}")
    expected = Run.of(data).run_id
    if data["run_id"] != expected:
        fail(f"the run id {data['run_id']!r} is not that of the run the file describes ({expected!r}): "
             "its fields were edited, or it was made for another run")
    if path is not None and Path(path).stem != data["run_id"]:
        fail(f"the file is named {Path(path).name!r} but holds the run {data['run_id']!r}")
    if run is not None and expected != run.run_id:
        fail(f"the file holds the run {expected!r}, not {run.run_id!r}")
    if not isinstance(data.get("digest"), str):
        fail("the result has no digest of its content (a file written before digests, or one whose digest was "
             "removed): it is not counted")
    if data["digest"] != content_digest(data):
        fail("its content does not match its digest: a number or setting was changed after the run wrote it")
    return data


def read_result(path, run: Run | None = None) -> dict:
    """One results file, parsed and validated (:func:`validate_result`); ``ValueError`` naming it if not.

    Only a plain file is read: a symbolic link (it could point at an edited copy anywhere) or a folder under a
    results file's name is refused by name. A missing file is ``FileNotFoundError``.
    """
    path = Path(path)
    if path.is_symlink():
        raise ValueError(f"{path}: a symbolic link, not a results file (results are read from plain files only)")
    if path.is_dir():
        raise ValueError(f"{path}: a folder, not a results file")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a valid JSON results file ({exc})") from exc
    return validate_result(data, path=path, run=run)


def quarantine(path) -> Path:
    """Move a bad results file aside, to ``<name>.corrupt`` (numbered if taken); returns where it went."""
    path = Path(path)
    target = path.with_name(path.name + ".corrupt")
    k = 1
    while target.exists():
        target = path.with_name(f"{path.name}.corrupt{k}")
        k += 1
    os.replace(path, target)
    return target


def load_results(results_dir, experiment: str | None = None) -> list[dict]:
    """Every result under ``results_dir`` (optionally of one experiment), validated, sorted by run id.

    A file that fails validation raises ``ValueError`` naming it.
    """
    root = Path(results_dir)
    pattern = f"{experiment}/*.json" if experiment else "*/*.json"
    return [read_result(p) for p in sorted(root.glob(pattern))]


# -- provenance ---------------------------------------------------------------------------

@lru_cache(maxsize=1)
def _git_commit() -> str | None:
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return None
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=10)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "goalmap"],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() + ("+changes" if dirty.stdout.strip() else "")


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), as results record it."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


#: The code this process runs, read once (files changed later do not change it).
_STARTUP = {}


def code_provenance() -> dict:
    """``{"code_hash", "git_commit"}`` of the code this process runs, read at the first call and kept.

    :func:`~goalmap.experiments.runner.run_sweep` calls it before any run (its worker processes inherit
    it), so that a commit made while a sweep runs is not credited with its results. Nothing calls it at
    import: importing goalmap runs no ``git``."""
    if not _STARTUP:
        _STARTUP.update(code_hash=code_hash(), git_commit=_git_commit())
    return _STARTUP


def provenance() -> dict:
    """Where a result comes from: code, versions, machine (recorded in every new results file).

    The code hash and git commit are those of the code when the process
    started (:func:`code_provenance`, called when a sweep starts), so that a commit made while a sweep
    runs is not credited with its results.
    """
    from importlib.metadata import PackageNotFoundError, version

    def v(pkg):
        try:
            return version(pkg)
        except PackageNotFoundError:
            return None

    import torch

    start = code_provenance()
    return {
        "code_hash": start["code_hash"], "git_commit": start["git_commit"],
        "python": platform.python_version(),
        "versions": {p: v(p) for p in ("goalmap", "numpy", "scipy", "torch", "mujoco", "gymnasium",
                                       "stable-baselines3")},
        "cpu": cpu_model(), "cpu_count": os.cpu_count(), "torch_threads": torch.get_num_threads(),
        "platform": platform.platform(),
    }


# -- measurements kept beside the runs ---------------------------------------------------------

def write_measurement(path, fmt: str, payload: dict) -> Path:
    """Write a measurement that is not a run (chapter 10's reading rates, say) to ``path`` as JSON, atomically:
    ``payload`` with its ``format`` (``fmt``) and :func:`provenance` (the code as this process started)."""
    from goalmap.core.io import write_json_atomic

    path = Path(path)
    write_json_atomic(path, {**payload, "format": fmt, "provenance": provenance()})
    return path


def read_measurement(path, fmt: str, *, how: str) -> dict:
    """The measurement :func:`write_measurement` wrote to ``path``, checked to be of format ``fmt``;
    a missing file is a ``FileNotFoundError`` saying ``how`` to write it."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no {fmt} measurement at {path}: write it with {how}")
    try:
        data = json.loads(path.read_text())
    except ValueError as exc:
        raise ValueError(f"{path} is not JSON ({exc}): write it again with {how}") from exc
    if not isinstance(data, dict) or data.get("format") != fmt:
        raise ValueError(f"{path} is not a {fmt} measurement (its format: "
                         f"{data.get('format') if isinstance(data, dict) else type(data).__name__!r})")
    return data
