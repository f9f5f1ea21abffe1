"""The cheaper fits an experiment kept, against the profile's full fits (the baseline), in one process.

For each (experiment, task) of :data:`goalmap.experiments.catalog.fits.KEPT_FITS`
(D1 on masspoint-traj today), runs one seed of the experiment's run with
its kept fits and with the full fits, alternately (so that a busy spell
hits both alike), on one torch thread and without the fit cache, and prints
the wall time of each, their ratio, and the two curves' mean scores. The
wall times recorded in the committed results were made on shared machines
under other loads; trust the ratio measured here.

    python benchmarks/experiment_fits.py [--seed 0] [--repeats 1]
"""

from __future__ import annotations

import argparse
import time

import torch

from goalmap.core.tables import text_table
from goalmap.experiments import get_experiment
from goalmap.experiments.catalog import fits


def _run(experiment, task, seed, kept: bool):
    saved = fits.KEPT_FITS
    fits.KEPT_FITS = saved if kept else {**saved, experiment.name: ()}
    try:
        t0 = time.perf_counter()
        curve = experiment.runner(task, "ours", seed, "full", experiment.configs["full"])
        return time.perf_counter() - t0, [p["score"] for p in curve]
    finally:
        fits.KEPT_FITS = saved


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repeats", type=int, default=1)
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    for name, tasks in fits.KEPT_FITS.items():
        experiment = get_experiment(name)
        for task in tasks:
            times = {True: [], False: []}
            scores = {}
            for _ in range(args.repeats):
                for kept in (False, True):
                    dt, scores[kept] = _run(experiment, task, args.seed, kept)
                    times[kept].append(dt)
            full, cheap = min(times[False]), min(times[True])
            rows.append([name, task, f"{full:.0f} s", f"{cheap:.0f} s", f"{full / cheap:.2f}x",
                         " ".join(f"{s:.3f}" for s in scores[False]), " ".join(f"{s:.3f}" for s in scores[True])])
            print(f"{name} {task}: done", flush=True)
    print(text_table(["experiment", "task", "full fits (baseline)", "kept fits", "faster", "scores, full",
                      "scores, kept"], rows))


if __name__ == "__main__":
    main()
