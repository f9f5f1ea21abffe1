"""The reproduction report: each claim of the paper set against the full-profile results.

The paper's five claims (section 4; listed in :data:`CLAIMS`) are stated in
words. To give each a verdict, every claim is split into checks that can be
computed from the curves: one check per task (and, for claim 5, per part of
the claim), each passing or failing. A claim **holds** when every check
passes, **partly** holds when some do, and **does not hold** when none do.
The rules are ours; they are written out in :data:`RULES` and on the
book's reproduction page, so a reader can disagree with a rule and still
read the numbers.

Only full-profile results count; a task whose runs are not all present is
listed as missing and left out of the verdict.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from goalmap.experiments.registry import experiment_names, get_experiment
from goalmap.experiments.results import read_result
from goalmap.experiments.runner import plan_runs
from goalmap.experiments.summary import (
    group,
    mean_curve,
    steps_to_threshold,
    thresholds,
)
from goalmap.tables import markdown_table

#: The paper's claims, by number: (experiment, words).
CLAIMS = {
    1: ("data-efficiency", "ours fits the task quicker than RL and BC"),
    2: ("data-efficiency", "RL needs more than 50k steps to do better; BC never gets that low within 10k"),
    3: ("instruction-swap", "ours adapts to a new instruction set with less data"),
    4: ("action-swap", "with a new action space, ours re-explores only and its error drops fast"),
    5: ("noise-ablation", "sigma = 0.5 falls fastest then rebounds after about 100k; 0.01 is slower "
                          "without a rebound; 0.1 is the most robust"),
}

#: How each claim is checked, per task (ours).
RULES = {
    1: "one check against each baseline: ours reaches the success threshold with fewer steps than PPO "
       "(environment steps), and than BC (the environment steps of its demonstrations); a method that "
       "never reaches it counts as infinitely slow, and if neither reaches it the lower final score wins",
    2: "(a) PPO's mean score does not reach the success threshold within 50k steps; and (b) BC's "
       "best mean score with at most 10k demonstration steps is worse than ours at 10k steps",
    3: "ours reaches the threshold with less adaptation data than PPO and BC (ours and BC: steps of "
       "the new demonstrations; PPO: environment steps), with the same tie rule as claim 1",
    4: "ours reaches the threshold in the new action space with fewer environment steps than PPO and "
       "than BC (steps of its new demonstrations), with the same tie rule as claim 1",
    5: "(a) 0.5 falls fastest: it reaches the threshold in the fewest steps (a tie goes to the lower "
       "score at the first budget where the tied curves differ); (b) 0.5 rebounds: its score at the last budget is more than 10% above "
       "its best score up to 100k; (c) 0.01 is slower: worse than 0.5 at the first budget; "
       "(d) 0.01 does not rebound (same 10% rule); (e) 0.1 is the most robust: the lowest mean "
       "score averaged over the whole grid",
}


@dataclass
class Check:
    """One computed check of a claim."""

    task: str
    """The task the check is about."""
    passed: bool
    """Whether it passes."""
    evidence: str
    """The numbers behind it, in words."""
    part: str = ""
    """Which part of the claim: ``vs PPO``, ``vs BC`` (claims 1, 3, 4) or a letter (claims 2, 5)."""


@dataclass
class Verdict:
    """A claim's verdict and the checks it rests on."""

    number: int
    experiment: str
    claim: str
    rule: str
    checks: list = field(default_factory=list)
    missing: list = field(default_factory=list)
    """Tasks left out because some of their full-profile runs are not present."""

    @property
    def verdict(self) -> str:
        """``holds``, ``partly``, ``does not hold`` or ``not yet measured``."""
        if not self.checks:
            return "not yet measured"
        n = sum(c.passed for c in self.checks)
        return "holds" if n == len(self.checks) else ("partly" if n else "does not hold")


# -- loading ------------------------------------------------------------------------------

