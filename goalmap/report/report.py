"""The reproduction report: the claims' verdicts and the steps to threshold, from the full-profile results.

The claims, their rules and their judging live in
:mod:`goalmap.report.claims` (re-exported here); this module loads the
results (only full-profile runs count; a task whose runs are not all present
is listed as missing and left out of the verdict), writes the tables of the
book's reproduction page and ``results/summary.json``, and gives the page the
numbers its prose cites (:func:`page_numbers`), so that none is typed by hand.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from goalmap.core.tables import markdown_table
from goalmap.experiments.registry import experiment_names, get_experiment
from goalmap.experiments.results import read_result
from goalmap.experiments.runner import plan_runs
from goalmap.experiments.summary import (
    steps_to_threshold,
    thresholds,
)
from goalmap.plots.style import method_label
from goalmap.report.claims import (  # noqa: F401  (the claims' names, re-exported)
    CLAIMS,
    PAPER_TASKS,
    RULES,
    SENTENCES,
    Check,
    Verdict,
    judge,
    mean_curves,
)

# -- loading ------------------------------------------------------------------------------

def load_full_results(results_dir, experiments=None) -> tuple[dict, dict]:
    """The full-profile results present in ``results_dir``, by experiment (``experiments``, default those of
    the report), and what is missing.

    Returns ``(records, missing)``: ``records[experiment]`` lists the records
    of every (task, method) whose planned runs are all present;
    ``missing[experiment]`` lists ``(task, method, present, planned)`` of the
    others.
    """
    records, missing = {}, {}
    for name in experiments or experiment_names(report=True):
        records[name], missing[name] = [], []
        for key, runs in group_runs(plan_runs(name, "full")).items():
            good = []
            for r in runs:
                try:
                    good.append(read_result(r.path(results_dir), r))
                except (OSError, ValueError):  # missing, or not valid: named by skipped_files
                    pass
            if len(good) == len(runs):
                records[name] += good
            else:
                missing[name].append((*key, len(good), len(runs)))
    return records, missing


def skipped_files(results_dir) -> list[tuple[str, str]]:
    """The results files under ``results_dir`` that the report does not use, and why: ``(path, reason)``.

    Files of another profile (the quick one), of runs no longer planned (a
    changed config), and files that fail validation.
    """
    results_dir = Path(results_dir)
    planned = {str(r.path(results_dir)) for name in experiment_names() for r in plan_runs(name, "full")}
    for name in experiment_names():  # the selection seeds' runs are planned too
        extra = (get_experiment(name).selection_seeds or {}).get("full")
        if extra:
            planned |= {str(r.path(results_dir)) for r in plan_runs(name, "full", seeds=extra)}
    out = []
    for p in sorted(results_dir.glob("*/*.json")):
        try:
            data = read_result(p)
        except ValueError as exc:
            out.append((str(p), f"not valid: {exc}"))
            continue
        if data["profile"] != "full":
            out.append((str(p), f"{data['profile']}-profile result (the report reads the full profile only)"))
        elif str(p) not in planned:
            out.append((str(p), "a run the full profile no longer plans (another config, or another experiment)"))
    return out


def group_runs(runs) -> dict:
    """Planned runs grouped by (task, method)."""
    out = {}
    for r in runs:
        out.setdefault((r.task, r.method), []).append(r)
    return out


# -- verdicts ---------------------------------------------------------------------------

def verdicts(results_dir) -> list[Verdict]:
    """The verdict of every claim of :data:`CLAIMS` from the full-profile results in ``results_dir``."""
    return judge(*load_full_results(Path(results_dir)))


# -- Markdown -----------------------------------------------------------------------------

def verdict_markdown(results_dir, verdicts_: list | None = None) -> str:
    """The reproduction table: one row per claim, with its verdict and the tally of its checks.

    ``verdicts_``: :func:`verdicts` of ``results_dir`` if already computed (else computed here).
    """
    rows = []
    for v in verdicts_ or verdicts(results_dir):
        detail = f"{v.tally()} (of {len(v.counted)} checks)" if v.counted else "no complete results"
        extra = len(v.checks) - len(v.counted)
        if extra:
            detail += f"; {extra} more on other tasks, as extensions"
        if v.missing:
            detail += f"; not yet measured on {', '.join(v.missing)}"
        rows.append([f"({v.number}) {v.claim}", v.experiment, detail, f"**{v.verdict}**"])
    return markdown_table(["claim of the paper", "experiment", "measured", "verdict"], rows)


def checks_markdown(results_dir, number: int, verdicts_: list | None = None) -> str:
    """The checks of claim ``number``, one row each, with their axis and numbers (``verdicts_`` as above)."""
    v = next(v for v in verdicts_ or verdicts(results_dir) if v.number == number)
    if not v.checks:
        return "*No complete full-profile results for this claim yet.*"
    rows = [[c.task + (" (extension)" if c.extension else ""), c.part, c.outcome, c.axis, c.evidence]
            for c in v.checks]
    return markdown_table(["task", "part", "outcome", "axis", "numbers (mean [95% interval], success rate)"], rows)


def steps_data(results_dir, experiments=None) -> list[dict]:
    """Steps to the threshold of every planned (experiment, task, method) of the full profile (of
    ``experiments``, default those of the report).

    One dict per row: ``experiment``, ``task``, ``method``, ``steps`` (the
    first budget from which the mean score over seeds stays at or below the
    task's threshold, ``None`` if none), ``budget`` (the largest budget),
    ``final`` (the mean score there), ``success`` (the mean success rate there), ``unit`` (the experiment's, :meth:`Experiment.unit`) and
    ``runs`` / ``planned`` (results present of those planned; ``steps``,
    ``budget`` and ``final`` are ``None`` unless all are present).
    """
    experiments = list(experiments or experiment_names(report=True))
    records, missing = load_full_results(Path(results_dir), experiments)
    thr = thresholds()
    out = []
    for exp in experiments:
        curves = mean_curves(records[exp])
        absent = {(t, m): (p, n) for t, m, p, n in missing[exp]}
        for task in get_experiment(exp).task_names():
            for m in get_experiment(exp).methods:
                row = {"experiment": exp, "task": task, "method": m,
                       "unit": get_experiment(exp).unit(m),
                       "steps": None, "budget": None, "final": None, "success": None}
                if (task, m) in curves:
                    c = curves[task, m]
                    row.update(steps=steps_to_threshold(c, thr[task]), budget=int(round(c["x"][-1])),
                               final=float(c["mean"][-1]), success=_rate(c["success"][-1]),
                               runs=c["n"], planned=c["n"])
                else:
                    row.update(runs=absent[task, m][0], planned=absent[task, m][1])
                out.append(row)
    return out


def steps_markdown(results_dir, experiment: str, data: list | None = None) -> str:
    """Steps to the success threshold of every (task, method) of ``experiment``: one row per task.

    Each cell is the first budget from which the mean score over seeds stays
    at or below the task's threshold, in the units of the experiment's record; "not
    reached" gives the largest budget and the final mean score instead.
    """
    exp = get_experiment(experiment)
    rows_by = {(r["task"], r["method"]): r for r in (data or steps_data(results_dir, [experiment]))
               if r["experiment"] == experiment}
    methods = exp.methods
    rows = []
    for task in exp.task_names():
        cells = [task]
        for m in methods:
            r = rows_by[task, m]
            if r["budget"] is None:
                cells.append(f"not yet measured ({r['runs']} of {r['planned']} runs)")
            elif r["steps"] is None:
                cells.append(f"not reached in {r['budget']:,} (final {r['final']:.3f}{_pct(r)})")
            else:
                cells.append(f"{r['steps']:,} (final {r['final']:.3f}{_pct(r)})")
        rows.append(cells)
    header = ["task", *(f"{method_label(m)} ({exp.unit(m)})" for m in methods)]
    return markdown_table(header, rows)


def _rate(v) -> float | None:
    return None if v is None or not np.isfinite(v) else float(v)


def _pct(row) -> str:
    return "" if row.get("success") is None else f", {row['success']:.0%} success"


BADGES = {"holds": "success", "mostly holds": "success", "partly": "warning", "not reproduced": "danger",
          "inconclusive": "secondary", "not yet measured": "light"}
"""The sphinx-design badge colour of each verdict."""


def badge(verdict: str) -> str:
    """A verdict as a coloured MyST badge, e.g. ``{bdg-success}`holds```."""
    return f"{{bdg-{BADGES[verdict]}}}`{verdict}`"


def headline_markdown(results_dir, verdicts_: list | None = None) -> str:
    """The page's headline: each claim's verdict as a badge, the claim, what we measured, the paper's sentence."""
    rows = []
    for v in verdicts_ or verdicts(results_dir):
        measured = f"{v.tally()} of {len(v.counted)} checks" if v.counted else "no complete results"
        if v.missing:
            measured += f"; not yet measured on {', '.join(v.missing)}"
        rows.append([badge(v.verdict), f"**({v.number})** {v.claim}", measured, f"*{v.sentence}*"])
    # the verdict first: on a narrow screen the table scrolls, and the verdict stays in view
    return markdown_table(["verdict", "claim", "measured", "the paper says"], rows)


def page_numbers(summary_: dict) -> dict:
    """The numbers the reproduction page's prose cites, computed from a :func:`summary` (``results/summary.json``).

    Keys are glue names, values the text shown. Counts of verdicts and of
    checks by outcome, and the steps and final scores the prose discusses.
    """
    out = {}
    vs = summary_["verdicts"]
    out["claims-total"] = str(len(vs))
    for word in BADGES:
        out[f"claims-{word.replace(' ', '-')}"] = str(sum(v["verdict"] == word for v in vs))
    ppo = [c for v in vs if v["claim"] in (1, 3, 4) for c in v["checks"] if c["part"] == "vs PPO"]
    bc = [c for v in vs if v["claim"] in (1, 3, 4) for c in v["checks"] if c["part"] == "vs BC"]
    for name, checks in (("ppo", ppo), ("bc", bc)):
        out[f"vs-{name}-total"] = str(len(checks))
        for outcome in ("passes", "fails", "inconclusive"):
            out[f"vs-{name}-{outcome}"] = str(sum(c["outcome"] == outcome for c in checks))
    rows = {(r["experiment"], r["task"], r["method"]): r for r in summary_["steps_to_threshold"]}
    for (exp, task, method), r in rows.items():
        key, absent = f"{exp}-{task}-{method}", "not yet measured"
        out[f"{key}-final"] = absent if r["final"] is None else f"{r['final']:.3f}"
        out[f"{key}-steps"] = absent if r["budget"] is None else (
            "not reached" if r["steps"] is None else f"{r['steps']:,}")
        out[f"{key}-success"] = absent if r.get("success") is None else f"{r['success']:.0%}"
    for v in vs:
        for part in sorted({c["part"] for c in v["checks"]}):
            mine = [c for c in v["checks"] if c["part"] == part]
            out[f"claim{v['claim']}-{part.replace(' ', '-').lower()}-total"] = str(len(mine))
            for outcome in ("passes", "fails", "inconclusive"):
                out[f"claim{v['claim']}-{part.replace(' ', '-').lower()}-{outcome}"] = \
                    str(sum(c["outcome"] == outcome for c in mine))
    return out


# -- the summary file ---------------------------------------------------------------------

SUMMARY_FILE = "summary.json"
"""Name of the summary written next to the experiments' folders (``results/summary.json``)."""


def summary(results_dir, verdicts_: list | None = None, steps: list | None = None) -> dict:
    """Steps to threshold and verdicts of the full results in ``results_dir``, as a JSON-ready dict.

    It depends on the results files only (no time stamp), so writing it twice
    from the same results gives the same file; its thresholds are those of the book's own arenas, whatever
    optional arena is installed.
    """
    from goalmap.envs import task_names

    book_tasks = task_names()
    return {
        "format": "goalmap.experiments.summary", "version": 2, "profile": "full",
        "thresholds": {name: value for name, value in thresholds().items() if name in book_tasks},
        "steps_to_threshold": steps if steps is not None else steps_data(results_dir),
        "verdicts": [{"claim": v.number, "experiment": v.experiment, "text": v.claim, "sentence": v.sentence,
                      "rule": v.rule, "verdict": v.verdict, "missing_tasks": v.missing,
                      "checks": [{"task": c.task, "part": c.part, "outcome": c.outcome, "axis": c.axis,
                                  "extension": c.extension, "evidence": c.evidence} for c in v.checks]}
                     for v in (verdicts_ or verdicts(results_dir))],
    }


def write_summary(results_dir, verdicts_: list | None = None, steps: list | None = None) -> Path:
    """Write :func:`summary` to ``results_dir/summary.json`` (atomically); return its path."""
    from goalmap.core.io import write_json_atomic

    path = Path(results_dir) / SUMMARY_FILE
    write_json_atomic(path, summary(results_dir, verdicts_, steps))
    return path


def robustness_markdown(records: list, *, label=None, experiment: bool = True) -> str:
    """:func:`goalmap.experiments.catalog.robustness.robustness_table` as Markdown: mean score ± half its
    interval, and the success rate; ``label(method)`` names the methods (default: the book's labels);
    ``experiment=False`` leaves out the experiment's column (records of one experiment)."""
    from goalmap.core.tables import markdown_table
    from goalmap.experiments.catalog.robustness import PerturbedStarts, robustness_table
    from goalmap.plots.style import method_label

    def cell(mean, iv, ok):
        half = "" if iv is None else f" ± {(iv[1] - iv[0]) / 2:.3f}"
        return f"{mean:.3f}{half} ({ok:.0%})"

    first = 0 if experiment else 1
    body = [[r["experiment"], f"`{r['task']}`",
             (label or method_label)(r["method"]) + ("" if r.get("split") is None else f", {r['split']} sentences"),
             r["n"], f"{r['steps']:,}",
             cell(r["fixed"], r["fixed_interval"], r["fixed_success"]),
             cell(r["perturbed"], r["perturbed_interval"], r["perturbed_success"])][first:]
            for r in robustness_table(records)]
    return markdown_table(["experiment", "task", "method", "seeds", "final budget", "fixed start",
                           f"perturbed starts (noise {PerturbedStarts().start_noise})"][first:], body)


def robustness_report(results_dir) -> str:
    """:func:`robustness_markdown` of every (experiment, task, method) of the report whose full runs are
    all in ``results_dir`` and hold the robust evaluation, one table per experiment under its label and
    title (a line saying so when no run holds it)."""
    from goalmap.experiments.registry import get_experiment

    records, _ = load_full_results(results_dir)
    parts = []
    for name, runs in records.items():
        if any("perturbed" in r["curve"][-1] for r in runs):
            exp = get_experiment(name)
            parts.append(f"**{exp.label}, {exp.title.lower()}** (`{name}`)\n\n"
                         + robustness_markdown(runs, experiment=False))
    return "\n\n".join(parts) or "No committed full run holds the robust evaluation yet."


def robustness_by_method(results_dir, experiment: str = "data-efficiency") -> dict:
    """``method -> (fixed-start success, perturbed-start success)`` at ``experiment``'s final budget, each the
    mean over the tasks of :func:`goalmap.experiments.catalog.robustness.robustness_table`'s rates (what the
    reproduction page's prose cites); empty when no full run of ``experiment`` holds the robust evaluation."""
    from goalmap.experiments.catalog.robustness import robustness_table

    records, _ = load_full_results(results_dir)
    rows = robustness_table(records.get(experiment, []))
    methods = sorted({r["method"] for r in rows})
    return {m: (float(np.mean([r["fixed_success"] for r in rows if r["method"] == m])),
                float(np.mean([r["perturbed_success"] for r in rows if r["method"] == m]))) for m in methods}
