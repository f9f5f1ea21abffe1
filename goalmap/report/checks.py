"""The checks of the paper's claims (:mod:`goalmap.report.claims`), each computed from curves over seeds (ours).

One function per claim, ``claimN_checks(curves, ...)``, returns its
:class:`Check` objects, one per task and part; every comparison is one of
:mod:`goalmap.experiments.judging`'s rules, on one unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from goalmap.experiments.judging import (
    FAILS,
    INCONCLUSIVE,
    PASSES,
    difference_interval,
    interval,
    lower,
    paired_ys,
    quicker,
    reach_bounds,
    rebounds,
    similar,
)
from goalmap.experiments.summary import curve_of, group, mean_curve, steps_to_threshold, thresholds

_MASSPOINT = ("masspoint-goal", "masspoint-traj")
#: The tasks the paper applies each claim to; checks on the others are reported as extensions.
PAPER_TASKS = {1: None, 2: ("reacher-goal", "reacher-traj"), 3: None, 4: None, 5: None, 6: _MASSPOINT,
               7: _MASSPOINT, 8: None}

#: Claim 8's margin: BC and PPO do "about as well" when their final mean scores differ by less than this
#: share of the task's success threshold.
SIMILAR_MARGIN = 0.5


@dataclass
class Check:
    """One computed check of a claim."""

    task: str
    """The task the check is about."""
    outcome: str
    """``passes``, ``fails`` or ``inconclusive`` (:mod:`goalmap.experiments.judging`)."""
    evidence: str
    """The numbers behind it, in words."""
    part: str = ""
    """Which part of the claim: ``vs PPO``, ``vs BC`` (claims 1, 3, 4) or a letter (claims 2, 5)."""
    axis: str = ""
    """The x axis (or axes) the check compares on."""
    extension: bool = False
    """A task the paper does not apply the claim to: shown, not counted in the verdict."""

    @property
    def passed(self) -> bool:
        """Whether the check passes (an inconclusive check does not)."""
        return self.outcome == PASSES


# -- curve helpers ------------------------------------------------------------------------

def mean_curves(records) -> dict:
    """``{(task, method): mean curve}``."""
    return {(t, m): mean_curve(recs) for (t, m), recs in group(records, ("task", "method")).items()}


def _x(v) -> str:
    return f"{int(round(v)):,}"


def _ci(curve, i=-1) -> str:
    """``0.123 [0.100, 0.146], 80% success`` at point ``i``."""
    rate = curve["success"][i] if "success" in curve else np.nan
    words = f"{curve['mean'][i]:.3f} [{curve['low'][i]:.3f}, {curve['high'][i]:.3f}]"
    return words + ("" if not np.isfinite(rate) else f", {rate:.0%} success")


def _reach_words(name: str, curve: dict, threshold: float, unit: str) -> str:
    """How ``curve`` reaches ``threshold``, in words: the budgets from which it surely / could do the task,
    with the success rate wherever a reach is named."""
    soon, sure = reach_bounds(curve, threshold)
    stays = steps_to_threshold(curve, threshold)
    if math.isinf(soon):
        return f"{name} does not do the task by {_x(curve['x'][-1])} {unit} (final {_ci(curve)})"
    at = int(np.argmin(np.abs(np.asarray(curve["x"]) - stays))) if stays is not None else None
    words = (f"{name} does the task on average from {_x(stays)} {unit} ({_ci(curve, at)})" if at is not None
             else f"{name} does not do the task on average")
    sure_words = f"surely from {_x(sure)}" if not math.isinf(sure) else "never surely"
    return f"{words}; {sure_words}, possibly from {_x(soon)}; final {_ci(curve)}"


def _tasks(curves, methods) -> list:
    tasks = sorted({t for t, _ in curves})
    return [t for t in tasks if all((t, m) in curves for m in methods)]


def _extension(number: int, task: str) -> bool:
    """Whether ``task`` is outside the tasks the paper applies claim ``number`` to."""
    scope = PAPER_TASKS[number]
    return scope is not None and task not in scope


def _free(curve: dict, x_other) -> dict:
    """``curve``'s last point (per seed) at no cost on another axis: a curve at ``[0, *x_other]`` holding it."""
    x = np.concatenate([[0.0], np.asarray(x_other, dtype=np.float64)])
    last = lambda v: np.repeat(np.asarray(v)[:, -1:], len(x), axis=1)  # noqa: E731
    return curve_of(x, last(curve["ys"]), last(curve["success_ys"]), seeds=curve["seeds"])


