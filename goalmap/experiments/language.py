"""Experiment L1 (ours, beyond the paper): English instructions, evaluated on held-out sentences.

The paper's instructions are codes (one-hot, then random binary). L1 gives
the same tasks English instructions (:mod:`goalmap.language`): a grammar's
sentences, embedded by a sentence encoder (L1 runs MiniLM and WordLlama side by side, by the rule of
:func:`pick_encoder`; the library's default is MiniLM), and asks
whether a follower trained on the training sentences follows sentences it
never saw, split by how they differ (:data:`goalmap.language.SPLITS`):
``paraphrase`` (new sentence frames), ``new-words`` (held-out synonyms) and,
on the trajectory tasks, ``composition`` (waypoint-target pairs never
demonstrated nor named together in training). For each task and seed:

- the buffer is Experiment 1's: the same GEP run, for the same task, seed
  and budget (a smaller budget is exactly the head of a larger one,
  :mod:`goalmap.exploration`), and the same demonstrations
  (``task.demonstrate(n, seed)``), so only the codes differ between methods;
- ``ours-onehot``: E1's follower at the budgets of L1's grid (one-hot codes;
  its points are E1's, read from the sweep's fit cache when E1 ran first);
- ``ours-english``: ``Dist_phi`` retrained, buffer and trajectory encoder
  reused, on the demonstrations labelled with sentences (each demonstration
  once with each of ``sentences_per_demo`` training sentences of its
  instruction, :meth:`goalmap.language.TaskLanguage.label_demos`), codes
  *projected* onto what tells the training instructions apart
  (:mod:`goalmap.language.projection`); demonstrations of the pairs held out
  for composition are dropped;
- ``ours-english-raw``: the same on the raw embeddings (no projection): the
  ablation of the projection;
- ``bc-onehot`` and ``bc-english``: behaviour cloning of the same
  demonstrations (their actions), on one-hot codes and on the same sentence
  codes as ``ours-english``; a single point, at the demonstrations'
  environment steps.

Every English point holds, per split, the mean score and the success rate
over the split's sentences (each followed once, scored against the
instruction it was written for) and how often the sentence's code lies
nearest its own instruction's code (``accuracy``); ``score``, ``success`` and
``scores`` are the training split's. One-hot points are E1's. Every run's
last point also holds the robust evaluation
(:mod:`goalmap.experiments.robustness`, ``"perturbed"``): one-hot runs per
instruction, as in E1; English runs per sentence of the ``paraphrase`` split,
each sentence's policy run :data:`~goalmap.experiments.definitions.PERTURBED`'s
episodes from perturbed starts and scored against the instruction it means.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

import numpy as np

from goalmap.experiments.registry import Experiment, register_experiment
from goalmap.tasks import make_task

__all__ = ["ENCODER_CHOICES", "LANGUAGE", "METHODS", "QUICK_TASKS", "LanguageConfig", "buffer_ceiling",
           "english_task", "evaluate_splits", "paraphrase_check", "pick_encoder", "reading_markdown", "reading_rates",
           "run_language", "split_table"]

METHODS = ("ours-onehot", "ours-english", "ours-english-raw", "bc-onehot", "bc-english")
#: The order splits are shown in.
SPLIT_ORDER = ("instructions", "train", "paraphrase", "new-words", "composition")
#: The quick profile's tasks (the full profile runs all four): both goal tasks, and one with composition.
QUICK_TASKS = ("masspoint-goal", "reacher-goal", "masspoint-traj")


@dataclass(frozen=True)
class LanguageConfig:
    """L1: English instructions on E1's buffers, at some of E1's budgets."""

    grid: tuple = (1_000, 5_000, 20_000, 100_000)
    """GEP budgets at which ours is fitted and scored (a subset of E1's grid: the same buffers)."""
    demos_per_instruction: int = 5
    """Demonstrations per instruction (E1's), for ours and for BC."""
    sentences_per_demo: int = 16
    """Training sentences each demonstration is labelled with (one copy of the demonstration each)."""
    encoder: str = "minilm+wordllama"
    """The sentence encoder (:data:`goalmap.language.ENCODERS`): the library's default is MiniLM; L1 runs
    the joint code, picked by :func:`pick_encoder` from :func:`reading_rates` (sentences only, before any run)."""


#: The encoders L1 chooses between (:func:`pick_encoder`): the library's default first.
ENCODER_CHOICES = ("minilm", "minilm+wordllama")


def reading_rates(task_names=None, *, encoders=ENCODER_CHOICES, seeds=range(5)) -> list[dict]:
    """How often each encoder's codes are read as the right instruction, per task and split, before any run.

    For every task and seed, the English instruction set is built as L1 builds it (its sentences drawn from
    the seed, the instruction projection fitted on the training sentences only), and each held-out
    sentence's code is read as the instruction whose code lies nearest (``accuracy`` of
    :func:`evaluate_splits`). Needs no buffer, demonstration nor training. Rows: ``task``, ``encoder``,
    ``split``, ``read`` (mean over ``seeds``), ``n`` (sentences per seed).
    """
    from goalmap.envs import task_names as all_tasks

    rows = []
    for name in task_names or all_tasks():
        for encoder in encoders:
            rates: dict[str, list] = {}
            for seed in seeds:
                task = english_task(name, seed, encoder)
                for split in task.language.splits:
                    codes, idx = task.language.split_codes(split)
                    if len(idx):
                        rates.setdefault(split, []).append((np.mean(_nearest_instruction(task, codes) == idx),
                                                            len(idx)))
            for split in sorted(rates, key=SPLIT_ORDER.index):
                rows.append({"task": name, "encoder": encoder, "split": split,
                             "read": float(np.mean([r for r, _ in rates[split]])), "n": int(rates[split][0][1])})
    return rows


def reading_markdown(rows: list[dict]) -> str:
    """:func:`reading_rates` as a Markdown table: one row per (task, encoder), one column per held-out split."""
    from goalmap.tables import markdown_table

    splits = [s for s in ("paraphrase", "new-words", "composition") if any(r["split"] == s for r in rows)]
    cell = {(r["task"], r["encoder"], r["split"]): f"{r['read']:.0%}" for r in rows}
    pairs = dict.fromkeys((r["task"], r["encoder"]) for r in rows)
    return markdown_table(["task", "encoder", *splits],
                          [[f"`{t}`", f"`{e}`", *[cell.get((t, e, s), "") for s in splits]] for t, e in pairs])


def pick_encoder(rows: list[dict], *, default: str = ENCODER_CHOICES[0], split: str = "paraphrase") -> str:
    """L1's encoder, by a rule fixed before its runs: the one that reads ``split``'s sentences right more
    often than ``default`` on every task of ``rows`` (:func:`reading_rates`); if several do, the one of highest
    mean rate over the tasks; if none does, ``default``."""
    tasks = list(dict.fromkeys(r["task"] for r in rows))
    rate = {(r["task"], r["encoder"]): r["read"] for r in rows if r["split"] == split}
    if not tasks or any((t, default) not in rate for t in tasks):
        raise ValueError(f"rows must hold the {split!r} rate of {default!r} on every task")
    better = [e for e in dict.fromkeys(r["encoder"] for r in rows)
              if e != default and all(rate.get((t, e), -1.0) > rate[(t, default)] for t in tasks)]
    return max(better, key=lambda e: np.mean([rate[(t, e)] for t in tasks]), default=default)


def english_task(task_name: str, seed: int, encoder: str = "minilm", projection: str = "lda-posterior"):
    """The task of ``task_name`` with English instructions drawn from ``seed`` (the run's)."""
    from goalmap.language import EnglishInstructions

    return make_task(task_name, instruction_set=EnglishInstructions(encoder=encoder, projection=projection),
                     seed=seed)


def _nearest_instruction(task, codes: np.ndarray) -> np.ndarray:
    """The instruction whose code lies nearest each of ``codes`` (Euclidean)."""
    ref = np.asarray(task.instructions, dtype=np.float64)
    d = ((np.asarray(codes, dtype=np.float64)[:, None] - ref[None]) ** 2).sum(axis=-1)
    return np.argmin(d, axis=1)


def evaluate_splits(task, follow, *, splits=None) -> dict:
    """Each split of ``task``'s sentences followed: ``split -> {"score", "success", "accuracy", "n", "scores"}``.

    ``follow(codes, instruction_indices)`` returns the scores of following
    each code meant as each instruction (``InstructionFollower.follow_codes``
    or ``BCFollower.follow_codes``, first item).
    """
    out = {}
    for split in (splits or task.language.splits):
        codes, idx = task.language.split_codes(split)
        if len(idx) == 0:
            continue
        scores = np.asarray(follow(codes, idx), dtype=np.float64)
        out[split] = {"score": float(scores.mean()), "success": float(task.success(scores).mean()),
                      "accuracy": float(np.mean(_nearest_instruction(task, codes) == idx)), "n": int(len(idx)),
                      "scores": scores.tolist()}
    return out


#: The split whose sentences the robust evaluation of an English run follows from perturbed starts.
ROBUST_SPLIT = "paraphrase"


def _english_point(steps, task, follow, *, perturbed=None, **extra) -> dict:
    """A point of an English run; ``perturbed(codes, instruction_indices)``, if given, is the robust
    evaluation of :data:`ROBUST_SPLIT`'s sentences (the run's last point)."""
    splits = evaluate_splits(task, follow)
    train = splits["train"]
    point = {"steps": int(steps), "score": train["score"], "success": train["success"], "scores": train["scores"],
             "splits": splits, **extra}
    if perturbed is not None:
        codes, idx = task.language.split_codes(ROBUST_SPLIT)
        point["perturbed"] = {**perturbed(codes, idx), "split": ROBUST_SPLIT}
    return point


def _labelled(task, demos, cfg: LanguageConfig, seed: int):
    return task.language.label_demos(demos, per_demo=cfg.sentences_per_demo, seed=seed)


def _ours_english(task, buffer, demos, cfg: LanguageConfig, seed: int, profile: str) -> list:
    """``Dist_phi`` on sentence-labelled demonstrations at every budget of the grid (cached as E1's points)."""
    from goalmap import fit_cache
    from goalmap.experiments.definitions import PERTURBED, follower
    from goalmap.experiments.robustness import perturbed_params

    labelled = _labelled(task, demos, cfg, seed)
    config = follower(profile).config
    key = fit_cache.digest(labelled.obs, labelled.lengths, labelled.instruction_indices, labelled.codes)
    out = []
    for b in cfg.grid:
        head = buffer.head(b)
        last = b == cfg.grid[-1]

        def fit_and_follow():
            f = follower(profile).fit(task, head, labelled, seed=seed)
            robust = (lambda c, i: perturbed_params(task, f.policy_for(c, seed=seed), PERTURBED, seed,
                                                    instruction_indices=i)) if last else None
            return _english_point(b, task, lambda c, i: f.follow_codes(task, c, i, seed=seed)[0],
                                  perturbed=robust, steps_spent=int(head.steps))

        out.append(fit_cache.point({"task": task.identity(), "follower": config.resolved(task), "seed": int(seed),
                                    "buffer": fit_cache.digest(head.params, head.obs, head.lengths),
                                    "demos": key, "splits": "language",
                                    "perturbed": {**PERTURBED.to_dict(), "split": ROBUST_SPLIT} if last else None},
                                   fit_and_follow))
    return out


def run_language(task_name: str, method: str, seed: int, profile: str, cfg: LanguageConfig) -> list:
    """One method of L1 on one task (see the module docstring)."""
    from goalmap.baselines import bc
    from goalmap.experiments.definitions import PERTURBED, _follower_curve, _point, _with_perturbed
    from goalmap.experiments.robustness import perturbed_actor
    from goalmap.exploration import explore_for

    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    onehot = make_task(task_name)
    demos = onehot.demonstrate(cfg.demos_per_instruction, seed)  # E1's demonstrations
    if method.startswith("ours"):
        buffer = explore_for(onehot, max(cfg.grid), demos, seed=seed)  # E1's exploration: its heads are E1's buffers
        if method == "ours-onehot":
            return _follower_curve(onehot, buffer, demos, cfg.grid, seed, profile)
        task = english_task(task_name, seed, cfg.encoder, "none" if method == "ours-english-raw" else "lda-posterior")
        return _ours_english(task, buffer, demos, cfg, seed, profile)
    if method == "bc-onehot":
        model = bc.train(onehot, demos, seed=seed)
        return _with_perturbed([_point(demos.steps, model.evaluate(onehot), onehot,
                                       demos=cfg.demos_per_instruction)], onehot, model, seed)
    task = english_task(task_name, seed, cfg.encoder)
    labelled = _labelled(task, demos, cfg, seed)
    model = bc.train(task, labelled, seed=seed)
    return [_english_point(demos.steps, task, lambda c, i: model.follow_codes(task, c, i)[0],
                           perturbed=lambda c, i: perturbed_actor(task, model.act, PERTURBED, seed, codes=c,
                                                                  instruction_indices=i),
                           demos=cfg.demos_per_instruction)]


def language_settings(task_name: str, method: str, profile: str) -> dict:
    """Every setting of an L1 run besides its config: E1's for the method's kind, and the English set's.

    The English instructions are recorded by their spec (encoder, projection,
    split sizes; the sentences are drawn from the run's seed), so planning a
    sweep needs no encoder.
    """
    from goalmap.experiments.definitions import method_settings
    from goalmap.language import EnglishInstructions

    out = method_settings(task_name, method.split("-")[0], profile)
    if method.endswith("onehot"):
        return out
    spec = EnglishInstructions(projection="none" if method.endswith("raw") else "lda-posterior")
    out["english"] = {"projection": spec.projection, "shrinkage": spec.shrinkage, "sizes": asdict(spec.sizes),
                      "held_out": spec.held_out, "grammar": "goalmap.language.grammar"}
    return json.loads(json.dumps(out))


LANGUAGE = register_experiment(Experiment(
    name="language", label="L1", title="English instructions on held-out sentences", paper="ours",
    x_label="environment steps (ours: GEP; BC: demonstrations)",
    units={"bc-onehot": "demonstration steps", "bc-english": "demonstration steps"},
    configs={"quick": LanguageConfig(grid=(1_000, 2_000), demos_per_instruction=3, sentences_per_demo=8),
             "full": LanguageConfig()},
    methods=METHODS, runner=run_language, chapter="notebooks/10_language", settings=language_settings,
    in_report=False, profile_tasks={"quick": QUICK_TASKS},
))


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
    from goalmap.experiments.trajectory_goals import oracle_of
    from goalmap.exploration import explore_for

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


def page_numbers(records: list, *, level: float = 0.8, ceilings: dict | None = None) -> dict:
    """The numbers chapter 10's prose cites (glued, never typed), by name, as text.

    ``l1-<task>-<method>-<split>``: the success rate at the method's last point (``"n/a"`` where the records
    hold none); ``l1-<task>-<method>-<split>-read``: how often a sentence's code lies nearest its instruction's;
    ``l1-<task>-ours-onehot``: one-hot's success; ``l1-<task>-reached``, ``-worst``, ``-onehot-at-worst``,
    ``-oracle-at-worst`` (with ``ceilings``: :func:`buffer_ceiling`), ``-holds``: :func:`paraphrase_check`;
    ``l1-level``, ``l1-seeds``, ``l1-budget`` (the last GEP budget).
    """
    from goalmap.envs import task_names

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
    trajs = [t for t in task_names() if t.endswith("-traj") and out[f"l1-{t}-ours-english-composition"] != "n/a"]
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
