"""Experiment C1 (ours, beyond the paper): cheaper fits of the follower along a budget grid, same scores?

Experiment E1 scores ours at every budget of its grid, fitting ``f_traj`` and
``Dist_phi`` from scratch each time: most of a sweep's compute
(``benchmarks/sweep_cost.py``). C1 runs E1's grid for ours with two cheaper
fits, on every task, and is compared with E1's committed ``ours``:

- ``ours-warm``: each budget's fit starts from the previous budget's weights
  (:meth:`goalmap.method.follower.InstructionFollower.fit` with ``warm_start``); the
  previous fit saw a prefix of the same buffer, so nothing of a larger budget
  leaks into a smaller one (tested);
- ``ours-warm-short``: the same, with ``Dist_phi`` trained in epochs of 50
  mini-batches and stopped after 5 epochs without progress (from 100 and
  15), and ``f_traj`` stopped after 4 (from 10).

Both start from the settings E1 ran ours with when C1 was first run (the
task's goal space, CEM, uniform GEP). Two more start from the method's
defaults as E1 runs it now (T1's pick on the trajectory tasks: the latent
goal space, enumeration, GEP focused towards the demonstrations):
``ours-default-warm-short`` (warm starts and shorter fits) and
``ours-default-short`` (shorter fits, each budget fitted from scratch).

A cheaper fit replaces the default only if, at every budget, its mean score
lies within E1's 95% interval of the ``ours`` it starts from, or below it
(:func:`compare_with_e1`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from goalmap.experiments.catalog.fits import VARIANTS, base_follower_config
from goalmap.experiments.catalog.fits import variant_config as follower_config
from goalmap.experiments.registry import Experiment, register_experiment
from goalmap.tasks import make_task


@dataclass(frozen=True)
class CheapFollowerConfig:
    """C1: E1's grid and demonstrations, for ours only."""

    grid: tuple = (1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000)
    """GEP budgets at which the follower is fitted and scored (E1's)."""
    demos_per_instruction: int = 5
    """Demonstrations per instruction (observations only)."""


def pick_variants(rows: list) -> dict:
    """C1's and C2's rule on :func:`compare_with_e1`'s rows: per task, among the variants that start from
    E1's settings now (:func:`reference_of` ``ours-default`` or ``ppo-tuned``) and keep E1's curves (the
    mean within E1's 95% interval, or below it, at every budget), the one with the least wall time per
    run; a task where none keeps them is left out (it keeps E1's settings)."""
    out = {}
    for task in sorted({r["task"] for r in rows}):
        kept = [r for r in rows if r["task"] == task and r["within"]
                and reference_of(r["method"]) in ("ours-default", "ppo-tuned")]
        if kept:
            out[task] = min(kept, key=lambda r: r["wall_s"])["method"]
    return out


def variant_settings(task_name: str, method: str, profile: str) -> dict:
    """Every setting of a C1 run (as :func:`goalmap.experiments.catalog.definitions.method_settings`), warm start included."""
    from goalmap.method.exploration import GEPConfig

    task = make_task(task_name)
    out = {"task": task.identity(),
           "demonstrator": task.demonstrator_identity,
           "follower": follower_config(method, profile).resolved(task),
           "warm_start": VARIANTS[method][0],
           "exploration": (GEPConfig() if VARIANTS[method][3] == "paper" else GEPConfig.for_task(task)).to_dict()}
    return json.loads(json.dumps(out))


def run_cheap_follower(task_name: str, method: str, seed: int, profile: str, cfg: CheapFollowerConfig) -> list:
    """One variant on one task: E1's ours curve with the variant's fits."""
    from goalmap.experiments.catalog.curves import follower_curve
    from goalmap.method.exploration import explore, explore_for

    if method not in VARIANTS:
        raise ValueError(f"method must be one of {tuple(VARIANTS)}, got {method!r}")
    task = make_task(task_name)
    demos = task.demonstrate(cfg.demos_per_instruction, seed)  # as E1: the same demos and buffer per seed
    if VARIANTS[method][3] == "paper":
        buffer = explore(task, max(cfg.grid), seed=seed)
    else:
        buffer = explore_for(task, max(cfg.grid), demos, seed=seed)
    return follower_curve(task, buffer, demos, cfg.grid, seed, profile, config=follower_config(method, profile),
                           warm=VARIANTS[method][0])