def _quicker_check(number, task, part, a, b, threshold, unit, name_b, note="") -> "Check":
    return Check(task, quicker(a, b, threshold), part=part, axis=unit, extension=_extension(number, task),
                 evidence=f"{note}{_reach_words('ours', a, threshold, unit)}; "
                          f"{_reach_words(name_b, b, threshold, unit)}")


def claim1_checks(curves, units) -> list:
    thr, out = thresholds(), []
    for task in _tasks(curves, ("ours", "ppo")):
        out.append(_quicker_check(1, task, "vs PPO", curves[task, "ours"], curves[task, "ppo"], thr[task],
                                  units["ppo"], "PPO"))
    for task in _tasks(curves, ("demo-efficiency/ours", "bc")):
        out.append(_quicker_check(1, task, "vs BC", curves[task, "demo-efficiency/ours"], curves[task, "bc"],
                                  thr[task], units["bc"], "BC"))
    return out


def claim3_checks(curves, units) -> list:
    thr, out = thresholds(), []
    for task in _tasks(curves, ("ours", "ppo")):
        ours, ppo = curves[task, "ours"], curves[task, "ppo"]
        note = (f"ours uses no further environment steps (it reuses its buffer; its {_x(ours['x'][-1])} "
                f"{units['ours']} are not on this axis), shown at 0: ")
        out.append(_quicker_check(3, task, "vs PPO", _free(ours, ppo["x"]), ppo, thr[task], units["ppo"], "PPO",
                                  note))
    for task in _tasks(curves, ("ours", "bc")):
        out.append(_quicker_check(3, task, "vs BC", curves[task, "ours"], curves[task, "bc"], thr[task],
                                  units["bc"], "BC"))
    return out


def claim4_checks(curves, units) -> list:
    thr, out = thresholds(), []
    for task in _tasks(curves, ("ours", "ppo")):
        out.append(_quicker_check(4, task, "vs PPO", curves[task, "ours"], curves[task, "ppo"], thr[task],
                                  units["ppo"], "PPO"))
    for task in _tasks(curves, ("ours", "bc")):
        ours, bc = curves[task, "ours"], curves[task, "bc"]
        note = (f"ours needs no new demonstration (it re-explores: {_x(ours['x'][-1])} {units['ours']}), "
                f"shown at 0: ")
        out.append(_quicker_check(4, task, "vs BC", _free(ours, bc["x"]), bc, thr[task], units["bc"], "BC", note))
    return out


def _nearest(x_from, x_to) -> dict:
    """For each index of ``x_from``, the index of the nearest point of ``x_to``."""
    x_to = np.asarray(x_to)
    return {i: int(np.argmin(np.abs(x_to - v))) for i, v in enumerate(x_from)}


