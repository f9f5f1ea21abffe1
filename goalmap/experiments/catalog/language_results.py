"""Experiment L1's results read back: success per split of sentences, the buffer's ceiling, the paraphrase
check and the numbers chapter 10 cites (the runs themselves: :mod:`goalmap.experiments.catalog.language`)."""

from __future__ import annotations

import numpy as np

from goalmap.experiments.catalog.language import METHODS, SPLIT_ORDER
from goalmap.tasks import make_task

__all__ = ["CEILING_LEVEL", "buffer_ceiling", "ceiling_check", "ceiling_markdown", "page_numbers", "paraphrase_check", "split_table"]


def split_table(records: list, *, budget: int | None = None) -> list[dict]:
    """L1 ``records`` as rows: per (task, method, split) at ``budget`` (default: each method's last point).

    Each row: ``task``, ``method``, ``split`` (``"instructions"`` for a
    one-hot point), ``steps``, ``n`` seeds, the mean ``success`` and
    ``score`` over seeds with their 95% intervals (Student's t, cut to the
    values a rate or a score can take, ``[0, 1]`` and ``[0, inf)``; ``None``
    for one seed) ``success_ci`` and ``score_ci``, and the mean ``accuracy``
    (English only). Splits come in the order of :data:`goalmap.language.SPLITS`'s
    reading: train, paraphrase, new-words, composition.
    """
    from scipy import stats

    def summary(values, high=np.inf):
        v = np.asarray(values, dtype=np.float64)
        if len(v) < 2:
            return float(v.mean()), None
        half = float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)))
        return float(v.mean()), (float(max(v.mean() - half, 0.0)), float(min(v.mean() + half, high)))

    rows = []
    for task in dict.fromkeys(r["task"] for r in records):
        for method in [m for m in METHODS if any(r["task"] == task and r["method"] == m for r in records)]:
            mine = [r for r in records if r["task"] == task and r["method"] == method]
            points = []
            for r in mine:
                at = [p for p in r["curve"] if budget is None or p["steps"] == budget or method.startswith("bc")]
                if at:
                    points.append(at[-1])
            if not points:
                continue
            splits = points[0].get("splits") or {"instructions": None}
            for split in sorted(splits, key=lambda k: SPLIT_ORDER.index(k) if k in SPLIT_ORDER else len(SPLIT_ORDER)):
                vals = [p["splits"][split] if split != "instructions" else p for p in points]
                success, success_ci = summary([v["success"] for v in vals], 1.0)
                score, score_ci = summary([v["score"] for v in vals])
                acc = [v["accuracy"] for v in vals if "accuracy" in v]
                rows.append({"task": task, "method": method, "split": split,
                             "steps": int(round(np.mean([p["steps"] for p in points]))), "n": len(points),
                             "success": success, "success_ci": success_ci, "score": score, "score_ci": score_ci,
                             "accuracy": float(np.mean(acc)) if acc else None})
    return rows


def buffer_ceiling(records: list, tasks=None) -> dict:
    """Per task of the ``ours-onehot`` runs of L1 ``records`` (only ``tasks``, if given) and per budget: the
    mean over seeds of the oracle's success rate, ``{task: {budget: rate}}``.

    The oracle is the best entry of the buffer per instruction by the task's metric (chapter 4): no mapping
    from instructions to the buffer's policies, one-hot or English, succeeds more often on that buffer. Each
    run's buffer is explored again as L1 explored it (E1's exploration, from the run's seed and
    demonstrations), and checked to be the run's: the steps it spent at every budget must be the run's own,
    else ``ValueError``.
    """
    from goalmap.experiments.catalog.trajectory_goals import oracle_of
    from goalmap.method.exploration import explore_for

    out = {}
    for task_name in dict.fromkeys(r["task"] for r in records):
        runs = [r for r in records if r["task"] == task_name and r["method"] == "ours-onehot"]
        if not runs or (tasks is not None and task_name not in tasks):
            continue
        task, per = make_task(task_name), {}
        oracle = oracle_of(task)
        for r in runs:
            cfg = r["config"]
            demos = task.demonstrate(cfg["demos_per_instruction"], r["seed"])
            buffer = explore_for(task, max(cfg["grid"]), demos, seed=r["seed"])
            for p in r["curve"]:
                head = buffer.head(p["steps"])
                if int(head.steps) != p["steps_spent"]:
                    raise ValueError(f"the buffer explored again for {task_name} seed {r['seed']} spent {head.steps} "
                                     f"steps at the budget of {p['steps']:,}, the run {p['steps_spent']}: not the "
                                     "run's buffer")
                per.setdefault(p["steps"], []).append(oracle(head)["oracle_success"])
        out[task_name] = {b: float(np.mean(v)) for b, v in per.items()}
    return out