def run_reference(task_name: str, method: str, seed: int, profile: str) -> list:
    """The run variant ``method`` is judged against, made as the variant is but with the settings it starts
    from (:func:`base_follower_config`, each budget fitted from scratch): the baseline
    ``benchmarks/sweep_cost.py`` times a variant against in one process."""
    from goalmap.experiments.catalog.curves import follower_curve
    from goalmap.method.exploration import explore, explore_for

    cfg = CHEAP_FOLLOWER.configs[profile]
    task = make_task(task_name)
    demos = task.demonstrate(cfg.demos_per_instruction, seed)
    buffer = explore(task, max(cfg.grid), seed=seed) if VARIANTS[method][3] == "paper" else \
        explore_for(task, max(cfg.grid), demos, seed=seed)
    return follower_curve(task, buffer, demos, cfg.grid, seed, profile, config=base_follower_config(method, profile))


CHEAP_FOLLOWER = register_experiment(Experiment(
    name="cheap-follower", label="C1", title="Cheaper follower fits along the budget grid", paper="ours",
    x_label="GEP environment steps",
    configs={"quick": CheapFollowerConfig(grid=(500, 1_000, 2_000), demos_per_instruction=3),
             "full": CheapFollowerConfig()},
    methods=tuple(VARIANTS), runner=run_cheap_follower, chapter="notebooks/06_data_efficiency",
    settings=variant_settings, in_report=False,
))


def compare_with_e1(c1: list, e1: list) -> list[dict]:
    """Per (task, variant): each budget's mean score against E1's mean and 95% interval of the method it
    varies (:func:`reference_of`: ``ours`` for ``ours-warm``, ``ppo`` for ``ppo-8envs``, ``ppo-tuned`` for
    ``ppo-tuned-8envs``).

    Returns rows ``{"task", "method", "n", "within" (bool: at every budget, the variant's mean is at most
    the upper end of E1's interval: Student's t, as the rule was written before its runs), "points": [{"steps", "mean", "e1_mean", "e1_low", "e1_high"}],
    "wall_s" (mean wall time per run), "e1_wall_s"}``.
    """
    from goalmap.experiments.summary import mean_curve

    rows = []
    for task in sorted({r["task"] for r in c1}):
        for method in dict.fromkeys(r["method"] for r in c1 if r["task"] == task):
            ref = [r for r in e1 if r["task"] == task and r["method"] == reference_of(method)]
            mine = [r for r in c1 if r["task"] == task and r["method"] == method]
            if not ref:
                continue
            rc = mean_curve(ref, interval="t")
            at = {int(x): i for i, x in enumerate(rc["x"])}  # the reference's budgets (T1's go further)
            c = mean_curve(mine, interval="t")
            points = [{"steps": int(x), "mean": float(m), "e1_mean": float(rc["mean"][at[int(x)]]),
                       "e1_low": float(rc["low"][at[int(x)]]), "e1_high": float(rc["high"][at[int(x)]])}
                      for x, m in zip(c["x"], c["mean"]) if int(x) in at]
            rows.append({"task": task, "method": method, "n": len(mine),
                         "within": all(p["mean"] <= p["e1_high"] for p in points), "points": points,
                         "wall_s": float(np.mean([r["wall_time_s"] for r in mine])),
                         "e1_wall_s": float(np.mean([r["wall_time_s"] for r in ref]))})
    return rows


