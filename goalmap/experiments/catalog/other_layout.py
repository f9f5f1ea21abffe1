"""Experiment T2 (ours, beyond the paper): the trajectory tasks' default follower on another layout.

The trajectory tasks' defaults (the latent goal ``h``, search by enumeration,
exploration focused on the demonstrations' shapes) were picked by T1
(:mod:`goalmap.experiments.catalog.trajectory_goals`) on each arena's default layout.
T2 runs the same method as Experiment 1's ``ours`` (the library's defaults,
E1's demonstrations and exploration) on a second layout of each trajectory
task (:data:`goalmap.envs.layouts.OTHER_LAYOUTS`), along T1's grid to 200k
steps, and records the oracle of every buffer (the best entry by the task's
metric), so the choice is measured off the layout it was made on.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from goalmap.experiments.registry import Experiment, register_experiment
from goalmap.tasks import make_task

__all__ = ["OTHER_LAYOUT", "OtherLayoutConfig", "layout_markdown", "layout_table", "other_task", "page_numbers",
           "run_other_layout"]

METHODS = ("ours",)


@dataclass(frozen=True)
class OtherLayoutConfig:
    """T2: T1's grid and demonstrations, for the default follower on the other layout."""

    grid: tuple = (1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000, 200_000)
    """GEP budgets at which the follower is fitted and scored (T1's)."""
    demos_per_instruction: int = 5
    """Demonstrations per instruction (observations only)."""


def other_task(task_name: str):
    """``task_name`` on its arena's other layout (:data:`goalmap.envs.layouts.OTHER_LAYOUTS`)."""
    from goalmap.envs import split_task_name
    from goalmap.envs.layouts import OTHER_LAYOUTS

    arena, kind = split_task_name(task_name)
    if arena not in OTHER_LAYOUTS or kind != "traj":
        raise ValueError(f"task_name must be a trajectory task with another layout, got {task_name!r}")
    return make_task(task_name, **OTHER_LAYOUTS[arena])


def other_layout_settings(task_name: str, method: str, profile: str) -> dict:
    """E1's settings of ``method`` (:func:`~goalmap.experiments.catalog.definitions.method_settings`), with the
    other layout's task."""
    from goalmap.experiments.catalog.settings import method_settings

    return json.loads(json.dumps({**method_settings(task_name, method, profile),
                                  "task": other_task(task_name).identity()}))


def run_other_layout(task_name: str, method: str, seed: int, profile: str, cfg: OtherLayoutConfig) -> list:
    """E1's ``ours`` on the other layout of ``task_name``, with the oracle of every budget's buffer."""
    from goalmap.experiments.catalog.curves import follower_curve
    from goalmap.experiments.catalog.trajectory_goals import oracle_of
    from goalmap.method.exploration import explore_for

    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    task = other_task(task_name)
    demos = task.demonstrate(cfg.demos_per_instruction, seed)
    buffer = explore_for(task, max(cfg.grid), demos, seed=seed)
    return follower_curve(task, buffer, demos, cfg.grid, seed, profile, extra=oracle_of(task))


OTHER_LAYOUT = register_experiment(Experiment(
    name="other-layout", label="T2", title="The trajectory tasks' default on another layout", paper="ours",
    x_label="GEP environment steps",
    configs={"quick": OtherLayoutConfig(grid=(500, 1_000, 2_000), demos_per_instruction=3),
             "full": OtherLayoutConfig()},
    methods=METHODS, runner=run_other_layout, chapter="notebooks/04_following_instructions",
    tasks=("masspoint-traj", "reacher-traj"), settings=other_layout_settings, in_report=False,
))


def layout_table(t2_records: list, t1_records: list, budgets=(10_000, 100_000, 200_000)) -> list[dict]:
    """T2 beside T1's run of the same method on the default layout (T1's pick, :func:`pick_default`).

    One row per (task, layout, ``"ours"`` or ``"oracle"``), the oracle being that of the same buffers (each
    record's own): ``task``, ``layout`` (``"default"`` or ``"other"``), ``method``, ``n`` seeds, and per budget
    ``b`` the mean score ``score[b]``, its 95% interval ``interval[b]`` (Student's t over seeds) and the mean
    number of successful instructions ``successes[b]``.
    """
    from goalmap.experiments.catalog.trajectory_goals import pick_default
    from goalmap.experiments.judging import interval

    default = pick_default(t1_records)["default"] if t1_records else None
    rows = []
    for task in sorted({r["task"] for r in t2_records}):
        for layout, recs in (("default", [r for r in t1_records if r["task"] == task and r["method"] == default]),
                             ("other", [r for r in t2_records if r["task"] == task])):
            for method, (score, ok) in (("ours", ("score", "success")), ("oracle", ("oracle", "oracle_success"))):
                if not recs:
                    continue
                row = {"task": task, "layout": layout, "method": method, "n": len(recs),
                       "score": {}, "interval": {}, "successes": {}}
                for b in budgets:
                    at = [next(p for p in r["curve"] if p["steps"] == b) for r in recs]
                    mean, low, high = interval([p[score] for p in at])
                    row["score"][b], row["interval"][b] = mean, (low, high) if len(at) > 1 else None
                    row["successes"][b] = float(np.mean([p[ok] * len(p["scores"]) for p in at]))
                rows.append(row)
    return rows


def layout_markdown(t2_records: list, t1_records: list, budgets=(10_000, 100_000, 200_000)) -> str:
    """:func:`layout_table` as Markdown: mean score ± the half-width of its interval, and successes of 10
    (the seeds are the same in every row: 5 on the full profile)."""
    from goalmap.core.tables import markdown_table
    from goalmap.experiments.catalog.trajectory_goals import budget_cells

    body = [[f"`{row['task']}`", f"{row['layout']}, {row['method']}", *budget_cells(row, budgets)]
            for row in layout_table(t2_records, t1_records, budgets)]
    return markdown_table(["task", "layout, pick"] + [f"{b // 1000}k steps" for b in budgets], body)


def page_numbers(t2_records: list, t1_records: list) -> dict:
    """The numbers chapter 4 cites from :func:`layout_table`, as text (``"n/a"`` where there are no runs):
    ``t2-<task>-<layout>-<ours|oracle>-100k`` and ``-200k`` (mean scores), ``-ok-100k`` (mean successes)."""
    rows = {(r["task"], r["layout"], r["method"]): r for r in layout_table(t2_records, t1_records)}
    out = {}
    for task in OTHER_LAYOUT.tasks:
        for layout in ("default", "other"):
            for method in ("ours", "oracle"):
                r, key = rows.get((task, layout, method)), f"t2-{task}-{layout}-{method}"
                out[f"{key}-100k"] = "n/a" if r is None else f"{r['score'][100_000]:.3f}"
                out[f"{key}-200k"] = "n/a" if r is None else f"{r['score'][200_000]:.3f}"
                out[f"{key}-ok-100k"] = "n/a" if r is None else f"{r['successes'][100_000]:.1f}"
    return out
