"""The paper's claims, the rules that check them, and their verdicts (ours).

Each claim of the paper (section 4; :data:`CLAIMS`, with the paper's own
sentences in :data:`SENTENCES`) is split into checks computed from the
curves over seeds: one per task (and per baseline or part of the claim),
each on a named axis, each **passing**, **failing** or **inconclusive** by
the seeds' 95% intervals (:mod:`goalmap.experiments.judging`). Checks on
tasks the paper does not apply a claim to (:data:`PAPER_TASKS`) are
extensions: shown, not counted. The rules are written out in :data:`RULES`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from goalmap.experiments.judging import (
    FAILS,
    INCONCLUSIVE,
    PASSES,
    interval,
    lower,
    quicker,
    reach_bounds,
    rebounds,
    separate,
    verdict_of,
)
from goalmap.experiments.registry import get_experiment
from goalmap.experiments.summary import group, mean_curve, steps_to_threshold, thresholds

#: The paper's claims, by number: (experiment, words).
CLAIMS = {
    1: ("data-efficiency", "ours fits the task quicker than RL and BC"),
    2: ("data-efficiency", "RL needs more than 50k steps to do better; BC never gets that low within 10k"),
    3: ("instruction-swap", "ours adapts to a new instruction set with less data"),
    4: ("action-swap", "with a new action space, ours re-explores only and its error drops fast"),
    5: ("noise-ablation", "sigma = 0.5 falls fastest then rebounds after about 100k; 0.01 is slower "
                          "without a rebound; 0.1 is the most robust"),
}

#: The paper's own sentence behind each claim (section 4), quoted.
SENTENCES = {
    1: "For both environments, we found that our method fits the task quicker than RL and BC approaches. "
       "(4.2, Fig. 2)",
    2: "The RL approach needs more than fifty thousand timesteps to perform better, with the BC approaches "
       "never drops that low in ten thousand timesteps. (4.2, Fig. 2, after the sentence on the Reacher task)",
    3: "In all of the tasks, our method yields superior data-efficiency to the baselines. (4.3, Fig. 3)",
    4: "Our method only explores the environment with new action space [...] our method still drops the loss "
       "fast to prove our data-efficiency ability with adaptability. (4.4, Fig. 4)",
    5: "Using noise = 0.5 [...] decreases the most fast, however, it bound back to a high distance after around "
       "100K. [...] noise = 0.01 [...] decrease much slower than previous choice does not re-bounce. [...] noise = "
       "0.1 is the most robust choice. (4.5)",
}

#: The tasks the paper applies each claim to; checks on the others are reported as extensions.
PAPER_TASKS = {1: None, 2: ("reacher-goal", "reacher-traj"), 3: None, 4: None, 5: None}

#: How each claim is checked, per task (ours). Every comparison goes through the seeds' 95% intervals
#: (:mod:`goalmap.experiments.judging`): it passes or fails only when they separate, else it is inconclusive.
RULES = {
    1: "one check against each baseline, each on one axis: ours reaches the success threshold quicker than PPO "
       "(both on environment steps: E1), and than BC (both on demonstration steps: ours from D1, with a fixed "
       "100k-step exploration, BC from E1). Reaching means the score stays at or below the threshold from "
       "that budget on; quicker means ours is surely below (the interval's upper edge) from an earlier budget "
       "than the first from which the baseline could be (its lower edge); if neither can reach it, the lower "
       "final score, by intervals",
    2: "on the Reacher tasks (the paper's sentence; the MassPoint tasks are extensions): (a) PPO does not match "
       "ours before 50k environment steps: it fails if PPO is surely below ours at any budget up to 50k, and "
       "passes if ours is surely below PPO at 50k; (b) BC never gets as low as ours within 10k demonstration "
       "steps: at every BC budget up to 10k demonstration steps, ours with the same demonstrations (D1) is surely "
       "below BC (passes), or BC is surely below ours at one of them (fails)",
    3: "ours reaches the threshold quicker than PPO and than BC, by claim 1's rule, on the adaptation data "
       "(ours and BC: steps of the new demonstrations; PPO: further environment steps, another unit)",
    4: "ours reaches the threshold quicker than PPO and than BC in the new action space, by claim 1's rule "
       "(ours and PPO: environment steps; BC: steps of its new demonstrations, another unit; ours needs none)",
    5: "all on GEP environment steps: (a) 0.5 falls fastest: up to 100k (before the claimed rebound), it reaches "
       "the threshold quicker than both 0.01 and 0.1 (claim 1's rule; fails if either is quicker); (b) 0.5 rebounds: per seed, its score at the last "
       "budget exceeds its best budget up to 100k by more than 10%, the interval of that excess above 0; "
       "(c) 0.01 is slower: up to 100k, 0.5 reaches the threshold quicker than 0.01; (d) 0.01 does not rebound: (b)'s "
       "excess for 0.01 lies below 0; (e) 0.1 is the most robust: its per-seed mean score over the whole grid "
       "is surely below that of each other noise",
}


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
    sentence: str = ""
    """The paper's sentence the claim reads (:data:`SENTENCES`)."""

    @property
    def counted(self) -> list:
        """The checks on the tasks the paper applies the claim to (extensions left out)."""
        return [c for c in self.checks if not c.extension]

    @property
    def verdict(self) -> str:
        """``holds``, ``partly``, ``does not hold``, ``inconclusive`` or ``not yet measured`` (:func:`verdict_of`)."""
        return verdict_of(c.outcome for c in self.counted)

    def tally(self) -> str:
        """``"2 pass, 1 fails, 1 inconclusive"`` over the counted checks."""
        words = {PASSES: "pass", FAILS: "fail", INCONCLUSIVE: "inconclusive"}
        n = {o: sum(c.outcome == o for c in self.counted) for o in words}
        return ", ".join(f"{n[o]} {words[o]}" for o in words if n[o])


