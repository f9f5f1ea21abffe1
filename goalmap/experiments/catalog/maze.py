"""Experiment M1 (ours, beyond the paper): Experiment 1 on an arena no one here wrote, Gymnasium-Robotics' PointMaze.

The paper never ran on a benchmark of the field; M1 runs Experiment 1's
protocol on ``PointMaze_UMaze-v3`` (:mod:`goalmap.envs.pointmaze`: the
benchmark's ball, walls, observations and success radius of 0.45 m), for
both kinds of task:

- ``ours``: the library's defaults, on Experiment 1's demonstrations (5 per
  instruction) and one exploration per seed, fitted and scored at every
  budget of the grid, with the oracle of every budget's buffer (its best
  entry per instruction, by the task's metric: what any mapping could reach);
- ``ppo``: Stable-Baselines3's PPO on the benchmark's own dense reward,
  ``exp(-distance)`` as ``PointMaze_UMazeDense-v3`` gives it (``reward="benchmark"``; on the
  trajectory task the distance is the route left via the waypoint, ours);
- ``bc``: behaviour cloning of 1 to 20 demonstrations per instruction.

The grid is in the maze's own steps (300 per episode, six times MassPoint's
50): budgets are not scaled by the arena's ``budget_scale``, so "at most
200k steps" reads as written. Every point holds the scores per
instruction, so the stricter radius of 0.2 m is read from them
(:func:`maze_table`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from goalmap.experiments.registry import Experiment, register_experiment
from goalmap.tasks import make_task

__all__ = ["MAZE", "MAZE_TASKS", "MazeConfig", "maze_markdown", "maze_table", "page_numbers", "run_maze"]

METHODS = ("ours", "ppo", "bc")
#: The tasks of M1: the UMaze, both kinds.
MAZE_TASKS = ("pointmaze-goal", "pointmaze-traj")


@dataclass(frozen=True)
class MazeConfig:
    """M1: Experiment 1's protocol on the UMaze."""

    grid: tuple = (2_000, 10_000, 20_000, 50_000, 100_000, 200_000)
    """GEP budgets at which ours is fitted and scored, and PPO's evaluation steps (the maze's own steps)."""
    demos_per_instruction: int = 5
    """Demonstrations per instruction given to ours (Experiment 1's)."""
    bc_demos: tuple = (1, 2, 5, 10, 20)
    """Demonstrations per instruction BC is cloned from, one point each."""


def maze_settings(task_name: str, method: str, profile: str) -> dict:
    """Experiment 1's settings of ``method`` (:func:`~goalmap.experiments.catalog.settings.method_settings`):
    the maze's task and demonstrator, and the method's own (PPO's with the benchmark's reward)."""
    from goalmap.experiments.catalog.settings import method_settings

    return method_settings(task_name, method, profile)


def run_maze(task_name: str, method: str, seed: int, profile: str, cfg: MazeConfig) -> list:
    """One method of M1 on one task (see the module docstring)."""
    from goalmap.experiments.catalog.curves import bc_curve, follower_curve, ppo_curve
    from goalmap.experiments.catalog.trajectory_goals import oracle_of
    from goalmap.method.exploration import explore_for

    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    task = make_task(task_name)
    if method == "ours":
        demos = task.demonstrate(cfg.demos_per_instruction, seed)
        buffer = explore_for(task, max(cfg.grid), demos, seed=seed)
        return follower_curve(task, buffer, demos, cfg.grid, seed, profile, extra=oracle_of(task))
    if method == "ppo":
        return ppo_curve(task, cfg.grid, seed, profile)
    return bc_curve(task, cfg.bc_demos, seed)


def maze_table(records: list) -> list[dict]:
    """Per (task, method, steps): ``n`` seeds, the mean ``score``, the mean share of instructions followed
    within the benchmark's radius (``success``) and within the stricter one (``strict``), and for ours the
    oracle's ``oracle_success`` (the buffer's best entries, within the benchmark's radius)."""
    out = []
    keys = dict.fromkeys((r["task"], r["method"]) for r in records)
    for task_name, method in keys:
        task = make_task(task_name)
        recs = [r for r in records if r["task"] == task_name and r["method"] == method]
        for steps in sorted({p["steps"] for r in recs for p in r["curve"]}):
            at = [p for r in recs for p in r["curve"] if p["steps"] == steps]
            row = {"task": task_name, "method": method, "steps": int(steps), "n": len(at),
                   "score": float(np.mean([p["score"] for p in at])),
                   "success": float(np.mean([p["success"] for p in at])),
                   "strict": float(np.mean([task.success(np.array(p["scores"]), task.strict_threshold).mean()
                                            for p in at]))}
            if all("oracle_success" in p for p in at):
                row["oracle_success"] = float(np.mean([p["oracle_success"] for p in at]))
            out.append(row)
    return out


def maze_markdown(rows: list[dict]) -> str:
    """:func:`maze_table` as Markdown: one row per (task, method, steps), shares as percentages."""
    from goalmap.core.tables import markdown_table

    pct = lambda x: "" if x is None else f"{x:.0%}"  # noqa: E731
    return markdown_table(
        ["task", "method", "steps", "seeds", "mean score", "within 0.45 m", "within 0.2 m", "oracle, 0.45 m"],
        [[r["task"], r["method"], f"{r['steps']:,}", r["n"], f"{r['score']:.3f}", pct(r["success"]),
          pct(r["strict"]), pct(r.get("oracle_success"))] for r in rows])


