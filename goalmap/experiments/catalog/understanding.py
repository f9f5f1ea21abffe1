"""How well a follower knows when a sentence is not understood, and whether it reads relations (ours).

Chapter 10 measures, before any run (sentences and demonstrations only, no
buffer and no training of ``Dist_phi``):

- :func:`refusal_rates`: how the confidence of
  :mod:`goalmap.language.understanding` separates the *measured* halves of
  the held-out splits (sentences that name a target) from the measured half
  of :data:`~goalmap.language.understanding.NO_TARGET` (sentences that name
  none): the ROC curve of the score, its area, and at the default
  ``min_confidence`` the share of each kind refused (a refusal by the
  confidence or by a label the arena does not have);
- :func:`relational_rates`: on the goal tasks, how often sentences naming a
  target by its relation to the others (:func:`goalmap.language.relations.relational_split`)
  are read as that target by the embedding (the nearest instruction code)
  and by the grounding step (the relation applied to where the
  demonstrations end).

Both build the English instruction set as ``make_task(name,
instruction_set="english")`` does (MiniLM, the library's default, what
``goalmap follow --say`` uses), for each of ``seeds`` (the sentences drawn
from it), and average over them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["GOAL_TASKS", "UNDERSTANDING_FILE", "auc", "committed_rates", "page_numbers", "refusal_markdown",
           "refusal_rates", "relational_markdown", "relational_rates", "roc_curve", "write_rates"]

#: The tasks whose instructions name one target (where relations to the other targets apply).
GOAL_TASKS = ("masspoint-goal", "reacher-goal")


def roc_curve(positive, negative) -> tuple[np.ndarray, np.ndarray]:
    """``(false positive rates, true positive rates)`` of accepting a sentence whose score is at least a
    threshold, over every threshold (``positive``: scores of sentences to accept; ``negative``: to refuse)."""
    pos, neg = np.asarray(positive, dtype=np.float64), np.asarray(negative, dtype=np.float64)
    if len(pos) == 0 or len(neg) == 0:
        raise ValueError("roc_curve needs at least one positive and one negative score")
    thresholds = np.unique(np.concatenate([pos, neg, [np.inf]]))[::-1]
    tpr = np.array([np.mean(pos >= t) for t in thresholds])
    fpr = np.array([np.mean(neg >= t) for t in thresholds])
    return fpr, tpr


def auc(positive, negative) -> float:
    """The area under the ROC curve: the chance that a positive scores above a negative (ties count half)."""
    pos, neg = np.asarray(positive, dtype=np.float64), np.asarray(negative, dtype=np.float64)
    if len(pos) == 0 or len(neg) == 0:
        raise ValueError("auc needs at least one positive and one negative score")
    greater = (pos[:, None] > neg[None, :]).mean()
    ties = (pos[:, None] == neg[None, :]).mean()
    return float(greater + 0.5 * ties)


def _task(name: str, seed: int):
    from goalmap.language import EnglishInstructions
    from goalmap.tasks import make_task

    return make_task(name, instruction_set=EnglishInstructions(seed=seed), seed=seed)


def refusal_rates(task_names=None, *, seeds=range(5), min_confidence: float | None = None) -> list[dict]:
    """Per task: how the confidence tells sentences that name a target from sentences that name none.

    Rows ``{"task", "auc", "fpr", "tpr"`` (the ROC of the score, measured halves: held-out sentences against
    no-target ones, pooled over ``seeds``), ``"refused"`` (``{split or "no target": share refused}`` at
    ``min_confidence``, default :data:`~goalmap.language.understanding.MIN_CONFIDENCE`), ``"by_kind"``
    (``{kind: share refused}`` of the no-target sentences), ``"point"`` (``(fpr, tpr)`` at ``min_confidence``),
    ``"n"`` (held-out and no-target sentences per seed)``}``."""
    from goalmap.envs import task_names as all_tasks
    from goalmap.language.understanding import MIN_CONFIDENCE, measured_sentences, no_target_sentences

    least = MIN_CONFIDENCE if min_confidence is None else float(min_confidence)
    negatives = no_target_sentences("measured")
    rows = []
    for name in task_names or all_tasks():
        pos_scores, neg_scores, refused, by_kind, n_pos = [], [], {}, {}, 0
        for seed in seeds:
            language = _task(name, seed).language
            u = language.understanding
            held = measured_sentences(language.splits)
            for split, pairs in held.items():
                sentences = [s for s, _ in pairs]
                conf, absent = language.understood(sentences)
                refused.setdefault(split, []).append(np.mean((conf < least) | np.array([bool(a) for a in absent])))
                pos_scores.append(u.score(language.embed(sentences)))
                n_pos = sum(len(v) for v in held.values())
            sentences = [s for s, _ in negatives]
            conf, absent = language.understood(sentences)
            out = (conf < least) | np.array([bool(a) for a in absent])
            refused.setdefault("no target", []).append(float(out.mean()))
            for kind in dict.fromkeys(k for _, k in negatives):
                mine = np.array([k == kind for _, k in negatives])
                by_kind.setdefault(kind, []).append(float(out[mine].mean()))
            score = u.score(language.embed(sentences))
            score[np.array([bool(a) for a in absent])] = -np.inf  # a label the arena lacks: refused whatever the score
            neg_scores.append(score)
        pos, neg = np.concatenate(pos_scores), np.concatenate(neg_scores)
        fpr, tpr = roc_curve(pos, neg)
        shares = {k: float(np.mean(v)) for k, v in refused.items()}
        held_out = [k for k in shares if k != "no target"]
        point = (1.0 - shares["no target"], 1.0 - float(np.mean([shares[k] for k in held_out])))
        rows.append({"task": name, "auc": auc(pos, neg), "fpr": fpr, "tpr": tpr, "refused": shares,
                     "by_kind": {k: float(np.mean(v)) for k, v in by_kind.items()}, "point": point,
                     "n": (n_pos, len(negatives))})
    return rows


def refusal_markdown(rows: list[dict]) -> str:
    """:func:`refusal_rates` as Markdown: per task, the area under the ROC and the share refused of each kind."""
    from goalmap.core.tables import markdown_table

    splits = [s for s in ("paraphrase", "new-words", "composition") if any(s in r["refused"] for r in rows)]
    body = [[f"`{r['task']}`", f"{r['auc']:.2f}", *[f"{r['refused'][s]:.0%}" if s in r["refused"] else ""
                                                   for s in splits], f"{r['refused']['no target']:.0%}"]
            for r in rows]
    return markdown_table(["task", "ROC area", *[f"{s} refused" for s in splits], "no target refused"], body)


def relational_rates(task_names=GOAL_TASKS, *, seeds=range(5), demos_per_instruction: int = 5) -> list[dict]:
    """Per goal task: how often a sentence naming a target by a relation is read as that target.

    Rows ``{"task", "n"`` (sentences), ``"embedding"`` (the share whose code lies nearest the target's
    instruction code), ``"grounded"`` (the share the grounding step reads right, against where each
    instruction's ``demos_per_instruction`` demonstrations end), ``"refused"`` (the share the confidence
    alone would refuse)``}``, each averaged over ``seeds`` (sentences drawn from the seed; demonstrations
    from it too)."""
    from goalmap.language.relations import ground, relational_split
    from goalmap.language.understanding import MIN_CONFIDENCE
    from goalmap.method.inputs import demo_places, demo_trajectories
    from goalmap.tasks.splits import nearest_instruction

    rows = []
    for name in task_names:
        emb, grd, ref, n = [], [], [], 0
        for seed in seeds:
            task = _task(name, seed)
            if task.kind != "goal":
                raise ValueError(f"task_names must be goal tasks (relations name one target), got {name!r}")
            _, targets = task.instruction_points(np.arange(task.n_instructions))
            demos = task.demonstrate(demos_per_instruction, seed)
            places = demo_places(*demo_trajectories(task, demos), task.n_instructions)
            pairs = relational_split(targets, np.asarray(demos.obs, dtype=np.float64)[:, 0].mean(axis=0))  # the start
            sentences, truth = [s for s, _ in pairs], np.array([k for _, k in pairs])
            codes = task.language.encode(sentences)
            emb.append(np.mean(nearest_instruction(task, codes) == truth))
            read = [ground(s, np.asarray(places["demo_ends"]), places["demo_start"]) for s in sentences]
            grd.append(np.mean([r == k for r, k in zip(read, truth)]))
            conf, _ = task.language.understood(sentences)
            ref.append(np.mean(conf < MIN_CONFIDENCE))
            n = len(pairs)
        rows.append({"task": name, "n": n, "embedding": float(np.mean(emb)), "grounded": float(np.mean(grd)),
                     "refused": float(np.mean(ref))})
    return rows


def relational_markdown(rows: list[dict]) -> str:
    """:func:`relational_rates` as Markdown."""
    from goalmap.core.tables import markdown_table

    return markdown_table(["task", "sentences", "read right by the embedding", "read right by the grounding",
                           "refused by the confidence"],
                          [[f"`{r['task']}`", r["n"], f"{r['embedding']:.0%}", f"{r['grounded']:.0%}",
                            f"{r['refused']:.0%}"] for r in rows])


def page_numbers(refusal: list[dict], relational: list[dict], *, seeds: int = 5) -> dict:
    """The numbers chapter 10's prose cites about understanding (glued, never typed), by name, as text.

    ``und-min-confidence``, ``und-no-target`` (how many no-target sentences), ``und-seeds``; per task of
    ``refusal`` (:func:`refusal_rates`) ``und-<task>-auc`` and ``und-<task>-refused-<split>`` (``no-target``
    for the no-target sentences) and ``und-<task>-kind-<kind>``; per task of ``relational``
    (:func:`relational_rates`) ``und-rel-<task>-embedding`` and ``-grounded``."""
    from goalmap.language.understanding import MIN_CONFIDENCE, NO_TARGET

    def key(text):
        return text.replace(" ", "-")

    out = {"und-min-confidence": f"{MIN_CONFIDENCE:g}", "und-no-target": str(sum(len(v) for v in NO_TARGET.values())),
           "und-seeds": str(seeds)}
    for r in refusal:
        out[f"und-{r['task']}-auc"] = f"{r['auc']:.2f}"
        for split, share in r["refused"].items():
            out[f"und-{r['task']}-refused-{key(split)}"] = f"{share:.0%}"
        for kind, share in r["by_kind"].items():
            out[f"und-{r['task']}-kind-{key(kind)}"] = f"{share:.0%}"
    for r in relational:
        out[f"und-rel-{r['task']}-embedding"] = f"{r['embedding']:.0%}"
        out[f"und-rel-{r['task']}-grounded"] = f"{r['grounded']:.0%}"
    return out


#: Where :func:`write_rates` keeps :func:`refusal_rates` and :func:`relational_rates` (in ``results/``).
UNDERSTANDING_FILE = "language-understanding.json"
UNDERSTANDING_FORMAT = "goalmap.language.understanding-rates"


def _to_json(row: dict) -> dict:
    return {k: (np.asarray(v, dtype=np.float64).tolist() if k in ("fpr", "tpr") else
                list(v) if isinstance(v, tuple) else v) for k, v in row.items()}


def _from_json(row: dict) -> dict:
    return {k: (np.asarray(v, dtype=np.float64) if k in ("fpr", "tpr") else
                tuple(v) if isinstance(v, list) and k in ("point", "n") else v) for k, v in row.items()}


def write_rates(results_dir, task_names=None, *, seeds=range(5)) -> Path:
    """Compute :func:`refusal_rates` (``task_names``, default every task) and :func:`relational_rates` (those of
    them in :data:`GOAL_TASKS`) over ``seeds``, and write them with their provenance to
    ``results_dir/``:data:`UNDERSTANDING_FILE` (atomically); return its path. Chapter 10 reads the file
    (:func:`committed_rates`) instead of encoding every sentence of 5 seeds again."""
    from goalmap.envs import task_names as all_tasks
    from goalmap.experiments.results import code_provenance, write_measurement

    code_provenance()  # the code as it is now, before the minutes of encoding
    names = list(task_names or all_tasks())
    seeds = [int(s) for s in seeds]
    refusal = refusal_rates(names, seeds=seeds)
    relational = relational_rates([n for n in names if n in GOAL_TASKS], seeds=seeds)
    return write_measurement(Path(results_dir) / UNDERSTANDING_FILE, UNDERSTANDING_FORMAT,
                             {"seeds": seeds, "refusal": [_to_json(r) for r in refusal],
                              "relational": [_to_json(r) for r in relational]})


def committed_rates(results_dir=None) -> tuple[list[dict], list[dict]]:
    """``(refusal, relational)`` as :func:`write_rates` kept them in ``results_dir`` (default the project's
    ``results/``), in the form :func:`refusal_rates` and :func:`relational_rates` give them."""
    from goalmap.experiments import PROJECT_ROOT
    from goalmap.experiments.results import read_measurement

    path = Path(results_dir if results_dir is not None else PROJECT_ROOT / "results") / UNDERSTANDING_FILE
    data = read_measurement(path, UNDERSTANDING_FORMAT, how="make language-rates")
    parts = []
    for part, keys in (("refusal", {"task", "auc", "fpr", "tpr", "refused", "by_kind", "point", "n"}),
                       ("relational", {"task", "n", "embedding", "grounded", "refused"})):
        rows = data.get(part)
        if not isinstance(rows, list) or any(not isinstance(r, dict) or set(r) != keys for r in rows):
            raise ValueError(f"{path}: its {part!r} must be a list of rows with the keys {sorted(keys)}")
        parts.append([_from_json(r) for r in rows])
    return parts[0], parts[1]