# -- curve helpers ------------------------------------------------------------------------

def mean_curves(records) -> dict:
    """``{(task, method): mean curve}``."""
    return {(t, m): mean_curve(recs) for (t, m), recs in group(records, ("task", "method")).items()}


def _x(v) -> str:
    return f"{int(round(v)):,}"


def _ci(curve, i=-1) -> str:
    """``0.123 [0.100, 0.146], 80% success`` at point ``i``."""
    return f"{curve['mean'][i]:.3f} [{curve['low'][i]:.3f}, {curve['high'][i]:.3f}], " \
           f"{curve['success'][i]:.0%} success"


def _reach_words(name: str, curve: dict, threshold: float, unit: str) -> str:
    """How ``curve`` reaches ``threshold``, in words: the budgets from which it surely / could stay below."""
    soon, sure = reach_bounds(curve, threshold)
    stays = steps_to_threshold(curve, threshold)
    if math.isinf(soon):
        return f"{name} not reached by {_x(curve['x'][-1])} {unit} (final {_ci(curve)})"
    words = f"{name} stays below from {_x(stays)} {unit}" if stays is not None else f"{name} not below on average"
    sure_words = f"surely from {_x(sure)}" if not math.isinf(sure) else "never surely"
    return f"{words} ({sure_words}, possibly from {_x(soon)}; final {_ci(curve)})"


def _tasks(curves, methods) -> list:
    tasks = sorted({t for t, _ in curves})
    return [t for t in tasks if all((t, m) in curves for m in methods)]


def _quicker_checks(curves, pairs, units, number) -> list:
    """Claims 1, 3 and 4: ours against each baseline by :func:`judging.quicker`, one check each.

    ``pairs``: ``{part: (ours' key, baseline's key)}``, keys ``(method)`` into ``curves``.
    """
    thr = thresholds()
    out = []
    for part, (mine, other) in pairs.items():
        for task in _tasks(curves, (mine, other)):
            a, b = curves[task, mine], curves[task, other]
            ua, ub = units[mine], units[other]
            axis = ua if ua == ub else f"ours: {ua}; {other.split('/')[-1].upper()}: {ub}"
            out.append(Check(task, quicker(a, b, thr[task]), part=part, axis=axis,
                             extension=_extension(number, task),
                             evidence=f"{_reach_words('ours', a, thr[task], ua)}; "
                                      f"{_reach_words(other.split('/')[-1].upper(), b, thr[task], ub)}"))
    return out


def _extension(number: int, task: str) -> bool:
    scope = PAPER_TASKS[number]
    return scope is not None and task not in scope


