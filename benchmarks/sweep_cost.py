"""What one run of each (experiment, task, method) costs, and where its time goes.

Runs one seed of every (experiment, task, method) asked for, in this
process and one after the other (one torch thread, as a sweep's worker
does), and prints a table: the run's wall time and the share of it spent in
each phase of :mod:`goalmap.core.timing` (exploration, rollouts, demonstrations,
the encoder's fit and encoding, ``Dist_phi``'s fit, the goal search,
evaluation, the oracle, PPO training, BC's fit, and the rest). Phases are
exclusive: rollouts inside exploration count as rollouts, not as
exploration. Nothing is written: the runs' curves are dropped.

Baselines: each run of the cheaper variants of experiments C1 and C2
(``ours-default-warm-short``, ``ppo-tuned-8envs``, ...) is followed by a run
of the settings it starts from (its reference: the same task, seed, buffer
and grid with the fits, or PPO, it varies; ``run_reference``), in the same
process, and the table shows the reference's time over the variant's
("faster than its reference here"): the cost before and after. With ``--baseline-from DIR``
each row also shows the run's time over the median ``wall_time_s`` of the
same (experiment, task, method, profile) in ``DIR`` (e.g. the committed
``results``); times on a shared machine drift, so trust the ratios measured
in one process.

    python benchmarks/sweep_cost.py --profile full --seed 0 --experiment cheap-follower cheap-ppo \
        --method ours-default-warm-short ppo-tuned-8envs

    python benchmarks/sweep_cost.py [--profile quick] [--experiment NAME ...] [--task T ...]
                                    [--method M ...] [--seed 0] [--baseline-from results]
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

from goalmap.core import timing
from goalmap.core.tables import text_table
from goalmap.experiments import execute, experiment_names, get_experiment, plan_runs
from goalmap.experiments.catalog import cheap_follower, cheap_ppo
from goalmap.experiments.catalog.cheap_follower import reference_of
from goalmap.experiments.cost import format_seconds, measured_costs

#: The experiments whose variants are timed against their reference (``run_reference``).
REFERENCES = {"cheap-follower": cheap_follower.run_reference, "cheap-ppo": cheap_ppo.run_reference}

PHASES = ("exploration", "rollouts", "demonstrations", "encoder fit", "encoding", "Dist_phi fit", "search",
          "evaluation", "oracle", "PPO training", "BC fit")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--profile", choices=("quick", "full"), default="quick")
    p.add_argument("--experiment", nargs="+", default=None, choices=experiment_names())
    p.add_argument("--task", nargs="+", default=None)
    p.add_argument("--method", nargs="+", default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--baseline-from", default=None, metavar="DIR",
                   help="results folder whose median wall times are the baseline of each row")
    args = p.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    baseline = measured_costs(args.baseline_from)[0] if args.baseline_from else {}
    rows, totals = [], defaultdict(float)
    for name in args.experiment or experiment_names():
        exp = get_experiment(name)
        tasks = [t for t in (args.task or exp.task_names()) if t in exp.task_names()]
        methods = [m for m in (args.method or exp.methods) if m in exp.methods]
        if not tasks or not methods:
            continue
        for run in plan_runs(name, args.profile, tasks=tasks, methods=methods, seeds=[args.seed]):
            timing.reset()
            t0 = time.perf_counter()
            execute(run)  # the curve only: nothing is written
            wall = time.perf_counter() - t0
            phases = timing.totals()
            phases["other"] = max(0.0, wall - sum(phases.values()))
            for k, v in phases.items():
                totals[k] += v
            totals["wall"] += wall
            base = baseline.get((run.experiment, run.task, run.method, run.profile))
            rows.append([name, run.task, run.method, format_seconds(wall),
                         "" if base is None else f"{wall / base:.2f}"]
                        + [f"{100 * phases.get(k, 0.0) / wall:.0f}%" if phases.get(k) else "" for k in
                           (*PHASES, "other")] + [wall])
            print(f"{name} {run.task} {run.method}: {wall:.1f} s", flush=True)
            ref = None
            if name in REFERENCES:  # a variant of C1 or C2: its reference, measured here in this process
                t0 = time.perf_counter()
                REFERENCES[name](run.task, run.method, run.seed, args.profile)
                ref = time.perf_counter() - t0
                print(f"  its reference ({reference_of(run.method)}): {ref:.1f} s", flush=True)
            rows[-1].insert(5, "" if ref is None else f"{ref / wall:.2f}x")
    rows = [r[:-1] for r in rows]
    head = ["experiment", "task", "method", "wall", "/ baseline", "faster than its reference here", *PHASES,
            "other"]
    keep = [i for i in range(len(head)) if i < 4 or any(row[i] for row in rows)]  # drop empty columns
    print()
    print(text_table([head[i] for i in keep], [[row[i] for i in keep] for row in rows]))
    if totals["wall"]:
        print()
        print(f"all {len(rows)} runs: {format_seconds(totals['wall'])}; where it went: " + ", ".join(
            f"{k} {100 * totals[k] / totals['wall']:.0f}%" for k in (*PHASES, "other") if totals.get(k)))


if __name__ == "__main__":
    main()