def reference_runs(results_dir) -> list:
    """The committed runs C1 and C2 are compared with, filed as E1's under :func:`reference_of` their
    variants: per task and variant, the full-profile runs whose settings are the variant's without what it
    varies (:func:`base_settings`), E1's where E1 has them (planned or not: a default that moved leaves its
    old runs as the reference of what varies them), else T1's (ours) or P1's (PPO). E1's defaults moved
    after C1 and C2 first ran (trajectory tasks: T1's pick; PPO: P1's), and a variant is judged against
    what it varies."""
    from goalmap.experiments.catalog.cheap_ppo import VARIANTS as PPO_VARIANTS
    from goalmap.experiments.results import load_results

    folders = {}

    def runs_of(experiment):
        if experiment not in folders:
            folders[experiment] = [r for r in load_results(results_dir, experiment) if r.get("profile") == "full"]
        return folders[experiment]

    out, done = [], set()
    for method, other in [*((m, "trajectory-goals") for m in VARIANTS), *((m, "ppo-tuning") for m in PPO_VARIANTS)]:
        label = reference_of(method)
        for task in dict.fromkeys(r["task"] for r in runs_of("data-efficiency")):
            if (label, task) in done:
                continue
            done.add((label, task))
            want = base_settings(task, method)
            for experiment in ("data-efficiency", other):
                mine = [r for r in runs_of(experiment)
                        if r["task"] == task and all(r.get("settings", {}).get(k) == v for k, v in want.items())]
                if mine:
                    out += [{**r, "experiment": "data-efficiency", "method": label} for r in mine]
                    break
    return out


def base_settings(task_name: str, method: str) -> dict:
    """The settings of the runs a C1 or C2 variant ``method`` is compared with on ``task_name`` (the
    ``follower`` and ``exploration`` of ours, or the ``ppo`` of PPO, that the variant starts from)."""
    from goalmap.experiments.catalog.cheap_ppo import VARIANTS as PPO_VARIANTS
    from goalmap.experiments.catalog.cheap_ppo import base_config
    from goalmap.method.exploration import GEPConfig

    task = make_task(task_name)
    if method in PPO_VARIANTS:
        out = {"ppo": base_config(task, method).to_dict()}
    else:
        paper = VARIANTS[method][3] == "paper"
        out = {"follower": base_follower_config(method, "full").resolved(task),
               "exploration": (GEPConfig() if paper else GEPConfig.for_task(task)).to_dict()}
    return json.loads(json.dumps(out))


def reference_of(method: str) -> str:
    """The method of :func:`reference_runs` a C1 or C2 variant is compared with: ``ours`` (C1 from the
    paper's settings) or ``ours-default`` (from the defaults, E1's ours now); ``ppo`` (C2 from the arena's
    settings) or ``ppo-tuned`` (from P1's pick, E1's PPO now)."""
    from goalmap.experiments.catalog.cheap_ppo import VARIANTS as PPO_VARIANTS

    if method in PPO_VARIANTS:
        return "ppo" if PPO_VARIANTS[method][1] == "arena" else "ppo-tuned"
    if method in VARIANTS:
        return "ours" if VARIANTS[method][3] == "paper" else "ours-default"
    return method.split("-")[0]


def with_e1(c1: list, e1: list) -> list:
    """``records`` of C1 (or C2) with E1's runs of the method they vary on the same tasks, filed under
    theirs (for one figure)."""
    tasks, exp = {r["task"] for r in c1}, c1[0]["experiment"] if c1 else "cheap-follower"
    base = {reference_of(r["method"]) for r in c1}
    return list(c1) + [{**r, "experiment": exp} for r in e1 if r["method"] in base and r["task"] in tasks]


def comparison_markdown(c1: list, e1: list) -> str:
    """:func:`compare_with_e1` as Markdown: wall time against E1's and whether every budget is within."""
    from goalmap.core.tables import markdown_table

    rows = []
    for r in compare_with_e1(c1, e1):
        worst = max(r["points"], key=lambda p: p["mean"] - p["e1_high"])
        rows.append([f"`{r['task']}`", r["method"], r["n"], f"{r['wall_s']:.0f} s", f"{r['e1_wall_s']:.0f} s",
                     f"{r['e1_wall_s'] / r['wall_s']:.1f}x", "yes" if r["within"] else "no",
                     f"{worst['mean']:.3f} vs {worst['e1_high']:.3f} at {worst['steps']:,}"])
    return markdown_table(["task", "variant", "seeds", "wall / run", "E1 / run", "faster",
                           "within E1's interval", "worst budget (mean vs E1's upper end)"], rows)