def claim2_checks(curves) -> list:
    out = []
    for task in _tasks(curves, ("ours", "ppo")):
        ours, ppo = curves[task, "ours"], curves[task, "ppo"]
        idx = [i for i, x in enumerate(ppo["x"]) if x <= 50_000]
        j = _nearest(ppo["x"], ours["x"])  # ours at PPO's budgets
        better = [i for i in idx if lower(ppo, ours, i, j[i]) == PASSES]
        if better:
            outcome = FAILS
        else:
            outcome = PASSES if lower(ours, ppo, j[idx[-1]], idx[-1]) == PASSES else INCONCLUSIVE
        at = better[0] if better else idx[-1]
        out.append(Check(task, outcome, part="a1", axis="environment steps", extension=_extension(2, task),
                         evidence=f"at {_x(ppo['x'][at])} steps: PPO {_ci(ppo, at)}; ours {_ci(ours, j[at])}"
                                  + (" (PPO surely below)" if better else "")))
        later = [i for i, x in enumerate(ppo["x"]) if x > 50_000]
        if later:
            gain = interval(np.asarray(ppo["ys"])[:, -1] - np.asarray(ppo["ys"])[:, idx[-1]])
            outcome = PASSES if gain[2] < 0 else (FAILS if gain[1] >= 0 else INCONCLUSIVE)  # flat: no gain
            words = (f"PPO at {_x(ppo['x'][idx[-1]])} steps {_ci(ppo, idx[-1])}, at {_x(ppo['x'][-1])} "
                     f"{_ci(ppo)}; per-seed change {gain[0]:+.3f} [{gain[1]:+.3f}, {gain[2]:+.3f}]")
        else:
            outcome, words = INCONCLUSIVE, "no PPO budget beyond 50k environment steps"
        out.append(Check(task, outcome, part="a2", axis="environment steps", extension=_extension(2, task),
                         evidence=words))
    for task in _tasks(curves, ("demo-efficiency/ours", "bc")):
        ours, bc = curves[task, "demo-efficiency/ours"], curves[task, "bc"]
        idx = [i for i, x in enumerate(bc["x"]) if x <= 10_000 and i < len(ours["x"])]
        lows = {i: lower(ours, bc, i, paired=True) for i in idx}
        outcome = FAILS if FAILS in lows.values() else (PASSES if idx and all(o == PASSES for o in lows.values())
                                                        else INCONCLUSIVE)
        at = next((i for i in idx if lows[i] != PASSES), idx[-1]) if idx else None
        words = (f"at {int(bc['demos'][at]) if 'demos' in bc else '?'} demonstrations per instruction "
                 f"({_x(bc['x'][at])} demonstration steps): BC {_ci(bc, at)}; ours {_ci(ours, at)}; per seed "
                 f"{_diff_words(interval(paired_ys(ours, bc, at, at)))}"
                 if at is not None else "no BC budget within 10k demonstration steps")
        out.append(Check(task, outcome, part="b", axis="demonstration steps", extension=_extension(2, task),
                         evidence=words))
    return out


def _diff_words(d) -> str:
    return f"ours - BC {d[0]:+.3f} [{d[1]:+.3f}, {d[2]:+.3f}]"


def claim5_checks(curves) -> list:
    methods = ("ours-sigma0.01", "ours-sigma0.1", "ours-sigma0.5")
    thr = thresholds()
    out = []
    axis = "GEP environment steps"
    for task in _tasks(curves, methods):
        lo, mid, hi = (curves[task, m] for m in methods)
        early = {m: _upto(curves[task, m], 100_000) for m in methods}  # the fall, before the claimed rebound
        reach = "up to 100k: " + "; ".join(
            _reach_words(m.removeprefix("ours-sigma"), early[m], thr[task], "steps") for m in methods)
        vs = [quicker(early[methods[2]], early[m], thr[task]) for m in methods[:2]]
        fastest = FAILS if FAILS in vs else (PASSES if vs == [PASSES, PASSES] else INCONCLUSIVE)
        out.append(Check(task, fastest, part="a", axis=axis, evidence=reach))
        outcome, best, last, bx = rebounds(hi)
        out.append(Check(task, outcome, part="b", axis=axis, evidence=(
            f"0.5: best up to 100k {best:.3f} (at {_x(bx)}), at {_x(hi['x'][-1])} {last:.3f}")))
        out.append(Check(task, vs[0], part="c", axis=axis, evidence=reach))
        outcome, best, last, bx = rebounds(lo)
        flipped = {PASSES: FAILS, FAILS: PASSES, INCONCLUSIVE: INCONCLUSIVE}[outcome]
        out.append(Check(task, flipped, part="d", axis=axis, evidence=(
            f"0.01: best up to 100k {best:.3f} (at {_x(bx)}), at {_x(lo['x'][-1])} {last:.3f}")))
        grid = {m: _grid_means(curves[task, m]) for m in methods}
        diffs = {m: interval(grid["ours-sigma0.1"] - grid[m]) for m in methods if m != "ours-sigma0.1"}
        others = [PASSES if d[2] < 0 else (FAILS if d[1] > 0 else INCONCLUSIVE) for d in diffs.values()]
        robust = FAILS if FAILS in others else (PASSES if all(o == PASSES for o in others) else INCONCLUSIVE)
        out.append(Check(task, robust, part="e", axis=axis, evidence="mean over the grid: " + ", ".join(
            f"{m.removeprefix('ours-sigma')}: {v.mean():.3f}" for m, v in grid.items()) + "; per seed, 0.1 minus "
            + ", ".join(f"{m.removeprefix('ours-sigma')}: {d[0]:+.3f} [{d[1]:+.3f}, {d[2]:+.3f}]"
                        for m, d in diffs.items())))
    return out


