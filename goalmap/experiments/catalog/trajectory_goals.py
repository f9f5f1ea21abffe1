"""Experiment T1 (ours, beyond the paper): which goal space maps trajectory instructions to policies best?

On the trajectory tasks the follower's buffer usually holds a successful
policy for every instruction (the oracle, :func:`goalmap.method.analysis.buffer_scores`,
finds it) while the follower picks a worse one: the loss is in the mapping
from instructions to goals. This experiment runs Experiment 1's grid (to
200k steps) on both trajectory tasks for each variant of that mapping, and
records the oracle at every budget:

- ``ours``: the task's goal ``(o_mid, o_T)``, CEM then the nearest goal (the default so far);
- ``ours-latent``: ``Dist_phi`` on the encoder's latent ``h`` (the paper's reading), by enumeration;
- ``ours-latent-cem``: the same, searched by CEM in the latent box, GSP by the nearest latent;
- ``ours-points``: 8 points of the trajectory equally spaced in time (a control), by enumeration;
- ``ours-latent-focus``: ``ours-latent`` on a buffer whose GEP drew 20% of its goals at the
  demonstrations' goals (concurrent training, paper section 3.1);
- ``ours-latent-shapefocus`` (added after the first runs, judged by the same rule): ``ours-latent``
  on a buffer whose GEP perturbed, for half of its candidates, the stored controller whose trajectory
  is most like a demonstration (8 points equally spaced in time; ``GEPConfig.focus_points``);
- ``ours-latent-finefocus`` (added after the default was picked, judged by the same rule): the same
  with a finer local search, ``sigma = 0.03`` for the focused candidates (``GEPConfig.focus_noise``;
  the others keep 0.1).

The rule that picks the new default, written before the runs: the lowest
mean score over both trajectory tasks at 100k steps, averaged over the
seeds; a variant whose score at 200k is worse than at 100k by more than the
seeds' 95% interval is out; ties (within 0.005) go to the cheaper variant
(enumeration before CEM, no focus before focus). :func:`pick_default`
applies it ("worse by more than the interval": the 200k mean exceeds the
100k mean by more than the half-width of the 100k mean's 95% interval, on
either task).

**The second round (the 4-D goal space read from the trajectory).** Four
variants were added, all ours, on the paper's 4-D goal space ``(v, o_T)``
with the intermediate point ``v`` read from the path by the two-leg rule
(:mod:`goalmap.method.via`), and the human-like demonstrators
(:mod:`goalmap.envs.human`), with which every variant, old and new, is run again
(experiment T1h, ``trajectory-goals-human``):

- ``ours-via-plain``: ``(v, o_T)``, ``Dist_phi`` on the buffer's own ``(v, o_T)``, CEM then the nearest;
- ``ours-via``: ``(v, o_T)`` on the buffer relabelled in hindsight (every pair ``(o_t, o_t')``, ``t <= t'``),
  half of ``Dist_phi``'s training goals drawn near the demonstrations', by enumeration;
- ``ours-via-cem``: the same searched by CEM;
- ``ours-via-shapefocus``: ``ours-via`` on the buffer of the GEP focused by shape;
- ``ours-via-meet``: ``ours-via`` with each demonstration's ``v`` read by the meeting rule
  (:func:`goalmap.method.via.meeting_points`) instead of the two-leg rule. Added after the
  second round's first runs on the selection seeds were read (on the Reacher the two-leg rule put
  ``v`` a median 0.073 from the waypoint and ``ours-via`` followed 4.0 of 10), and its one constant
  (:data:`goalmap.method.via.MEET_KAPPA`) chosen on seed 5's demonstrations by the distance of
  ``v`` to the waypoint, a diagnostic the method never sees; it joins the rule's tie order after
  ``ours-via``.

The rule of the second round, written before any of its runs was read:
:func:`pick_default` as above, applied to T1h's runs on the selection seeds
5 to 9 only (:data:`SELECTION_SEEDS`), over every variant that has run there
on both tasks, with :data:`CHEAPER_FIRST` (the ``(v, o_T)`` variants, which fit no
autoencoder, first). The reported seeds 0 to 4 are then shown with the pick;
the first round's pick stands until the second round's runs are complete.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from goalmap.experiments.registry import Experiment, register_experiment
from goalmap.method.variants import Variant, register_variant
from goalmap.tasks import make_task

_LATENT = {"goal_space": "latent", "search": "enumerate"}
_SHAPE = {"focus_fraction": 0.5, "focus_points": 8}
#: The 4-D goal space read from the trajectory (issue of the trajectory tasks): the two-leg rule's ``(v, o_T)``,
#: the buffer relabelled in hindsight, half of ``Dist_phi``'s training goals near the demonstrations'.
_VIA = {"goal_space": "via", "search": "enumerate", "relabel": True, "near_demos": 0.5}

#: T1's variants, in the order of its table (records: :mod:`goalmap.method.variants`). ``ours`` here is the
#: paper's goal ``(o_mid, o_T)`` searched by CEM (the library's default before T1), T1's own record; the
#: others are registered, so that other experiments and the book can name them.
RECORDS = {v.name: v for v in (
    Variant("ours", "ours", follower={"goal_space": "task", "search": "cem"}, origin="paper"),
    register_variant(Variant("ours-latent", "ours, latent h", follower=_LATENT, color="#17becf")),
    register_variant(Variant("ours-latent-cem", "ours, latent h, CEM",
                             follower={"goal_space": "latent", "search": "cem"}, color="#9467bd")),
    register_variant(Variant("ours-points", "ours, 8 points",
                             follower={"goal_space": "points", "search": "enumerate"}, color="#8c564b")),
    register_variant(Variant("ours-latent-focus", "ours, latent h, focused GEP", follower=_LATENT,
                             exploration={"focus_fraction": 0.2}, color="#e377c2")),
    register_variant(Variant("ours-latent-shapefocus", "ours, latent h, GEP focused by shape", follower=_LATENT,
                             exploration=_SHAPE, color="#7b4173")),
    register_variant(Variant("ours-latent-finefocus", "ours, latent h, GEP focused by shape, finer", follower=_LATENT,
                             exploration={**_SHAPE, "focus_noise": 0.03}, color="#d6616b")),
    register_variant(Variant("ours-via-plain", "ours, (v, o_T), CEM", follower={"goal_space": "via", "search": "cem"},
                             color="#bcbd22")),
    register_variant(Variant("ours-via", "ours, (v, o_T) relabelled", follower=_VIA, color="#2ca02c")),
    register_variant(Variant("ours-via-cem", "ours, (v, o_T) relabelled, CEM", follower={**_VIA, "search": "cem"},
                             color="#98df8a")),
    register_variant(Variant("ours-via-shapefocus", "ours, (v, o_T) relabelled, GEP focused by shape", follower=_VIA,
                             exploration=_SHAPE, color="#1f5f1f")),
    register_variant(Variant("ours-via-meet", "ours, (v, o_T) relabelled, v where demonstrations meet",
                             follower={**_VIA, "via_rule": "meet"}, color="#006d2c")),
)}

#: T1's methods, in order.
VARIANTS = tuple(RECORDS)


def variant(method: str) -> Variant:
    """The record of T1's variant ``method``."""
    if method not in RECORDS:
        raise ValueError(f"method must be one of {VARIANTS}, got {method!r}")
    return RECORDS[method]