def paraphrase_check(records: list, *, split: str = "paraphrase", level: float = 0.8, method: str = "ours-english",
                     thresholds: dict | None = None, ceilings: dict | None = None) -> list[dict]:
    """The bar chapter 10 sets, per task of ``records``: at every budget from which ours with one-hot codes stays
    below the task's threshold (:func:`goalmap.experiments.summary.steps_to_threshold` of ``ours-onehot``),
    the mean success over seeds of ``method`` on ``split``.

    Rows: ``task``, ``reached`` (that first budget, ``None`` if never), ``budgets``, ``success`` (one mean
    per budget), ``worst`` (their least, ``None`` without budgets), ``onehot_at_worst`` (one-hot codes' own
    mean success at the budget of ``worst``: what a sentence read right reaches there), ``oracle_at_worst``
    (with ``ceilings``, :func:`buffer_ceiling`'s rate at that budget: what no instruction set can beat there;
    else ``None``) and ``holds`` (``worst >= level``; ``None`` without budgets).
    """
    from goalmap.experiments.summary import mean_curve, steps_to_threshold
    from goalmap.experiments.summary import thresholds as task_thresholds

    thresholds = task_thresholds() if thresholds is None else thresholds
    rows = []
    for task in dict.fromkeys(r["task"] for r in records):
        onehot = [r for r in records if r["task"] == task and r["method"] == "ours-onehot"]
        mine = [r for r in records if r["task"] == task and r["method"] == method]
        if not onehot or not mine or split not in (mine[0]["curve"][-1].get("splits") or {}):
            continue
        reached = steps_to_threshold(mean_curve(onehot), thresholds[task])
        budgets = [p["steps"] for p in mine[0]["curve"] if reached is not None and p["steps"] >= reached]
        success = [float(np.mean([next(p for p in r["curve"] if p["steps"] == b)["splits"][split]["success"]
                                  for r in mine])) for b in budgets]
        baseline = [float(np.mean([next((p["success"] for p in r["curve"] if p["steps"] == b), np.nan)
                                   for r in onehot])) for b in budgets]
        i = int(np.argmin(success)) if success else None  # the budget of the least success
        worst = None if i is None else success[i]
        rows.append({"task": task, "reached": reached, "budgets": budgets, "success": success, "worst": worst,
                     "onehot_at_worst": None if i is None else baseline[i],
                     "oracle_at_worst": None if i is None else (ceilings or {}).get(task, {}).get(budgets[i]),
                     "holds": None if worst is None else bool(worst >= level)})
    return rows


#: The bar for held-out paraphrases, against the buffer: at every budget, at least this
#: share of what the buffer's best entries reach (:func:`ceiling_check`).
CEILING_LEVEL = 0.9


def ceiling_check(records: list, ceilings: dict, *, split: str = "paraphrase", method: str = "ours-english",
                  level: float = CEILING_LEVEL) -> list[dict]:
    """Per task of ``records`` with ``ceilings`` (:func:`buffer_ceiling`): at every budget of L1, the mean success
    over seeds of ``method`` on ``split`` as a share of the buffer's ceiling there (its oracle's success rate).

    Rows: ``task``, ``method``, ``budgets``, ``success``, ``ceiling``, ``ratio`` (one each per budget; ``None`` where the
    ceiling is 0), ``least`` (the least ratio), ``holds`` (``least >= level``)."""
    rows = []
    for task in dict.fromkeys(r["task"] for r in records):
        mine = [r for r in records if r["task"] == task and r["method"] == method]
        if not mine or task not in ceilings or split not in (mine[0]["curve"][-1].get("splits") or {}):
            continue
        budgets = [p["steps"] for p in mine[0]["curve"] if p["steps"] in ceilings[task]]
        success = [float(np.mean([next(p for p in r["curve"] if p["steps"] == b)["splits"][split]["success"]
                                  for r in mine])) for b in budgets]
        ceiling = [float(ceilings[task][b]) for b in budgets]
        ratio = [None if c <= 0 else s / c for s, c in zip(success, ceiling)]
        known = [x for x in ratio if x is not None]
        least = min(known) if known else None
        rows.append({"task": task, "method": method, "budgets": budgets, "success": success, "ceiling": ceiling, "ratio": ratio,
                     "least": least, "holds": None if least is None else bool(least >= level)})
    return rows


def ceiling_markdown(rows: list[dict]) -> str:
    """:func:`ceiling_check` rows as Markdown: per task and budget, ``success of ceiling (share)``."""
    from goalmap.core.tables import markdown_table

    budgets = list(dict.fromkeys(b for r in rows for b in r["budgets"]))

    def cell(r, b):
        if b not in r["budgets"]:
            return ""
        i = r["budgets"].index(b)
        share = "n/a" if r["ratio"][i] is None else f"{r['ratio'][i]:.0%}"
        return f"{r['success'][i]:.0%} of {r['ceiling'][i]:.0%} ({share})"

    return markdown_table(["task", "method", *[f"{b:,} steps" for b in budgets]],
                          [[f"`{r['task']}`", f"`{r.get('method', 'ours-english')}`", *[cell(r, b) for b in budgets]]
                           for r in rows])


