"""What one run of each (experiment, task, method) costs, and where its time goes.

Runs one seed of every (experiment, task, method) asked for, in this
process and one after the other (one torch thread, as a sweep's worker
does), and prints a table: the run's wall time and the share of it spent in
each phase of :mod:`goalmap.timing` (exploration, rollouts, demonstrations,
the encoder's fit and encoding, ``Dist_phi``'s fit, the goal search,
evaluation, the oracle, PPO training, BC's fit, and the rest). Phases are
exclusive: rollouts inside exploration count as rollouts, not as
exploration. Nothing is written: the runs' curves are dropped.

Baselines: a run of the cheaper variants of experiments C1 and C2
(``ours-warm``, ``ppo-8envs``, ...) is set against the run of experiment E1
(``data-efficiency``) of the method it varies, measured in the same process
("faster than E1 here": E1's time over the variant's); include
``data-efficiency`` in ``--experiment`` for it. With ``--baseline-from DIR``
each row also shows the run's time over the median ``wall_time_s`` of the
same (experiment, task, method, profile) in ``DIR`` (e.g. the committed
``results``); times on a shared machine drift, so trust the ratios measured
in one process.

    python benchmarks/sweep_cost.py --profile full --seed 0 --task masspoint-goal \
        --experiment data-efficiency cheap-follower cheap-ppo

    python benchmarks/sweep_cost.py [--profile quick] [--experiment NAME ...] [--task T ...]
                                    [--method M ...] [--seed 0] [--baseline-from results]
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

from goalmap import timing
from goalmap.experiments import execute, experiment_names, get_experiment, plan_runs
from goalmap.experiments.cost import format_seconds, measured_costs
from goalmap.tables import text_table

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
    # a variant of C1/C2 against the E1 run of the method it varies, measured here in this process
    walls = {(r[0], r[1], r[2]): r[-1] for r in rows}
    for r in rows:
        ref = walls.get(("data-efficiency", r[1], r[2].split("-")[0])) if r[0] != "data-efficiency" else None
        r.insert(5, "" if ref is None else f"{ref / r[-1]:.2f}x")
    rows = [r[:-1] for r in rows]
    head = ["experiment", "task", "method", "wall", "/ baseline", "faster than E1 here", *PHASES, "other"]
    keep = [i for i in range(len(head)) if i < 4 or any(row[i] for row in rows)]  # drop empty columns
    print()
    print(text_table([head[i] for i in keep], [[row[i] for i in keep] for row in rows]))
    if totals["wall"]:
        print()
        print(f"all {len(rows)} runs: {format_seconds(totals['wall'])}; where it went: " + ", ".join(
            f"{k} {100 * totals[k] / totals['wall']:.0f}%" for k in (*PHASES, "other") if totals.get(k)))


if __name__ == "__main__":
    main()