def load_full_results(results_dir) -> tuple[dict, dict]:
    """The full-profile results present in ``results_dir``, by experiment, and what is missing.

    Returns ``(records, missing)``: ``records[experiment]`` lists the records
    of every (task, method) whose planned runs are all present;
    ``missing[experiment]`` lists ``(task, method, present, planned)`` of the
    others.
    """
    records, missing = {}, {}
    for name in experiment_names(report=True):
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


# -- curve helpers ------------------------------------------------------------------------

def _curves(records) -> dict:
    """``{(task, method): mean curve}``."""
    return {(t, m): mean_curve(recs) for (t, m), recs in group(records, ("task", "method")).items()}


def _key(curve, threshold):
    """Sort key of "fits quicker": steps to threshold (inf if never), then the final score."""
    s = steps_to_threshold(curve, threshold)
    return (math.inf if s is None else s, float(curve["mean"][-1]))


def _fmt_steps(curve, threshold, unit="") -> str:
    s = steps_to_threshold(curve, threshold)
    return f"{s:,}{unit}" if s is not None else f"not reached in {int(round(curve['x'][-1])):,}{unit} " \
        f"(final {curve['mean'][-1]:.3f})"


def _at(curve, x):
    """The mean score at grid point ``x`` (the point whose x is nearest)."""
    i = int(np.argmin(np.abs(curve["x"] - x)))
    return float(curve["mean"][i])


def _tasks(curves, methods) -> list:
    tasks = sorted({t for t, _ in curves})
    return [t for t in tasks if all((t, m) in curves for m in methods)]


def _quicker_checks(curves, others, unit_other) -> list:
    """Claims 1, 3 and 4: ours against each of ``others`` by steps to threshold (one check each)."""
    thr = thresholds()
    out = []
    for task in _tasks(curves, ("ours", *others)):
        ours = curves[task, "ours"]
        for m in others:
            other = curves[task, m]
            out.append(Check(task, _key(ours, thr[task]) < _key(other, thr[task]), part=f"vs {m.upper()}",
                             evidence=f"ours {_fmt_steps(ours, thr[task], unit_other.get('ours', ''))}; "
                                      f"{m.upper()} {_fmt_steps(other, thr[task], unit_other.get(m, ''))}"))
    return out


def _claim2_checks(curves) -> list:
    thr = thresholds()
    out = []
    for task in _tasks(curves, ("ours", "ppo", "bc")):
        ours, ppo, bc = curves[task, "ours"], curves[task, "ppo"], curves[task, "bc"]
        reached = steps_to_threshold(ppo, thr[task])
        out.append(Check(task, reached is None or reached > 50_000, part="a", evidence=(
            f"PPO reaches the threshold at {reached:,} steps" if reached is not None else
            f"PPO does not reach it within {int(round(ppo['x'][-1])):,} steps (final {ppo['mean'][-1]:.3f})")))
        within = bc["x"] <= 10_000
        bc_best = float(bc["mean"][within].min()) if within.any() else math.inf
        ours10 = _at(ours, 10_000)
        out.append(Check(task, bc_best > ours10, part="b", evidence=(
            f"BC's best within 10k demonstration steps {bc_best:.3f}; ours at 10k {ours10:.3f}")))
    return out


def _rebounds(curve, last_x=100_000) -> tuple[bool, float, float]:
    early = curve["x"] <= last_x
    best = float(curve["mean"][early].min())
    last = float(curve["mean"][-1])
    return last > 1.1 * best, best, last


def _first_difference(curves, task, methods) -> int:
    """Index of the first budget at which the mean curves of ``methods`` are not all equal."""
    means = np.array([curves[task, m]["mean"] for m in methods])
    differ = np.flatnonzero(np.ptp(means, axis=0) > 1e-12)
    return int(differ[0]) if differ.size else 0


def _speed_key(curve, curves, task, methods):
    """Steps to threshold, then the score at the first budget where the curves of ``methods`` differ."""
    i = _first_difference(curves, task, methods)
    s = steps_to_threshold(curve, thresholds()[task])
    return (math.inf if s is None else s, float(curve["mean"][i]))