def focused(method: str) -> bool:
    """Whether the variant ``method``'s GEP is steered towards the demonstrations."""
    return variant(method).focused


@dataclass(frozen=True)
class TrajectoryGoalsConfig:
    """T1: score against GEP steps for each goal space, with the oracle."""

    grid: tuple = (1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000, 200_000)
    """GEP budgets at which every variant is scored."""
    demos_per_instruction: int = 5
    """Demonstrations per instruction (observations only)."""


def _follower_config(method: str, profile: str):
    from goalmap.experiments.catalog.fits import follower_config

    return follower_config(profile, **variant(method).follower)


def variant_settings(task_name: str, method: str, profile: str, demonstrator: str | None = None) -> dict:
    """Every setting of a T1 run (as :func:`goalmap.experiments.catalog.definitions.method_settings`)."""

    task = make_task(task_name, demonstrator=demonstrator)
    out = {"task": task.identity(),
           "demonstrator": task.demonstrator_identity,
           "follower": _follower_config(method, profile).resolved(task),
           "exploration": variant(method).gep_config().to_dict()}
    return json.loads(json.dumps(out))


def explore_variant(task, method: str, budget_steps: int, demos, seed: int, *, progress: bool = False):
    """A buffer explored as the variant ``method`` explores: the paper's GEP, or GEP focused towards
    ``demos`` (by their goals, or by their shapes with ``focus_points``)."""
    from goalmap.method.exploration import explore

    gep = variant(method).gep_config()
    return explore(task, budget_steps, seed=seed, config=gep, focus_goals=gep.focus_of(task, demos), progress=progress)