def _claim2_checks(curves) -> list:
    out = []
    for task in _tasks(curves, ("ours", "ppo")):
        ours, ppo = curves[task, "ours"], curves[task, "ppo"]
        idx = [i for i, x in enumerate(ppo["x"]) if x <= 50_000]
        j = {i: int(np.argmin(np.abs(ours["x"] - ppo["x"][i]))) for i in idx}  # ours at PPO's budgets
        better = [i for i in idx if lower(ppo, ours, i, j[i]) == PASSES]
        if better:
            outcome = FAILS
        else:
            outcome = PASSES if lower(ours, ppo, j[idx[-1]], idx[-1]) == PASSES else INCONCLUSIVE
        at = better[0] if better else idx[-1]
        out.append(Check(task, outcome, part="a", axis="environment steps", extension=_extension(2, task),
                         evidence=f"at {_x(ppo['x'][at])} steps: PPO {_ci(ppo, at)}; ours {_ci(ours, j[at])}"
                                  + (" (PPO surely below)" if better else "")))
    for task in _tasks(curves, ("demo-efficiency/ours", "bc")):
        ours, bc = curves[task, "demo-efficiency/ours"], curves[task, "bc"]
        idx = [i for i, x in enumerate(bc["x"]) if x <= 10_000 and i < len(ours["x"])]
        lows = {i: lower(ours, bc, i) for i in idx}
        outcome = FAILS if FAILS in lows.values() else (PASSES if all(o == PASSES for o in lows.values())
                                                        else INCONCLUSIVE)
        at = next((i for i in idx if lows[i] != PASSES), idx[-1]) if idx else None
        words = (f"at {int(bc['demos'][at]) if 'demos' in bc else '?'} demonstrations per instruction "
                 f"({_x(bc['x'][at])} demonstration steps): BC {_ci(bc, at)}; ours {_ci(ours, at)}"
                 if at is not None else "no BC budget within 10k demonstration steps")
        out.append(Check(task, outcome, part="b", axis="demonstration steps", extension=_extension(2, task),
                         evidence=words))
    return out


def _claim5_checks(curves) -> list:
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
        grid = {m: interval(np.asarray(curves[task, m]["ys"]).mean(axis=1)) for m in methods}
        others = [separate(grid["ours-sigma0.1"], grid[m]) for m in methods if m != "ours-sigma0.1"]
        robust = FAILS if FAILS in others else (PASSES if all(o == PASSES for o in others) else INCONCLUSIVE)
        out.append(Check(task, robust, part="e", axis=axis, evidence="mean over the grid: " + ", ".join(
            f"{m.removeprefix('ours-sigma')}: {v[0]:.3f} [{v[1]:.3f}, {v[2]:.3f}]" for m, v in grid.items())))
    return out


def _upto(curve: dict, x_max: float) -> dict:
    """``curve`` cut to its budgets ``x <= x_max``."""
    keep = np.asarray(curve["x"]) <= x_max
    return {k: (v[keep] if k != "ys" else np.asarray(v)[:, keep]) if isinstance(v, np.ndarray) else v
            for k, v in curve.items()}


def _units(experiment: str) -> dict:
    exp = get_experiment(experiment)
    return {m: exp.unit(m) for m in exp.methods}


def judge(records: dict, missing: dict) -> list[Verdict]:
    """The verdict of every claim of :data:`CLAIMS` from full-profile ``records`` and ``missing`` by experiment.

    (:func:`goalmap.report.report.load_full_results` gives both.)
    """
    out = []
    for n, (exp, text) in CLAIMS.items():
        curves = mean_curves(records[exp])
        units = _units(exp)
        gone = {t for t, *_ in missing[exp]}
        if n in (1, 2):  # ours on BC's axis comes from D1
            for (t, m), c in mean_curves(records["demo-efficiency"]).items():
                curves[t, f"demo-efficiency/{m}"] = c
            units["demo-efficiency/ours"] = get_experiment("demo-efficiency").unit("ours")
            gone |= {t for t, *_ in missing["demo-efficiency"]}
        if n in (1, 3, 4):
            pairs = {"vs PPO": ("ours", "ppo"),
                     "vs BC": ("demo-efficiency/ours" if n == 1 else "ours", "bc")}
            checks = _quicker_checks(curves, pairs, units, n)
        elif n == 2:
            checks = _claim2_checks(curves)
        else:
            checks = _claim5_checks(curves)
        out.append(Verdict(n, exp, text, RULES[n], checks, sorted(gone), SENTENCES[n]))
    return out


__all__ = ["CLAIMS", "PAPER_TASKS", "RULES", "SENTENCES", "Check", "Verdict", "judge"]