def _claim5_checks(curves) -> list:
    methods = ("ours-sigma0.01", "ours-sigma0.1", "ours-sigma0.5")
    thr = thresholds()
    out = []
    for task in _tasks(curves, methods):
        lo, _, hi = (curves[task, m] for m in methods)
        speed = {m: _speed_key(curves[task, m], curves, task, methods) for m in methods}
        fastest = min(speed, key=speed.get)
        words = ", ".join(f"{m.removeprefix('ours-sigma')}: {_fmt_steps(curves[task, m], thr[task])}"
                          for m in methods)
        if len({k[0] for k in speed.values()}) < len(methods):  # a tie in steps: say how it is broken
            i = _first_difference(curves, task, methods)
            words += f"; at {int(round(lo['x'][i])):,} steps, the first budget where they differ, " + ", ".join(
                f"{m.removeprefix('ours-sigma')}: {curves[task, m]['mean'][i]:.3f}" for m in methods)
        out.append(Check(task, fastest == "ours-sigma0.5", part="a", evidence=f"steps to threshold {words}"))
        reb, best, last = _rebounds(hi)
        out.append(Check(task, reb, part="b", evidence=(
            f"0.5: best up to 100k {best:.3f}, at {int(hi['x'][-1]):,} {last:.3f}")))
        out.append(Check(task, speed["ours-sigma0.01"] > speed["ours-sigma0.5"], part="c",
                         evidence=f"steps to threshold {words}"))
        reb, best, last = _rebounds(lo)
        out.append(Check(task, not reb, part="d", evidence=(
            f"0.01: best up to 100k {best:.3f}, at {int(lo['x'][-1]):,} {last:.3f}")))
        avg = {m: float(np.mean(curves[task, m]["mean"])) for m in methods}
        out.append(Check(task, min(avg, key=avg.get) == "ours-sigma0.1", part="e", evidence=(
            "mean over the grid: " + ", ".join(f"{m.removeprefix('ours-sigma')}: {v:.3f}"
                                                for m, v in avg.items()))))
    return out


def verdicts(results_dir) -> list[Verdict]:
    """The verdict of every claim of :data:`CLAIMS` from the full-profile results in ``results_dir``."""
    records, missing = load_full_results(Path(results_dir))
    out = []
    for n, (exp, text) in CLAIMS.items():
        curves = _curves(records[exp])
        units = {m: f" {u}" for m, u in get_experiment(exp).units.items()}
        if n in (1, 3, 4):
            checks = _quicker_checks(curves, ("ppo", "bc"), units)
        elif n == 2:
            checks = _claim2_checks(curves)
        else:
            checks = _claim5_checks(curves)
        gone = sorted({t for t, *_ in missing[exp]})
        out.append(Verdict(n, exp, text, RULES[n], checks, gone))
    return out


# -- Markdown -----------------------------------------------------------------------------

def verdict_markdown(results_dir, verdicts_: list | None = None) -> str:
    """The reproduction table: one row per claim, with its verdict and the checks' numbers.

    ``verdicts_``: :func:`verdicts` of ``results_dir`` if already computed (else computed here).
    """
    rows = []
    for v in verdicts_ or verdicts(results_dir):
        passed = sum(c.passed for c in v.checks)
        detail = f"{passed} of {len(v.checks)} checks pass" if v.checks else "no complete results"
        if v.missing:
            detail += f"; not yet measured on {', '.join(v.missing)}"
        rows.append([f"({v.number}) {v.claim}", v.experiment, detail, f"**{v.verdict}**"])
    return markdown_table(["claim of the paper", "experiment", "measured", "verdict"], rows)


