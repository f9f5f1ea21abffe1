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
  :mod:`goalmap.method.exploration`), and the same demonstrations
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
- ``ours-english-grounded``: ``ours-english``'s follower, with a sentence that
  names a target by its relation to the others ("the target furthest to the
  left") followed as that instruction's code
  (:func:`goalmap.tasks.splits.grounded_reading`), as ``goalmap follow --say``
  does; on trajectory tasks it is ``ours-english``;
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
(:mod:`goalmap.experiments.catalog.robustness`, ``"perturbed"``): one-hot runs per
instruction, as in E1; English runs per sentence of the ``paraphrase`` split,
each sentence's policy run :data:`~goalmap.experiments.catalog.definitions.PERTURBED`'s
episodes from perturbed starts and scored against the instruction it means.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from goalmap.experiments.registry import Experiment, register_experiment
from goalmap.tasks import make_task
from goalmap.tasks.splits import evaluate_splits, nearest_instruction

__all__ = ["ENCODER_CHOICES", "LANGUAGE", "METHODS", "QUICK_TASKS", "READING_FILE", "LanguageConfig",
           "committed_reading_rates", "english_task", "evaluate_splits", "mean_reading_rates", "pick_encoder",
           "reading_markdown", "reading_rates", "run_language", "write_reading_rates"]

METHODS = ("ours-onehot", "ours-english", "ours-english-raw", "ours-english-grounded", "bc-onehot", "bc-english")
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


def reading_rates(task_names=None, *, encoders=ENCODER_CHOICES, seeds=range(5), per_seed: bool = False) -> list[dict]:
    """How often each encoder's codes are read as the right instruction, per task and split, before any run.

    For every task and seed, the English instruction set is built as L1 builds it (its sentences drawn from
    the seed, the instruction projection fitted on the training sentences only), and each held-out
    sentence's code is read as the instruction whose code lies nearest (``accuracy`` of
    :func:`evaluate_splits`). Needs no buffer, demonstration nor training. Rows: ``task``, ``encoder``,
    ``split``, ``read`` (mean over ``seeds``), ``n`` (sentences per seed); ``per_seed``: one row per seed
    instead, with its ``seed`` (what :func:`write_reading_rates` keeps, :func:`mean_reading_rates` averages).
    """
    from goalmap.envs import task_names as all_tasks

    rows = []
    for name in task_names or all_tasks():
        for encoder in encoders:
            for seed in seeds:
                task = english_task(name, seed, encoder)
                for split in sorted(task.language.splits, key=SPLIT_ORDER.index):
                    codes, idx = task.language.split_codes(split)
                    if len(idx):
                        rows.append({"task": name, "encoder": encoder, "split": split, "seed": int(seed),
                                     "read": float(np.mean(nearest_instruction(task, codes) == idx)),
                                     "n": int(len(idx))})
    return rows if per_seed else mean_reading_rates(rows)


def mean_reading_rates(rows: list[dict]) -> list[dict]:
    """Per-seed rows of :func:`reading_rates` averaged over their seeds (in the rows' order): one row per
    (task, encoder, split), ``n`` the first seed's."""
    groups: dict[tuple, list] = {}
    for r in rows:
        groups.setdefault((r["task"], r["encoder"], r["split"]), []).append(r)
    return [{"task": t, "encoder": e, "split": s, "read": float(np.mean([r["read"] for r in g])), "n": g[0]["n"]}
            for (t, e, s), g in groups.items()]


#: Where :func:`write_reading_rates` keeps the reading rates of every task, encoder and seed (in ``results/``).
READING_FILE = "language-reading.json"
READING_FORMAT = "goalmap.language.reading-rates"
_HOW = "make language-rates"


def write_reading_rates(results_dir, task_names=None, *, encoders=ENCODER_CHOICES, seeds=range(5)) -> Path:
    """Compute :func:`reading_rates` per seed (every task and :data:`ENCODER_CHOICES` unless told), and write them
    with their provenance to ``results_dir/``:data:`READING_FILE` (atomically); return its path. Chapter 10
    reads the file (:func:`committed_reading_rates`) instead of encoding every sentence of 5 seeds again."""
    from goalmap.experiments.results import code_provenance, write_measurement

    code_provenance()  # the code as it is now, before the minutes of encoding
    rows = reading_rates(task_names, encoders=encoders, seeds=seeds, per_seed=True)
    return write_measurement(Path(results_dir) / READING_FILE, READING_FORMAT,
                             {"encoders": list(encoders), "seeds": [int(s) for s in seeds], "rows": rows})


def committed_reading_rates(results_dir=None, *, per_seed: bool = False) -> list[dict]:
    """The reading rates :func:`write_reading_rates` kept in ``results_dir`` (default the project's
    ``results/``), averaged over their seeds as :func:`reading_rates` gives them (``per_seed``: as kept)."""
    from goalmap.experiments import PROJECT_ROOT
    from goalmap.experiments.results import read_measurement

    path = Path(results_dir if results_dir is not None else PROJECT_ROOT / "results") / READING_FILE
    rows = read_measurement(path, READING_FORMAT, how=_HOW).get("rows")
    keys = {"task", "encoder", "split", "seed", "read", "n"}
    if not isinstance(rows, list) or any(not isinstance(r, dict) or set(r) != keys for r in rows):
        raise ValueError(f"{path}: its rows must be a list of rows with the keys {sorted(keys)}")
    return rows if per_seed else mean_reading_rates(rows)


def reading_markdown(rows: list[dict]) -> str:
    """:func:`reading_rates` as a Markdown table: one row per (task, encoder), one column per held-out split."""
    from goalmap.core.tables import markdown_table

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


#: The split whose sentences the robust evaluation of an English run follows from perturbed starts.
ROBUST_SPLIT = "paraphrase"


def _english_point(steps, task, follow, *, perturbed=None, read=None, **extra) -> dict:
    """A point of an English run; ``perturbed(codes, instruction_indices)``, if given, is the robust
    evaluation of :data:`ROBUST_SPLIT`'s sentences (the run's last point); ``read``: as
    :func:`~goalmap.tasks.splits.evaluate_splits`'s."""
    splits = evaluate_splits(task, follow, read=read)
    train = splits["train"]
    point = {"steps": int(steps), "score": train["score"], "success": train["success"], "scores": train["scores"],
             "splits": splits, **extra}
    if perturbed is not None:
        codes, idx = task.language.split_codes(ROBUST_SPLIT)
        if read is not None:
            codes = np.asarray(read([s for s, _ in task.language.split(ROBUST_SPLIT)], codes), dtype=codes.dtype)
        point["perturbed"] = {**perturbed(codes, idx), "split": ROBUST_SPLIT}
    return point


def _labelled(task, demos, cfg: LanguageConfig, seed: int):
    return task.language.label_demos(demos, per_demo=cfg.sentences_per_demo, seed=seed)


def _ours_english(task, buffer, demos, cfg: LanguageConfig, seed: int, profile: str, *,
                  grounded: bool = False) -> list:
    """``Dist_phi`` on sentence-labelled demonstrations at every budget of the grid (cached as E1's points);
    ``grounded``: relations read by the grounding step (:func:`~goalmap.tasks.splits.grounded_reading`)."""
    from goalmap.tasks.splits import grounded_reading

    from goalmap.core import fit_cache
    from goalmap.experiments.catalog.curves import PERTURBED, follower
    from goalmap.experiments.catalog.robustness import perturbed_params

    labelled = _labelled(task, demos, cfg, seed)
    read = None
    if grounded and task.kind == "goal":
        from goalmap.method.inputs import demo_places, demo_trajectories

        read = grounded_reading(task, demo_places(*demo_trajectories(task, labelled), task.n_instructions))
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
                                  perturbed=robust, read=read, steps_spent=int(head.steps))

        out.append(fit_cache.point({"task": task.identity(), "follower": config.resolved(task), "seed": int(seed),
                                    "buffer": fit_cache.digest(head.params, head.obs, head.lengths),
                                    "demos": key, "splits": "language", **({"reading": "grounded"} if read else {}),
                                    "perturbed": {**PERTURBED.to_dict(), "split": ROBUST_SPLIT} if last else None},
                                   fit_and_follow))
    return out