def run_trajectory_goals(task_name: str, method: str, seed: int, profile: str, cfg: TrajectoryGoalsConfig) -> list:
    """One variant on one trajectory task: fit and follow at every budget, with the oracle beside."""
    from goalmap.experiments.catalog.curves import follower_curve

    variant(method)  # a clear error for another method
    task = make_task(task_name)
    demos = task.demonstrate(cfg.demos_per_instruction, seed)
    buffer = explore_variant(task, method, max(cfg.grid), demos, seed)
    return follower_curve(task, buffer, demos, cfg.grid, seed, profile, config=_follower_config(method, profile),
                           extra=oracle_of(task))


def oracle_of(task):
    """``extra(head)`` of a follower curve (``follower_curve``): the best entry of the buffer ``head`` per
    instruction of ``task``, by the task's metric (``oracle``, ``oracle_success``, ``oracle_scores``)."""
    from goalmap.method.analysis import buffer_scores

    def oracle(head):
        best = buffer_scores(task, head).min(axis=1)
        return {"oracle": float(best.mean()), "oracle_success": float(task.success(best).mean()),
                "oracle_scores": best.tolist()}

    return oracle


TRAJECTORY_GOALS = register_experiment(Experiment(
    name="trajectory-goals", label="T1", title="Goal spaces on the trajectory tasks", paper="ours",
    x_label="GEP environment steps",
    configs={"quick": TrajectoryGoalsConfig(grid=(500, 1_000, 2_000), demos_per_instruction=3),
             "full": TrajectoryGoalsConfig()},
    methods=tuple(VARIANTS), runner=run_trajectory_goals, chapter="notebooks/04_following_instructions",
    tasks=("masspoint-traj", "reacher-traj"), settings=variant_settings, in_report=False,
    selection_seeds={"full": (5, 6, 7, 8, 9)},
))


@dataclass(frozen=True)
class HumanDemosConfig(TrajectoryGoalsConfig):
    """T1 with the human-like demonstrator (:mod:`goalmap.envs.human`) in place of the scripted one."""

    demonstrator_kind: str = "human"
    """Which demonstrator: ``"<arena>-human"`` on each arena."""


def _human(task_name: str) -> str:
    from goalmap.envs import split_task_name

    return f"{split_task_name(task_name)[0]}-human"


def run_human_demos(task_name: str, method: str, seed: int, profile: str, cfg: HumanDemosConfig) -> list:
    """A T1 run with the arena's human-like demonstrator."""
    from goalmap.experiments.catalog.curves import follower_curve

    variant(method)
    task = make_task(task_name, demonstrator=_human(task_name))
    demos = task.demonstrate(cfg.demos_per_instruction, seed)
    buffer = explore_variant(task, method, max(cfg.grid), demos, seed)
    return follower_curve(task, buffer, demos, cfg.grid, seed, profile, config=_follower_config(method, profile),
                          extra=oracle_of(task))


def human_settings(task_name: str, method: str, profile: str) -> dict:
    """Every setting of a T1h run: T1's, with the human-like demonstrator."""
    return variant_settings(task_name, method, profile, demonstrator=_human(task_name))


HUMAN_DEMOS = register_experiment(Experiment(
    name="trajectory-goals-human", label="T1h", title="Goal spaces on the trajectory tasks, human-like demonstrations",
    paper="ours", x_label="GEP environment steps",
    configs={"quick": HumanDemosConfig(grid=(500, 1_000, 2_000), demos_per_instruction=3),
             "full": HumanDemosConfig()},
    methods=tuple(VARIANTS), runner=run_human_demos, chapter="notebooks/04_following_instructions",
    tasks=("masspoint-traj", "reacher-traj"), settings=human_settings, in_report=False,
    selection_seeds={"full": (5, 6, 7, 8, 9)},
))


def oracle_curve(records: list) -> dict:
    """The oracle's mean over seeds at each budget of T1 ``records`` of one task: ``{"x", "mean"}``."""
    n = min(len(r["curve"]) for r in records)
    return {"x": np.array([records[0]["curve"][i]["steps"] for i in range(n)], dtype=np.float64),
            "mean": np.array([np.mean([r["curve"][i]["oracle"] for r in records]) for i in range(n)])}


