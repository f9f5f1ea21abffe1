"""The instruction projection's effect: ours on English sentences, raw embeddings against projected ones.

For each task, seed and GEP budget: Experiment 1's buffer and demonstrations
(the same exploration, :func:`goalmap.method.exploration.explore`, and
``task.demonstrate(n, seed)``), ``Dist_phi`` fitted with one-hot codes (the
reference), then on the demonstrations labelled with every training sentence
(``sentences_per_demo`` each) under each projection of
:data:`goalmap.language.PROJECTIONS`: ``none`` (the raw MiniLM embedding),
``lda`` (the projected embedding) and ``lda-posterior`` (the posterior code,
the default). Each split's sentences are followed once and scored against the
instruction they were written for; the table gives, per split, the success
rate and how often a sentence's code lies nearest its own instruction's
(``acc``), as means over the seeds.

Run: ``python benchmarks/language_projection.py --tasks masspoint-goal reacher-goal --budgets 5000
--seeds 0 1 2 3 4`` (``--profile quick`` for the quick profile's shorter fits, demonstrations and labels).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from goalmap.core.tables import text_table  # noqa: E402
from goalmap.experiments import get_experiment  # noqa: E402
from goalmap.experiments.catalog.definitions import follower  # noqa: E402
from goalmap.experiments.catalog.language import english_task, evaluate_splits  # noqa: E402
from goalmap.language import PROJECTIONS  # noqa: E402
from goalmap.method.exploration import explore  # noqa: E402
from goalmap.tasks import make_task  # noqa: E402


def measure(task_name: str, budgets, seed: int, profile: str, projections) -> list[dict]:
    """One row per (budget, method): the one-hot reference and each projection, with every split's numbers."""
    cfg = get_experiment("language").config(profile)
    onehot = make_task(task_name)
    demos = onehot.demonstrate(cfg.demos_per_instruction, seed)
    buffer = explore(onehot, max(budgets), seed=seed)
    rows = []
    for b in budgets:
        head = buffer.head(b)
        t0 = time.perf_counter()
        scores = follower(profile).fit(onehot, head, demos, seed=seed).evaluate(onehot, seed=seed)
        rows.append({"budget": b, "method": "onehot", "seconds": time.perf_counter() - t0,
                     "splits": {"instructions": {"success": float(onehot.success(scores).mean()),
                                                 "score": float(scores.mean()), "accuracy": 1.0}}})
        for projection in projections:
            task = english_task(task_name, seed, cfg.encoder, projection)
            labelled = task.language.label_demos(demos, per_demo=cfg.sentences_per_demo, seed=seed)
            t0 = time.perf_counter()
            f = follower(profile).fit(task, head, labelled, seed=seed)
            splits = evaluate_splits(task, lambda c, i: f.follow_codes(task, c, i, seed=seed)[0])
            rows.append({"budget": b, "method": projection, "seconds": time.perf_counter() - t0, "splits": splits})
        print(f"  {task_name} seed {seed} budget {b:,}: done", flush=True)
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", nargs="+", default=["masspoint-goal", "reacher-goal"])
    parser.add_argument("--budgets", nargs="+", type=int, default=[5_000])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument("--profile", choices=("quick", "full"), default="full")
    parser.add_argument("--projections", nargs="+", choices=PROJECTIONS, default=list(PROJECTIONS)[::-1])
    args = parser.parse_args(argv)
    table = []
    for task_name in args.tasks:
        rows = [r for seed in args.seeds for r in measure(task_name, args.budgets, seed, args.profile,
                                                          args.projections)]
        for b in args.budgets:
            for method in ["onehot", *args.projections]:
                mine = [r for r in rows if r["budget"] == b and r["method"] == method]
                splits = mine[0]["splits"]
                cells = []
                for split in ("instructions", "train", "paraphrase", "new-words", "composition"):
                    if split not in splits:
                        cells.append("")
                        continue
                    success = np.mean([r["splits"][split]["success"] for r in mine])
                    acc = np.mean([r["splits"][split]["accuracy"] for r in mine])
                    cells.append(f"{success:.0%}" + ("" if method == "onehot" else f" (acc {acc:.0%})"))
                table.append([task_name, f"{b:,}", method, *cells,
                              f"{np.mean([r['seconds'] for r in mine]):.0f} s"])
    print(f"\nprofile {args.profile}, seeds {args.seeds}: success rate (mean over seeds); acc: the sentence's code "
          f"lies nearest its instruction's\n")
    print(text_table(["task", "budget", "codes", "one-hot", "train", "paraphrase", "new-words", "composition",
                      "fit + eval"], table))


if __name__ == "__main__":
    main()
