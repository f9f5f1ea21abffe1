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

from dataclasses import dataclass, field

from goalmap.experiments.judging import LABEL_RULE, SUCCESS_RATE, counts, verdict_of
from goalmap.experiments.registry import get_experiment
from goalmap.report import checks as _checks
from goalmap.report.checks import PAPER_TASKS, SIMILAR_MARGIN, Check, mean_curves

#: The paper's claims, by number: (experiment, words). Claims 6 to 8 are sentences of the paper that the
#: first five left unchecked.
CLAIMS = {
    1: ("data-efficiency", "ours fits the task quicker than RL and BC"),
    2: ("data-efficiency", "RL needs more than 50k steps to do better; BC never gets that low within 10k"),
    3: ("instruction-swap", "ours adapts to a new instruction set with less data"),
    4: ("action-swap", "with a new action space, ours re-explores only and its error drops fast"),
    5: ("noise-ablation", "sigma = 0.5 falls fastest then rebounds after about 100k; 0.01 is slower "
                          "without a rebound; 0.1 is the most robust"),
    6: ("data-efficiency", "on MassPoint, ours bounces a little after 50k steps"),
    7: ("data-efficiency", "on MassPoint, ours performs best beyond 10k steps"),
    8: ("instruction-swap", "on a new instruction set, BC does about as well as RL"),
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
    6: "Otherwise, we found that our method bouncing a little bit after fifty thousand timesteps in Mass-Point "
       "task. (4.2, Fig. 2)",
    7: "In the Mass-Point task, our approach even performs the best as over tenth thousand timesteps [...] "
       "(4.2, Fig. 2)",
    8: "On the other hand, the BC turns out to have similar result as RL. (4.3, Fig. 3)",
}

_DOING = (f"doing the task means a mean score at or below the task's threshold with at least "
          f"{SUCCESS_RATE:.0%} of the instructions followed")
_QUICKER = ("ours surely does the task (the score interval's upper edge below the threshold, the success "
            "interval's lower edge above the rate) at every budget from an earlier one than the first from which "
            "the baseline could (the other edges); the other way round it fails; otherwise, including when "
            "neither reaches it, it is inconclusive")

#: How each claim is checked, per task (ours). Every comparison goes through the seeds' 95% intervals
#: (:mod:`goalmap.experiments.judging`): it passes or fails only when they separate, else it is inconclusive.
#: Every check compares quantities in one unit.
RULES = {
    1: f"one check against each baseline, each on one axis: ours reaches the threshold quicker than PPO "
       f"(both on environment steps: E1), and than BC (both on demonstration steps: ours from D1, with a fixed "
       f"100k-step exploration, BC from E1). Reaching means doing the task at every budget from then on "
       f"({_DOING}); quicker means {_QUICKER}",
    2: "on the Reacher tasks (the paper's sentence; the MassPoint tasks are extensions): (a1) PPO does not do "
       "better than ours up to 50k environment steps: it fails if PPO is surely below ours at any budget up to "
       "50k, and passes if ours is surely below PPO at 50k; (a2) PPO does perform better after 50k: per seed, "
       "its score at its last budget is below its score at 50k (passes), or not below it at all (fails: the "
       "interval of the change at or above 0; a PPO that never learns fails); (b) BC never "
       "gets as low as ours within 10k demonstration steps: at every BC budget up to 10k demonstration steps, "
       "ours with the same demonstrations (D1) is below BC on per-seed differences (passes), or BC is below "
       "ours at one of them (fails)",
    3: f"ours reaches the threshold quicker than BC, by claim 1's rule, both on the steps of the new "
       f"demonstrations; and, on environment steps, ours uses none at all (its buffer is reused): ours with all "
       f"its new demonstrations, placed at 0 further environment steps, against PPO by claim 1's rule "
       f"(ours passes when it surely does the task and PPO could not at its first budget)",
    4: "ours reaches the threshold quicker than PPO in the new action space, by claim 1's rule, both on "
       "environment steps; and ours adapts with no new demonstration at all: ours after re-exploring, placed "
       "at 0 new demonstration steps, against BC on its new demonstration steps, by claim 1's rule",
    5: "all on GEP environment steps: (a) 0.5 falls fastest: up to 100k (before the claimed rebound), it reaches "
       "the threshold quicker than both 0.01 and 0.1 (claim 1's rule; fails if either is quicker); (b) 0.5 "
       "rebounds: per seed, its score at the last budget exceeds its best budget up to 100k by more than 10%, "
       "the interval of that excess above 0; (c) 0.01 is slower: up to 100k, 0.5 reaches the threshold quicker "
       "than 0.01; (d) 0.01 does not rebound: (b)'s excess for 0.01 lies below 0; (e) 0.1 is the most robust: "
       "per seed (the noise levels share their seeds), its mean score over the whole grid is below that of "
       "each other noise, on paired differences",
    6: "on the MassPoint tasks, on environment steps (E1): per seed, ours' score at its last budget exceeds "
       "its best budget up to 50k (claim 5's rebound with no margin), the interval of that excess above 0 "
       "(passes) or below it (fails)",
    7: "on the MassPoint tasks: at every budget of at least 10k environment steps, ours is surely below PPO "
       "(passes; fails if PPO is surely below ours at one of them); and at every BC budget of at least 10k "
       "demonstration steps, ours with the same demonstrations (D1) below BC on per-seed differences "
       "(no check where BC has no such budget)",
    8: f"on each task, BC's and PPO's final mean scores (each at its largest adaptation budget; a score has "
       f"one unit whatever the budget's) differ by less than {SIMILAR_MARGIN:g} times the task's threshold: "
       f"the interval of the difference (unpaired bootstrap) inside that margin passes, wholly outside it fails",
}