def run_language(task_name: str, method: str, seed: int, profile: str, cfg: LanguageConfig) -> list:
    """One method of L1 on one task (see the module docstring)."""
    from goalmap.baselines import bc
    from goalmap.experiments.catalog.curves import PERTURBED, curve_point, follower_curve, with_perturbed
    from goalmap.experiments.catalog.robustness import perturbed_actor
    from goalmap.method.exploration import explore_for

    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    onehot = make_task(task_name)
    demos = onehot.demonstrate(cfg.demos_per_instruction, seed)  # E1's demonstrations
    if method.startswith("ours"):
        buffer = explore_for(onehot, max(cfg.grid), demos, seed=seed)  # E1's exploration: its heads are E1's buffers
        if method == "ours-onehot":
            return follower_curve(onehot, buffer, demos, cfg.grid, seed, profile)
        task = english_task(task_name, seed, cfg.encoder, "none" if method == "ours-english-raw" else "lda-posterior")
        return _ours_english(task, buffer, demos, cfg, seed, profile, grounded=method.endswith("grounded"))
    if method == "bc-onehot":
        model = bc.train(onehot, demos, seed=seed)
        return with_perturbed([curve_point(demos.steps, model.evaluate(onehot), onehot,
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
    from goalmap.experiments.catalog.settings import method_settings
    from goalmap.language import EnglishInstructions

    out = method_settings(task_name, method.split("-")[0], profile)
    if method.endswith("onehot"):
        return out
    spec = EnglishInstructions(projection="none" if method.endswith("raw") else "lda-posterior")
    out["english"] = {"projection": spec.projection, "shrinkage": spec.shrinkage, "sizes": asdict(spec.sizes),
                      "held_out": spec.held_out, "grammar": "goalmap.language.grammar",
                      **({"reading": "grounded"} if method.endswith("grounded") else {})}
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