def page_numbers(records: list, *, level: float = 0.8, ceilings: dict | None = None) -> dict:
    """The numbers chapter 10's prose cites (glued, never typed), by name, as text.

    ``l1-<task>-<method>-<split>``: the success rate at the method's last point (``"n/a"`` where the records
    hold none); ``l1-<task>-<method>-<split>-read``: how often a sentence's code lies nearest its instruction's;
    ``l1-<task>-ours-onehot``: one-hot's success; ``l1-<task>-reached``, ``-worst``, ``-onehot-at-worst``,
    ``-oracle-at-worst`` (with ``ceilings``: :func:`buffer_ceiling`), ``-holds``: :func:`paraphrase_check`;
    ``l1-level``, ``l1-seeds``, ``l1-budget`` (the last GEP budget); with ``ceilings``, ``l1-ceiling-level`` and
    per task ``l1-<task>-least-ratio`` (:func:`ceiling_check`'s least share of the ceiling), ``-least-at`` (its
    budget), ``-ceiling-holds``, and the same of ``ours-english-grounded`` as ``l1-<task>-grounded-least-ratio``,
    ``-grounded-least-at``, ``-grounded-ceiling-holds``.
    """
    from goalmap.envs import split_task_name, task_names

    rows = split_table(records)
    checks = {c["task"]: c for c in paraphrase_check(records, level=level, ceilings=ceilings)}
    last = max((p["steps"] for r in records if r["method"].startswith("ours") for p in r["curve"]), default=0)
    out = {"l1-level": f"{level:.0%}", "l1-seeds": str(max((r["n"] for r in rows), default=0)),
           "l1-budget": f"{last:,}"}
    for task in task_names():
        for method in METHODS:
            for split in ("instructions", "train", "paraphrase", "new-words", "composition"):
                if (split == "instructions") != method.endswith("onehot"):
                    continue
                r = next((r for r in rows if (r["task"], r["method"], r["split"]) == (task, method, split)), None)
                key = f"l1-{task}-{method}" + ("" if split == "instructions" else f"-{split}")
                out[key] = "n/a" if r is None else f"{r['success']:.0%}"
                if split != "instructions":
                    out[f"{key}-read"] = "n/a" if r is None or r["accuracy"] is None else f"{r['accuracy']:.0%}"
        c = checks.get(task)
        out[f"l1-{task}-reached"] = "n/a" if c is None else \
            ("none within the grid" if c["reached"] is None else f"{c['reached']:,} steps")
        out[f"l1-{task}-worst"] = "n/a" if c is None or c["worst"] is None else f"{c['worst']:.0%}"
        out[f"l1-{task}-onehot-at-worst"] = "n/a" if c is None or c["worst"] is None else \
            f"{c['onehot_at_worst']:.0%}"
        out[f"l1-{task}-oracle-at-worst"] = "n/a" if c is None or c["oracle_at_worst"] is None else \
            f"{c['oracle_at_worst']:.0%}"
        out[f"l1-{task}-holds"] = "n/a" if c is None or c["holds"] is None else ("yes" if c["holds"] else "no")
    out["l1-ceiling-level"] = f"{CEILING_LEVEL:.0%}"
    for method, infix in (("ours-english", ""), ("ours-english-grounded", "-grounded")):
        ratios = {c["task"]: c for c in ceiling_check(records, ceilings or {}, method=method)}
        for task in task_names():
            c = ratios.get(task)
            at = None if c is None or c["least"] is None else c["budgets"][c["ratio"].index(c["least"])]
            out[f"l1-{task}{infix}-least-ratio"] = "n/a" if at is None else f"{c['least']:.0%}"
            out[f"l1-{task}{infix}-least-at"] = "n/a" if at is None else f"{at:,}"
            out[f"l1-{task}{infix}-ceiling-holds"] = "n/a" if at is None else ("yes" if c["holds"] else "no")
    trajs = [t for t in task_names()
             if split_task_name(t)[1] == "traj" and out[f"l1-{t}-ours-english-composition"] != "n/a"]
    out["l1-composition"] = (
        "; ".join(f"on {t} ours succeeds on {out[f'l1-{t}-ours-english-composition']} of the held-out pairs' "
                  f"sentences (read as the right instruction: {out[f'l1-{t}-ours-english-composition-read']}), "
                  f"against {out[f'l1-{t}-ours-english-train']} on the training sentences and "
                  f"{out[f'l1-{t}-ours-onehot']} with one-hot codes" for t in trajs) + "."
        if trajs else
        "the trajectory tasks' full runs are not among these results (not all of them are committed: "
        "`goalmap experiment language --profile full --task masspoint-traj reacher-traj` makes them). The "
        "quick profile runs one (`goalmap experiment language --profile quick --task masspoint-traj`).")
    return out