#: How a claim's label follows from its checks (:func:`goalmap.experiments.judging.verdict_of`).
LABELS_RULE = LABEL_RULE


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
        """The claim's label (:data:`goalmap.experiments.judging.LABELS`) from its counted checks, by
        :data:`goalmap.experiments.judging.LABEL_RULE`."""
        return verdict_of(c.outcome for c in self.counted)

    @property
    def counts(self) -> tuple[int, int, int]:
        """``(passes, fails, inconclusive)`` over the counted checks: what the label is read from."""
        return counts(c.outcome for c in self.counted)

    def tally(self) -> str:
        """``"2 pass, 1 fail, 1 inconclusive"`` over the counted checks (every count, zeros included)."""
        p, f, i = self.counts
        return f"{p} pass, {f} fail, {i} inconclusive"


def _units(experiment: str) -> dict:
    exp = get_experiment(experiment)
    return {m: exp.unit(m) for m in exp.methods}


def judge(records: dict, missing: dict) -> list[Verdict]:
    """The verdict of every claim of :data:`CLAIMS` from full-profile ``records`` and ``missing`` by experiment.

    (:func:`goalmap.report.report.load_full_results` gives both.)
    """
    out = []
    for n, (exp, text) in CLAIMS.items():
        curves = _checks.mean_curves(records[exp])
        units = _units(exp)
        gone = {t for t, *_ in missing[exp]}
        if n in (1, 2, 7):  # ours on BC's axis comes from D1
            for (t, m), c in _checks.mean_curves(records["demo-efficiency"]).items():
                curves[t, f"demo-efficiency/{m}"] = c
            units["demo-efficiency/ours"] = get_experiment("demo-efficiency").unit("ours")
            gone |= {t for t, *_ in missing["demo-efficiency"]}
        found = {1: lambda: _checks.claim1_checks(curves, units), 2: lambda: _checks.claim2_checks(curves),
                  3: lambda: _checks.claim3_checks(curves, units), 4: lambda: _checks.claim4_checks(curves, units),
                  5: lambda: _checks.claim5_checks(curves), 6: lambda: _checks.claim6_checks(curves),
                  7: lambda: _checks.claim7_checks(curves), 8: lambda: _checks.claim8_checks(curves)}[n]()
        out.append(Verdict(n, exp, text, RULES[n], found, sorted(gone), SENTENCES[n]))
    return out


__all__ = ["CLAIMS", "LABELS_RULE", "PAPER_TASKS", "RULES", "SENTENCES", "SIMILAR_MARGIN", "Check", "Verdict",
           "judge", "mean_curves"]
