"""The paper's experiments (the book, chapters 6 to 9): definitions, the sweep runner and summaries.

``run_experiment("data-efficiency", "quick")`` runs every (task, method, seed)
of an experiment, skipping the runs already in ``results/``.
"""

from pathlib import Path as _Path

from goalmap.experiments.definitions import (
    EXPERIMENTS,
    ActionSwapConfig,
    DataEfficiencyConfig,
    InstructionSwapConfig,
    NoiseAblationConfig,
    execute,
    experiment_config,
    methods_of,
    plan_runs,
)
from goalmap.experiments.runner import Run, load_results, run_sweep, validate_result
from goalmap.experiments.summary import (
    mean_curve,
    steps_to_threshold,
    threshold_markdown,
    threshold_table,
    thresholds,
)

#: The project's top folder (where ``results/`` lives), for an editable install.
PROJECT_ROOT = _Path(__file__).resolve().parents[2]


def run_experiment(name: str, profile: str = "quick", *, tasks=None, methods=None, seeds=None, jobs=None,
                   results_dir="results", progress: bool = True):
    """Run (or resume) experiment ``name`` on ``profile``; return the paths of its results."""
    runs = plan_runs(name, profile, tasks=tasks, methods=methods, seeds=seeds)
    return run_sweep(runs, execute, results_dir=results_dir, jobs=jobs, progress=progress)


__all__ = [
    "EXPERIMENTS", "ActionSwapConfig", "DataEfficiencyConfig", "InstructionSwapConfig", "NoiseAblationConfig",
    "Run", "execute", "experiment_config", "load_results", "mean_curve", "methods_of", "plan_runs",
    "full_results", "load_results_file", "results_for", "run_experiment", "run_sweep", "steps_to_threshold", "threshold_markdown", "threshold_table", "thresholds", "validate_result",
]


def library_hash() -> str:
    """A hash of the library's source files: keys caches of results computed by this code."""
    import hashlib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


def full_results(name: str, *, results_dir=None):
    """The committed full-profile results of experiment ``name``, or ``None`` unless every run is there."""
    from pathlib import Path

    results_dir = Path(results_dir) if results_dir is not None else PROJECT_ROOT / "results"
    runs = plan_runs(name, "full")
    if all(r.path(results_dir).exists() for r in runs):
        return [load_results_file(r.path(results_dir)) for r in runs]
    return None


def results_for(name: str, *, profile: str | None = None, results_dir=None, scratch_dir=None,
                jobs=None, progress: bool = True) -> tuple[list, str]:
    """The results of experiment ``name`` for the book: ``(records, where)``.

    On the ``full`` profile, the committed full results in ``results_dir`` when
    every run is there. Otherwise the ``quick`` profile is run live, into
    ``scratch_dir/<library hash>`` (so that running the notebooks twice, as
    the tests and the book build do, computes them once per version of the
    code). ``where`` says which.
    """
    from pathlib import Path

    from goalmap.profiles import get_profile

    profile = profile or get_profile().name
    results_dir = Path(results_dir) if results_dir is not None else PROJECT_ROOT / "results"
    scratch_dir = Path(scratch_dir) if scratch_dir is not None else PROJECT_ROOT / "_build" / "results"
    if profile == "full":
        full = full_results(name, results_dir=results_dir)
        if full is not None:
            return full, f"full profile, results/{name}"
    scratch = Path(scratch_dir) / library_hash()
    runs = plan_runs(name, "quick")
    run_sweep(runs, execute, results_dir=scratch, jobs=jobs, progress=progress)
    return [load_results_file(r.path(scratch)) for r in runs], "quick profile, run live"


def load_results_file(path) -> dict:
    """One results file, validated."""
    import json

    with open(path) as f:
        return validate_result(json.load(f))
