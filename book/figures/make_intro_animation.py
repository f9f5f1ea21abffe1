"""The book's first picture: five instructions of each trajectory task, followed (book/figures/follow-intro.gif).

The follower is the goal-space variant chapter 4's rule picks for the trajectory tasks
(experiment T1), fitted on a 100k-step exploration with 5 demonstrations per instruction,
seed 0. Writes the GIF and, beside it, a JSON record of what made it (scores, settings,
code). Run from the repository's root:

    python book/figures/make_intro_animation.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import goalmap
from goalmap.core.io import write_json_atomic
from goalmap.experiments.catalog.fits import follower_config
from goalmap.experiments.catalog.trajectory_goals import explore_variant, pick_default, variant
from goalmap.experiments.results import load_results, provenance
from goalmap.plots.animation import follow_frames, save_animation

HERE = Path(__file__).resolve().parent
STEPS, DEMOS, SEED, SHOWN = 100_000, 5, 0, [0, 1, 2, 3, 4]


def main() -> None:
    picked = pick_default(load_results(HERE.parents[1] / "results", "trajectory-goals"))["default"]
    fields = variant(picked).follower
    rows, record = [], {"variant": picked, "gep_steps": STEPS, "demos_per_instruction": DEMOS, "seed": SEED,
                        "instructions": SHOWN, "tasks": {}}
    for name in ("masspoint-traj", "reacher-traj"):
        task = goalmap.make_task(name)
        demos = task.demonstrate(DEMOS, seed=SEED)
        buffer = explore_variant(task, picked, STEPS, demos, SEED, progress=True)
        follower = goalmap.InstructionFollower(follower_config("full", **fields)).fit(task, buffer, demos, seed=SEED)
        scores = follower.evaluate(task)
        params = follower.policy_for(task.instructions[SHOWN])
        rows.append(follow_frames(task, params, instructions=SHOWN, size=150,
                                  substeps=2 if task.arena == "reacher" else 1))
        record["tasks"][name] = {"scores": scores[SHOWN].tolist(), "success": task.success(scores[SHOWN]).tolist()}
        print(name, np.round(scores[SHOWN], 3))
    n = max(len(r) for r in rows)
    rows = [np.concatenate([r, np.repeat(r[-1:], n - len(r), axis=0)]) for r in rows]
    gap = np.full((n, 8, rows[0].shape[2], 3), 255, np.uint8)
    save_animation(np.concatenate([rows[0], gap, rows[1]], axis=1), HERE / "follow-intro.gif", fps=12)
    write_json_atomic(HERE / "follow-intro.json", {**record, "provenance": provenance()})


if __name__ == "__main__":
    main()