def _grid_means(curve: dict) -> np.ndarray:
    """Per seed, in the order of the seeds' numbers: the mean score over the whole grid."""
    order = np.argsort(np.asarray(curve["seeds"]))
    return np.asarray(curve["ys"]).mean(axis=1)[order]


def claim6_checks(curves) -> list:
    out = []
    for task in _tasks(curves, ("ours",)):
        ours = curves[task, "ours"]
        outcome, best, last, bx = rebounds(ours, until=50_000, margin=0.0)
        out.append(Check(task, outcome, part="rebound", axis="environment steps", extension=_extension(6, task),
                         evidence=f"ours: best up to 50k {best:.3f} (at {_x(bx)}), at {_x(ours['x'][-1])} "
                                  f"{last:.3f}"))
    return out


def claim7_checks(curves) -> list:
    out = []
    for task in _tasks(curves, ("ours", "ppo")):
        ours, ppo = curves[task, "ours"], curves[task, "ppo"]
        j = _nearest(ppo["x"], ours["x"])
        idx = [i for i, x in enumerate(ppo["x"]) if x >= 10_000]
        res = {i: lower(ours, ppo, j[i], i) for i in idx}
        outcome = FAILS if FAILS in res.values() else (PASSES if idx and all(o == PASSES for o in res.values())
                                                        else INCONCLUSIVE)
        at = next((i for i in idx if res[i] != PASSES), idx[-1] if idx else None)
        words = (f"at {_x(ppo['x'][at])} steps: ours {_ci(ours, j[at])}; PPO {_ci(ppo, at)}" if at is not None
                 else "no PPO budget of 10k steps or more")
        out.append(Check(task, outcome, part="vs PPO", axis="environment steps", extension=_extension(7, task),
                         evidence=words))
    for task in _tasks(curves, ("demo-efficiency/ours", "bc")):
        ours, bc = curves[task, "demo-efficiency/ours"], curves[task, "bc"]
        idx = [i for i, x in enumerate(bc["x"]) if x >= 10_000 and i < len(ours["x"])]
        if not idx:
            continue
        res = {i: lower(ours, bc, i, paired=True) for i in idx}
        outcome = FAILS if FAILS in res.values() else (PASSES if all(o == PASSES for o in res.values())
                                                        else INCONCLUSIVE)
        at = next((i for i in idx if res[i] != PASSES), idx[-1])
        out.append(Check(task, outcome, part="vs BC", axis="demonstration steps", extension=_extension(7, task),
                         evidence=f"at {_x(bc['x'][at])} demonstration steps: BC {_ci(bc, at)}; ours "
                                  f"{_ci(ours, at)}; per seed {_diff_words(interval(paired_ys(ours, bc, at, at)))}"))
    return out


def claim8_checks(curves) -> list:
    thr, out = thresholds(), []
    for task in _tasks(curves, ("bc", "ppo")):
        bc, ppo = curves[task, "bc"], curves[task, "ppo"]
        d = difference_interval(np.asarray(bc["ys"])[:, -1], np.asarray(ppo["ys"])[:, -1])
        margin = SIMILAR_MARGIN * thr[task]
        out.append(Check(task, similar(d, margin), part="BC ~ PPO", axis="final score", extension=_extension(8, task),
                         evidence=f"BC {_ci(bc)}; PPO {_ci(ppo)}; BC - PPO {d[0]:+.3f} [{d[1]:+.3f}, {d[2]:+.3f}], "
                                  f"margin ±{margin:.3f}"))
    return out


def _upto(curve: dict, x_max: float) -> dict:
    """``curve`` cut to its budgets ``x <= x_max``."""
    keep = np.asarray(curve["x"]) <= x_max
    return {k: (v[keep] if v.ndim == 1 else v[:, keep]) if isinstance(v, np.ndarray) else v
            for k, v in curve.items()}


__all__ = ["PAPER_TASKS", "SIMILAR_MARGIN", "Check", "mean_curves", "claim1_checks", "claim2_checks", "claim3_checks", "claim4_checks", "claim5_checks", "claim6_checks", "claim7_checks", "claim8_checks"]
