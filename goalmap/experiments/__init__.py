"""The paper's experiments (the book, chapters 6 to 9): records, the sweep runner and summaries.

An experiment is one record (:class:`Experiment`), registered by name
(:func:`register_experiment`); the paper's four are in
:mod:`goalmap.experiments.catalog.definitions`. ``run_experiment("data-efficiency",
"quick")`` runs every (task, method, seed) of one, skipping the runs already
in ``results/``.
"""

from pathlib import Path as _Path

from goalmap.experiments import catalog  # noqa: F401  (registers every experiment of the catalogue)
from goalmap.experiments.catalog.definitions import (
    ActionSwapConfig,
    DataEfficiencyConfig,
    InstructionSwapConfig,
    NoiseAblationConfig,
)
from goalmap.experiments.registry import (
    Experiment,
    config_dict,
    experiment_names,
    get_experiment,
    register_experiment,
    unregister_experiment,
)
from goalmap.experiments.results import Run, code_hash, load_results, read_result, validate_result
from goalmap.experiments.runner import execute, plan_runs, run_sweep
from goalmap.experiments.summary import (
    mean_curve,
    steps_to_threshold,
    threshold_markdown,
    threshold_table,
    thresholds,
)

#: The project's top folder (where ``results/`` lives), for an editable install.
PROJECT_ROOT = _Path(__file__).resolve().parents[2]


def experiment_config(name: str, profile: str):
    """The config of experiment ``name`` on ``profile`` (its record's)."""
    return get_experiment(name).config(profile)


def methods_of(name: str) -> tuple:
    """The methods experiment ``name`` compares."""
    return get_experiment(name).methods


def run_experiment(name: str, profile: str = "quick", *, tasks=None, methods=None, seeds=None, jobs=None,
                   results_dir="results", progress: bool = True):
    """Run (or resume) experiment ``name`` on ``profile``; return the paths of its results."""
    runs = plan_runs(name, profile, tasks=tasks, methods=methods, seeds=seeds)
    return run_sweep(runs, execute, results_dir=results_dir, jobs=jobs, progress=progress)


def library_hash() -> str:
    """A hash of the library's source files: keys caches of results computed by this code."""
    return code_hash()


def full_results(name: str, *, results_dir=None, by_task: bool = False):
    """The committed full-profile results of experiment ``name``, or ``None`` unless every run is there.

    ``by_task``: the runs of every task all of whose runs are there (``None`` if no task's are)."""
    results_dir = _Path(results_dir) if results_dir is not None else PROJECT_ROOT / "results"
    runs = plan_runs(name, "full")
    done = {t for t in dict.fromkeys(r.task for r in runs)
            if all(r.path(results_dir).exists() for r in runs if r.task == t)}
    if by_task:
        runs = [r for r in runs if r.task in done]
    if runs and all(r.task in done for r in runs):
        return [load_results_file(r.path(results_dir)) for r in runs]
    return None


def results_for(name: str, *, profile: str | None = None, results_dir=None, scratch_dir=None,
                jobs=None, progress: bool = True, by_task: bool = False) -> tuple[list, str]:
    """The results of experiment ``name`` for the book: ``(records, where)``.

    On the ``full`` profile, the committed full results in ``results_dir`` when
    every run is there (``by_task``: of the tasks all of whose runs are there,
    when there is one). Otherwise the ``quick`` profile is run live, into
    ``scratch_dir/<library hash>`` (so that running the notebooks twice, as
    the tests and the book build do, computes them once per version of the
    code). ``where`` says which.
    """
    from goalmap.tasks.profiles import get_profile

    profile = profile or get_profile().name
    results_dir = _Path(results_dir) if results_dir is not None else PROJECT_ROOT / "results"
    scratch_dir = _Path(scratch_dir) if scratch_dir is not None else PROJECT_ROOT / "_build" / "results"
    if profile == "full":
        full = full_results(name, results_dir=results_dir, by_task=by_task)
        if full is not None:
            tasks = list(dict.fromkeys(r["task"] for r in full))
            some = "" if len(tasks) == len(get_experiment(name).task_names("full")) else f" ({', '.join(tasks)})"
            return full, f"full profile, results/{name}{some}"
    scratch = _Path(scratch_dir) / library_hash()
    runs = plan_runs(name, "quick")
    run_sweep(runs, execute, results_dir=scratch, jobs=jobs, progress=progress)
    return [load_results_file(r.path(scratch)) for r in runs], "quick profile, run live"


def load_results_file(path) -> dict:
    """One results file, validated (:func:`goalmap.experiments.results.read_result`)."""
    return read_result(path)


__all__ = [
    "PROJECT_ROOT", "ActionSwapConfig", "DataEfficiencyConfig", "Experiment", "InstructionSwapConfig",
    "NoiseAblationConfig", "Run", "config_dict", "execute", "experiment_config", "experiment_names",
    "full_results", "get_experiment", "library_hash", "load_results", "load_results_file", "mean_curve",
    "methods_of", "plan_runs", "read_result", "register_experiment", "results_for", "run_experiment", "run_sweep",
    "steps_to_threshold", "threshold_markdown", "threshold_table", "thresholds", "unregister_experiment",
    "validate_result",
]