def variant_table(records: list, budgets=(10_000, 100_000, 200_000)) -> list[dict]:
    """T1 ``records`` summarised: one row per (task, variant) and per task's oracle, at ``budgets``.

    Each row: ``task``, ``method`` (``"oracle"`` for the uniform GEP's
    buffer), ``n`` seeds, and per budget ``b`` the mean score ``score[b]``,
    its 95% interval ``interval[b]`` (Student's t over seeds; ``None`` for one
    seed) and the mean number of successful instructions ``successes[b]``.
    """
    from scipy import stats

    def summary(values):
        v = np.asarray(values, dtype=np.float64)
        half = stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else None
        return float(v.mean()), None if half is None else (float(v.mean() - half), float(v.mean() + half))

    def at(record, b):
        return next(p for p in record["curve"] if p["steps"] == b)

    rows = []
    for task in sorted({r["task"] for r in records}):
        mine = [r for r in records if r["task"] == task]
        uniform = {r["seed"]: r for r in mine if not focused(r["method"])}
        groups = [(m, [r for r in mine if r["method"] == m]) for m in VARIANTS]
        groups.append(("oracle", list(uniform.values())))
        for method, recs in groups:
            if not recs:
                continue
            key = ("oracle", "oracle_success") if method == "oracle" else ("score", "success")
            row = {"task": task, "method": method, "n": len(recs), "score": {}, "interval": {}, "successes": {}}
            for b in budgets:
                n_instr = len(at(recs[0], b)["scores"])
                row["score"][b], row["interval"][b] = summary([at(r, b)[key[0]] for r in recs])
                row["successes"][b] = float(np.mean([at(r, b)[key[1]] for r in recs]) * n_instr)
            rows.append(row)
    return rows


def variant_markdown(records: list, budgets=(10_000, 100_000, 200_000)) -> str:
    """:func:`variant_table` as a Markdown table: mean score ± the half-width of its 95% interval, and the
    mean number of successful instructions."""
    from goalmap.core.tables import markdown_table

    head = ["task", "goal space", "seeds"] + [f"{b // 1000}k steps" for b in budgets]
    body = [[f"`{row['task']}`", row["method"], row["n"], *budget_cells(row, budgets)]
            for row in variant_table(records, budgets)]
    return markdown_table(head, body)


def budget_cells(row: dict, budgets) -> list[str]:
    """A row's cells per budget, as T1's and T2's tables show them: ``"mean ± half-interval, successes ok"``."""
    cells = []
    for b in budgets:
        iv = row["interval"][b]
        span = "" if iv is None else f" ± {(iv[1] - iv[0]) / 2:.3f}"
        cells.append(f"{row['score'][b]:.3f}{span}, {row['successes'][b]:.1f} ok")
    return cells


#: Tie-breaking of :func:`pick_default`: cheaper first (no autoencoder before one, no relabelling before it, no
#: focus before focus, enumeration before CEM).
CHEAPER_FIRST = ("ours-via-plain", "ours-via", "ours-via-meet", "ours-via-cem", "ours-via-shapefocus",
                 "ours-latent", "ours-points", "ours", "ours-latent-cem", "ours-latent-focus",
                 "ours-latent-shapefocus", "ours-latent-finefocus")
#: The variants of T1's first round (the rule picked among them; the chapter's first table).
FIRST_ROUND = ("ours", "ours-latent", "ours-latent-cem", "ours-points", "ours-latent-focus",
               "ours-latent-shapefocus", "ours-latent-finefocus")
#: Seeds on which the second round's rule chooses (never reported), and the seeds reported.
SELECTION_SEEDS = TRAJECTORY_GOALS.selection_seeds["full"]
REPORTED_SEEDS = (0, 1, 2, 3, 4)


def on_seeds(records: list, seeds, methods=None) -> list:
    """The ``records`` of ``seeds`` (and of ``methods``, if given)."""
    return [r for r in records if r["seed"] in seeds and (methods is None or r["method"] in methods)]
TIE = 0.005
"""Variants whose mean score is within this of the best are tied."""


def pick_default(records: list, *, at: int = 100_000, later: int = 200_000) -> dict:
    """The rule written before the runs (module docstring), applied to complete T1 ``records``.

    Returns ``{"default", "scores" (variant -> mean over tasks at ``at``), "out" (variants out because
    they get worse from ``at`` to ``later``), "tied" (variants within :data:`TIE` of the best)}``.
    """
    rows = [r for r in variant_table(records, (at, later)) if r["method"] != "oracle"]
    tasks = sorted({r["task"] for r in rows})
    scores, out = {}, []
    for m in VARIANTS:
        mine = [r for r in rows if r["method"] == m]
        if len(mine) != len(tasks):
            continue
        scores[m] = float(np.mean([r["score"][at] for r in mine]))
        for r in mine:
            iv = r["interval"][at]
            half = 0.0 if iv is None else (iv[1] - iv[0]) / 2
            if r["score"][later] - r["score"][at] > half:
                out.append(m)
                break
    left = {m: s for m, s in scores.items() if m not in out}
    if not left:
        raise ValueError("no variant is left to pick: every one gets worse with more steps")
    best = min(left.values())
    tied = [m for m in CHEAPER_FIRST if m in left and left[m] <= best + TIE]
    return {"default": tied[0], "scores": scores, "out": out, "tied": tied}