def _last(rows, task_name, method):
    mine = [r for r in rows if r["task"] == task_name and r["method"] == method]
    return max(mine, key=lambda r: r["steps"]) if mine else None


def page_numbers(rows: list[dict]) -> dict:
    """The numbers chapter 11 cites, as text, at each (task, method)'s largest budget (``"n/a"`` where it has
    no runs): ``m1-<task>-<method>-success`` and ``-strict``, and ``m1-<task>-ours-oracle``."""
    out = {}
    for task_name in MAZE_TASKS:
        for method in METHODS:
            last = _last(rows, task_name, method)
            key = f"m1-{task_name}-{method}"
            out[f"{key}-success"] = "n/a" if last is None else f"{last['success']:.0%}"
            out[f"{key}-strict"] = "n/a" if last is None else f"{last['strict']:.0%}"
            if method == "ours":
                out[f"{key}-oracle"] = ("n/a" if last is None or "oracle_success" not in last
                                        else f"{last['oracle_success']:.0%}")
    return out


#: Chapter 11's bars (issue's targets, set before M1's runs): the share of instructions followed within the
#: benchmark's radius at some budget of the grid, mean of the seeds; and how far below the oracle ours may
#: stay for "as well as the buffer allows".
GOAL_BAR, TRAJ_BAR, ORACLE_GAP = 0.9, 0.8, 0.05


def _best(rows, task_name):
    mine = [r for r in rows if r["task"] == task_name and r["method"] == "ours"]
    return max(mine, key=lambda r: (r["success"], -r["steps"])) if mine else None


def page_sentences(rows: list[dict], *, judge: bool = True) -> dict:
    """Chapter 11's sentences that state results, in Markdown, written from :func:`maze_table`'s ``rows``
    (glued, so that no sentence claims more than its numbers): ``m1-answer-goal``, ``m1-answer-traj``,
    ``m1-transfer-goal`` and ``m1-transfer-traj``; a task without runs is said to have none.
    ``judge=False`` (rows of the quick profile, whose budgets are not M1's) leaves out the bars."""
    pct = lambda x: f"{x:.0%}"  # noqa: E731
    out = {}
    for task_name, kind, short, bar in (("pointmaze-goal", "goal", "goal", GOAL_BAR),
                                        ("pointmaze-traj", "trajectory", "traj", TRAJ_BAR)):
        ours, best = _last(rows, task_name, "ours"), _best(rows, task_name)
        if ours is None:
            none = (f"The {kind} task's runs are not all there yet (`goalmap experiment maze --profile full "
                    f"--task {task_name}`).")
            out[f"m1-answer-{short}"] = out[f"m1-transfer-{short}"] = none
            continue
        answer = (f"On the {kind} task, ours follows {pct(ours['success'])} of the instructions within the "
                  f"benchmark's radius of 0.45 m at its largest budget, {ours['steps']:,} steps "
                  f"({pct(ours['strict'])} within 0.2 m)")
        if judge:
            met = "meets" if best["success"] >= bar else "misses"
            answer += (f"; at its best budget, {best['steps']:,} steps, {pct(best['success'])}, which {met} the "
                       f"bar of {pct(bar)} set before the runs")
        answer += "."
        for method, label in (("ppo", "PPO, trained on the benchmark's own dense reward,"),
                              ("bc", "BC, with its most demonstrations,")):
            other = _last(rows, task_name, method)
            if other is not None:
                answer += f" {label[0].upper() + label[1:]} follows {pct(other['success'])}."
        oracle = ours.get("oracle_success")
        if oracle is None:
            transfer = f"ours follows {pct(ours['success'])} on the {kind} task; no oracle is recorded."
        elif ours["success"] >= oracle - ORACLE_GAP:
            transfer = (f"on the {kind} task ours follows as well as the buffer allows: {pct(ours['success'])}, "
                        f"the buffer's best entries (the oracle) {pct(oracle)}, at the largest budget.")
        else:
            transfer = (f"on the {kind} task the buffer holds more than the mapping finds: the buffer's best "
                        f"entries (the oracle) follow {pct(oracle)} of the instructions, ours "
                        f"{pct(ours['success'])}, at the largest budget.")
        out[f"m1-answer-{short}"] = answer
        out[f"m1-transfer-{short}"] = transfer[0].upper() + transfer[1:]
    return out


MAZE = register_experiment(Experiment(
    name="maze", label="M1", title="Data efficiency on Gymnasium-Robotics' PointMaze", paper="ours",
    x_label="environment steps (ours: GEP; PPO: training; BC: demonstrations)",
    units={"bc": "demonstration steps"},
    configs={"quick": MazeConfig(grid=(600, 1_200), demos_per_instruction=2, bc_demos=(1, 2)),
             "full": MazeConfig()},
    methods=METHODS, runner=run_maze, chapter="notebooks/11_maze", tasks=MAZE_TASKS, in_report=False,
    settings=maze_settings,
    profile_tasks={"quick": ("pointmaze-goal",)},
))
