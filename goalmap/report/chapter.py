"""The cells the experiment chapters share (chapters 6 to 9): each chapter keeps its prose and analysis.

Every function takes the experiment's name and returns what the cell shows:

- :func:`show_config`: the profile the book is built with and the experiment's config on it;
- :func:`full_figure`: the figure of the committed full-profile results (or, while some are
  missing, the table of what is there);
- :func:`steps_table`: steps to the success threshold of every task and method;
- :func:`glue_results`: the numbers the prose cites, glued from ``results/summary.json``;
- :func:`quick_run`, :func:`quick_table`: on the quick profile, the experiment run live (its figure, its table).

Figures are written under the project's ``_build/figures/``, wherever the
notebook runs.
"""

from __future__ import annotations

from IPython.display import Markdown

from goalmap.experiments import PROJECT_ROOT, full_results, get_experiment, plan_runs, results_for, thresholds
from goalmap.experiments.summary import threshold_markdown
from goalmap.plots import figure_experiment, method_label, use_book_style
from goalmap.report import report
from goalmap.tasks.profiles import get_profile

use_book_style()  # text as large as the body's at the column's width, and a record of it for the book's check

FIGURES = PROJECT_ROOT / "_build" / "figures"
"""Where the chapters' figures are written (PNG and SVG)."""
RESULTS = PROJECT_ROOT / "results"
"""The committed full-profile results."""


def show_config(name: str) -> str:
    """Print the profile and the experiment's config on it; returns the profile's name."""
    profile = get_profile().name
    exp = get_experiment(name)
    print(f"profile: {profile}")
    print(f"{exp.label} {exp.name}: {exp.config(profile)}")
    return profile


def full_figure(name: str):
    """The figure of the committed full results of ``name``, of the tasks all of whose runs are committed
    (those not yet complete named), or the table of what is there when no task's are."""
    full = full_results(name, by_task=True)
    if full is None:
        print("The full-profile results are not all committed yet:")
        return steps_table(name)
    waiting = [t for t in dict.fromkeys(r.task for r in plan_runs(name, "full")) if t not in {r["task"] for r in full}]
    print(f"{len(full)} runs (full profile, results/{name})"
          + (f";\nnot yet complete, so left empty: {', '.join(waiting)}" if waiting else ""))
    return figure_experiment(full, name, thresholds(), save_to=FIGURES / name)


def steps_table(name: str) -> Markdown:
    """Steps to the threshold of every (task, method) of ``name``'s full results, as Markdown."""
    return Markdown(report.steps_markdown(RESULTS, name))


def glue_results() -> dict:
    """Glue every number the results pages' prose cites (:func:`report.page_numbers` of ``results/summary.json``).

    Returns them, by glue name; the prose cites them as ``{glue:text}`name```.
    """
    import json

    from myst_nb import glue

    numbers = report.page_numbers(json.loads((RESULTS / report.SUMMARY_FILE).read_text()))
    for key, value in numbers.items():
        glue(key, value, display=False)
    return numbers


def quick_run(name: str):
    """On the quick profile, run ``name`` live (cached per version of the code) and return its figure; else a note."""
    if get_profile().name != "quick":
        print("Full profile: see the figure above.")
        return None
    records, where = results_for(name, progress=False)
    print(f"{len(records)} runs ({where})")
    return figure_experiment(records, name, thresholds(), save_to=FIGURES / f"{name}-quick")


def quick_table(name: str):
    """On the quick profile, the steps-to-threshold table of :func:`quick_run`'s runs (cached); else nothing."""
    if get_profile().name != "quick":
        return None
    records, _ = results_for(name, progress=False)
    return Markdown(threshold_markdown(records, x_unit="steps", label=method_label))
