"""``goalmap experiment``: a sweep of one experiment (or of the paper's, or of every one), resumable, on this
machine or a Ray cluster; ``goalmap report``: the verdicts and ``results/summary.json``."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from goalmap.cli.args import check_output_dir, positive_int, seed_arg
from goalmap.envs import task_names


def add_experiment_parser(sub) -> None:
    """``goalmap experiment NAME --profile quick|full [--task T ...] [--method M ...] [--seeds ...]``."""
    from goalmap.experiments import experiment_names, get_experiment

    lines = [f"  {n}: {get_experiment(n).heading}; methods {', '.join(get_experiment(n).methods)}"
             for n in experiment_names()]
    p = sub.add_parser("experiment", help="run (or resume) a sweep of one of the paper's experiments",
                       description="Run every (task, method, seed) of an experiment, JOBS at a time (in "
                                   "worker processes; in this process with --jobs 1); each finished run is "
                                   "written to RESULTS/<experiment>/<run-id>.json and skipped by a rerun.",
                       epilog="experiments:\n" + "\n".join(lines) + f"\ntasks: {', '.join(task_names())}\n\n"
                              "example: goalmap experiment data-efficiency --profile quick --task masspoint-goal "
                              "--method ours --jobs 2\n"
                              "         goalmap experiment paper --profile full --jobs 2 --dry-run",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("name", choices=(*experiment_names(), *SWEEPS), metavar="NAME",
                   help=f"the experiment: {', '.join(experiment_names())}; or paper (the paper's experiments, "
                        "those of the reproduction report, in one sweep), or all (every one, in one sweep)")
    p.add_argument("--profile", choices=("quick", "full"), default="quick", help="budgets (default: quick)")
    p.add_argument("--task", nargs="+", dest="tasks", default=None, metavar="TASK",
                   help=f"tasks (default: all of the experiment's; {', '.join(task_names())})")
    p.add_argument("--method", nargs="+", dest="methods", default=None, metavar="METHOD",
                   help="methods (default: all of the experiment's, listed below)")
    p.add_argument("--seeds", nargs="+", type=seed_arg, default=None,
                   help="seeds, each in [0, 2**32) (default: the profile's)")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="parallel runs (default: the core count; with --backend ray, the cluster's CPUs over "
                        "--cpus-per-run)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="where the runs execute: local worker processes (default), or one Ray task per run on "
                        "a Ray cluster (needs the [cluster] extra: pip install -e '.[cluster]' in a clone of goalmap)")
    p.add_argument("--address", default=None,
                   help="with --backend ray: the cluster to join (HOST:PORT, or auto; default: RAY_ADDRESS, "
                        "else a Ray instance started on this machine)")
    p.add_argument("--cpus-per-run", type=positive_int, default=1,
                   help="with --backend ray: CPUs each run asks of the cluster, and its torch threads (default: 1)")
    p.add_argument("--results", default="results", help="results folder (default: results)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--allow-dirty", action="store_true",
                   help="write into the project's results/ even with uncommitted changes to goalmap/ (refused "
                        "otherwise; the files then name the commit with +changes)")
    p.add_argument("--dry-run", action="store_true",
                   help="print the runs the sweep would do and their estimated cost, and run nothing")
    p.add_argument("--no-fit-cache", action="store_true",
                   help="fit everything, sharing no fit between runs (default: runs share their fits through "
                        "RESULTS/.fit-cache; a shared fit is the same fit, bit for bit)")


#: The sweeps of several experiments: ``paper``, those of the reproduction report (the paper's); ``all``, every one.
SWEEPS = ("paper", "all")


def plan_all(name: str, profile: str, *, tasks=None, methods=None, seeds=None) -> list:
    """The runs of experiment ``name``, or of every experiment of a sweep of :data:`SWEEPS` (``"paper"``:
    the report's; ``"all"``: every one), narrowed to the ``tasks`` and ``methods`` each experiment has (a
    sweep with a task or method none of its experiments has is refused)."""
    from goalmap.experiments import experiment_names, get_experiment, plan_runs

    if name not in SWEEPS:
        return plan_runs(name, profile, tasks=tasks, methods=methods, seeds=seeds)
    runs = []
    for exp_name in experiment_names(report=name == "paper"):
        exp = get_experiment(exp_name)
        t = [x for x in tasks if x in exp.task_names()] if tasks else None
        m = [x for x in methods if x in exp.methods] if methods else None
        if (tasks and not t) or (methods and not m):
            continue
        runs += plan_runs(exp_name, profile, tasks=t, methods=m, seeds=seeds)
    if not runs:
        raise ValueError(f"no experiment has the tasks {tasks} and methods {methods} given")
    return runs


def run_experiment(args, out=None) -> int:
    """Run the sweep (or, with ``--dry-run``, print its plan and cost), then print its steps-to-threshold table."""
    out = sys.stdout if out is None else out  # looked up at call time (stdout may be swapped)
    from goalmap.experiments import PROJECT_ROOT, execute, load_results_file, run_sweep, threshold_markdown
    from goalmap.experiments.cost import cost_table, estimate
    from goalmap.experiments.runner import SweepError

    if args.backend != "ray" and (args.address is not None or args.cpus_per_run != 1):
        raise ValueError("--address and --cpus-per-run are for --backend ray")
    runs = plan_all(args.name, args.profile, tasks=args.tasks, methods=args.methods, seeds=args.seeds)
    jobs = args.jobs or os.cpu_count() or 1
    costs = estimate(runs, args.results, reference_dirs=[PROJECT_ROOT / "results"])
    if args.dry_run:
        print(cost_table(costs, jobs), file=out)
        return 0
    check_output_dir(Path(args.results), "--results")
    weights = {c.run.run_id: c.seconds for c in costs}
    failed = None
    try:
        paths = run_sweep(runs, execute, results_dir=args.results, jobs=args.jobs if args.backend == "ray" else jobs,
                          progress=not args.quiet, weights=weights, cache=not args.no_fit_cache, backend=args.backend,
                          address=args.address, cpus_per_run=args.cpus_per_run, allow_dirty=args.allow_dirty)
    except SweepError as exc:
        failed = exc
        paths = [r.path(args.results) for r in runs if r.run_id not in exc.failures]
    records = [load_results_file(p) for p in paths]
    for name in dict.fromkeys(r["experiment"] for r in records):
        if args.name in SWEEPS:
            print(f"\n{name}:", file=out)
        print(threshold_markdown([r for r in records if r["experiment"] == name]), file=out)
    if failed is not None:
        print(f"error: {failed}", file=sys.stderr)
        return 1
    return 0


def add_report_parser(sub) -> None:
    """``goalmap report [--results DIR]``."""
    p = sub.add_parser("report", help="the reproduction report of the full-profile results",
                       description="Compute the steps to threshold of every experiment, task and method, and "
                                   "the verdict of every claim of the paper, from the full-profile results in "
                                   "RESULTS; print them and write RESULTS/summary.json.",
                       epilog="example: goalmap report --results results")
    p.add_argument("--results", default="results", help="results folder (default: results)")


def run_report(args, out=None) -> int:
    """Print the verdicts and the steps-to-threshold tables; write ``summary.json``."""
    out = sys.stdout if out is None else out
    from pathlib import Path

    from goalmap.experiments import experiment_names
    from goalmap.report import report

    if not Path(args.results).is_dir():
        raise ValueError(f"--results {args.results!r} is not a folder")
    rows, found = report.steps_data(args.results), report.verdicts(args.results)
    print(report.verdict_markdown(args.results, found), file=out)
    for name in experiment_names(report=True):
        print(f"\n{name}: steps to the threshold\n", file=out)
        print(report.steps_markdown(args.results, name, rows), file=out)
    skipped = report.skipped_files(args.results)
    if skipped:
        print(f"\nskipped {len(skipped)} results files:", file=out)
        for path, why in skipped:
            print(f"- {path}: {why}", file=out)
    path = report.write_summary(args.results, found, rows)
    print(f"\nwritten: {path}", file=out)
    return 0