def checks_markdown(results_dir, number: int, verdicts_: list | None = None) -> str:
    """The checks of claim ``number``, one row each, with their numbers (``verdicts_`` as above)."""
    v = next(v for v in verdicts_ or verdicts(results_dir) if v.number == number)
    if not v.checks:
        return "*No complete full-profile results for this claim yet.*"
    rows = [[c.task, c.part, "yes" if c.passed else "no", c.evidence] for c in v.checks]
    header = ["task", "part", "passes", "numbers"]
    return markdown_table(header, rows)


def steps_data(results_dir) -> list[dict]:
    """Steps to the threshold of every planned (experiment, task, method) of the full profile.

    One dict per row: ``experiment``, ``task``, ``method``, ``steps`` (the
    first budget at which the mean score over seeds is at or below the task's
    threshold, ``None`` if never), ``budget`` (the largest budget),
    ``final`` (the mean score there), ``unit`` (the experiment's, :meth:`Experiment.unit`) and
    ``runs`` / ``planned`` (results present of those planned; ``steps``,
    ``budget`` and ``final`` are ``None`` unless all are present).
    """
    records, missing = load_full_results(Path(results_dir))
    thr = thresholds()
    out = []
    for exp in experiment_names(report=True):
        curves = _curves(records[exp])
        absent = {(t, m): (p, n) for t, m, p, n in missing[exp]}
        for task in get_experiment(exp).task_names():
            for m in get_experiment(exp).methods:
                row = {"experiment": exp, "task": task, "method": m,
                       "unit": get_experiment(exp).unit(m),
                       "steps": None, "budget": None, "final": None}
                if (task, m) in curves:
                    c = curves[task, m]
                    row.update(steps=steps_to_threshold(c, thr[task]), budget=int(round(c["x"][-1])),
                               final=float(c["mean"][-1]), runs=c["n"], planned=c["n"])
                else:
                    row.update(runs=absent[task, m][0], planned=absent[task, m][1])
                out.append(row)
    return out


def steps_markdown(results_dir, experiment: str, data: list | None = None) -> str:
    """Steps to the success threshold of every (task, method) of ``experiment``: one row per task.

    Each cell is the first budget at which the mean score over seeds is at
    or below the task's threshold, in the units of the experiment's record; "not
    reached" gives the largest budget and the final mean score instead.
    """
    exp = get_experiment(experiment)
    rows_by = {(r["task"], r["method"]): r for r in (data or steps_data(results_dir))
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
                cells.append(f"not reached in {r['budget']:,} (final {r['final']:.3f})")
            else:
                cells.append(f"{r['steps']:,}")
        rows.append(cells)
    header = ["task", *(f"{m} ({exp.unit(m)})" for m in methods)]
    return markdown_table(header, rows)


# -- the summary file ---------------------------------------------------------------------

SUMMARY_FILE = "summary.json"
"""Name of the summary written next to the experiments' folders (``results/summary.json``)."""


def summary(results_dir, verdicts_: list | None = None, steps: list | None = None) -> dict:
    """Steps to threshold and verdicts of the full results in ``results_dir``, as a JSON-ready dict.

    It depends on the results files only (no time stamp), so writing it twice
    from the same results gives the same file.
    """
    return {
        "format": "goalmap.experiments.summary", "version": 1, "profile": "full",
        "thresholds": thresholds(),
        "steps_to_threshold": steps if steps is not None else steps_data(results_dir),
        "verdicts": [{"claim": v.number, "experiment": v.experiment, "text": v.claim, "rule": v.rule,
                      "verdict": v.verdict, "missing_tasks": v.missing,
                      "checks": [{"task": c.task, "part": c.part, "passed": bool(c.passed),
                                  "evidence": c.evidence} for c in v.checks]}
                     for v in (verdicts_ or verdicts(results_dir))],
    }


def write_summary(results_dir, verdicts_: list | None = None, steps: list | None = None) -> Path:
    """Write :func:`summary` to ``results_dir/summary.json`` (atomically); return its path."""
    from goalmap.io import write_json_atomic

    path = Path(results_dir) / SUMMARY_FILE
    write_json_atomic(path, summary(results_dir, verdicts_, steps))
    return path
