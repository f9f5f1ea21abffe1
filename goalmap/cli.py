"""The ``goalmap`` command line.

``goalmap follow TASK --budget-steps N --demos K [--seed S] [--save DIR]``
explores the task's environment with the Goal Exploration Process, fits the
instruction follower on ``K`` demonstrations per instruction, follows every
instruction, prints a table of scores and writes a figure of the followed
trajectories; with ``--instruction-set english`` the instructions are
sentences (:mod:`goalmap.say`), and ``--load DIR --say "..."`` follows a
typed sentence with a saved English follower. Each subcommand lives in its
own ``add_*_parser`` / ``run_*`` pair, registered in :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from goalmap.envs import task_names
from goalmap.tables import text_table


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


#: Figure formats ``--figure`` accepts (Matplotlib's Agg and vector backends).
FIGURE_SUFFIXES = (".png", ".svg", ".pdf", ".jpg", ".jpeg")


def check_output_dir(path: Path | None, flag: str, *, follower: bool = False) -> None:
    """Refuse, before any compute, an output folder that cannot be written.

    ``path`` must be a folder or not exist yet, with a writable folder above
    it; with ``follower``, a folder holding other files than a saved follower
    is refused too (a save replaces the folder whole).
    """
    if path is None:
        return
    if path.exists() and not path.is_dir():
        raise ValueError(f"{flag} {str(path)!r} is a file, not a folder")
    if follower and path.is_dir() and any(path.iterdir()) and not (path / "follower.json").is_file():
        raise ValueError(f"{flag} {str(path)!r} holds files that are not a saved follower: give a new or empty folder")
    probe = path if path.exists() else next((p for p in path.parents if p.exists()), Path("."))
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {str(path)!r}: cannot write in {str(probe)!r}")


def check_output_file(path: Path | None, flag: str, suffixes=FIGURE_SUFFIXES) -> None:
    """Refuse, before any compute, an output file of an unknown kind or in a place that cannot be written."""
    if path is None:
        return
    if path.suffix.lower() not in suffixes:
        raise ValueError(f"{flag} {str(path)!r} must end in one of {', '.join(suffixes)}")
    if path.is_dir():
        raise ValueError(f"{flag} {str(path)!r} is a folder, not a file")
    check_output_dir(path.parent, f"the folder of {flag}")


def _available_memory() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(task, budget_steps: int, demos: int) -> None:
    """Refuse, before exploring, a request whose buffer and demonstrations cannot fit in memory."""
    steps = task.max_steps + 1
    per_entry = steps * 2 * 4 + (task.param_dim + task.goal_dim) * 8 + 16  # obs, params, goal, length
    need = 2 * budget_steps * per_entry  # every entry may take one step; storage grows by doubling
    need += task.n_instructions * demos * (steps * 2 * 4 + task.max_steps * task.act_dim * 4 + 16)
    have = _available_memory()
    if have is not None and need > have:
        raise ValueError(f"--budget-steps {budget_steps:,} and --demos {demos:,} need up to {need / 2**30:.1f} GiB; "
                         f"{have / 2**30:.1f} GiB are available")


def _points(text: str) -> list:
    try:
        points = json.loads(text)
    except json.JSONDecodeError:
        raise argparse.ArgumentTypeError(f"expected a JSON list of [x, y] points, got {text!r}") from None
    return points


# -- goalmap follow -----------------------------------------------------------------------
def add_follow_parser(sub) -> None:
    """The ``follow`` subcommand's arguments."""
    p = sub.add_parser("follow", help="explore, fit the follower, follow every instruction",
                       description="Explore TASK with the Goal Exploration Process, fit the instruction "
                                   "follower on demonstrations, follow every instruction and report the scores.",
                       epilog="example: goalmap follow masspoint-goal --budget-steps 10000 --demos 5 "
                              "--save runs/masspoint-goal\n"
                              "         goalmap follow masspoint-goal --instruction-set english --budget-steps 10000 "
                              "--demos 5 --save runs/english\n"
                              "         goalmap follow masspoint-goal --load runs/english --say \"go to the top left "
                              "target\"",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task", choices=task_names(), metavar="TASK", help=f"one of {', '.join(task_names())}")
    p.add_argument("--budget-steps", type=_positive_int, default=None,
                   help="environment steps of the exploration (GEP); required unless --load")
    p.add_argument("--demos", type=_positive_int, default=None,
                   help="demonstrations per instruction; required unless --load")
    p.add_argument("--instruction-set", choices=("onehot", "english"), default="onehot",
                   help="the instructions: one-hot codes (default), or English sentences (the [language] extra: "
                        "Dist_phi trained on demonstrations labelled with the training sentences)")
    p.add_argument("--load", type=Path, default=None, metavar="DIR",
                   help="follow with the follower saved in DIR (no exploration, no fit)")
    p.add_argument("--say", action="append", default=None, metavar="SENTENCE",
                   help="follow this typed English sentence (repeatable): prints the goal, the buffer entry and, "
                        "when known, the score against the instruction it was meant as")
    p.add_argument("--seed", type=int, default=0, help="seed of every random draw (default 0)")
    p.add_argument("--search", choices=("cem", "enumerate"), default=None,
                   help="goal search: CEM then the nearest buffer goal, or enumeration (default: the task's "
                        "kind's, CEM on goal tasks and enumeration on trajectory tasks)")
    p.add_argument("--targets", type=_points, default=None,
                   help='target layout as JSON, e.g. "[[-0.5, 0.5], [0.5, 0.5]]" (default: the task\'s)')
    p.add_argument("--waypoints", type=_points, default=None, help="waypoint layout as JSON (trajectory tasks)")
    p.add_argument("--save", type=Path, default=None, metavar="DIR",
                   help="save the follower, the scores and the figure in DIR")
    p.add_argument("--figure", type=Path, default=None, metavar="PATH",
                   help="where to write the figure (default DIR/follow.png with --save, else follow-TASK.png)")
    p.add_argument("--video", type=Path, default=None, metavar="FILE",
                   help="also write an animation of every instruction followed (.gif or .webp): the Reacher "
                        "rendered by MuJoCo, MassPoint in its arena")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def _say(follower, task, sentences, args, out) -> None:
    from goalmap.say import describe, say

    for sentence in sentences:
        for line in describe(task, say(follower, task, sentence, search=args.search, seed=args.seed)):
            print(line, file=out)


def run_follow_loaded(args, out) -> int:
    """``goalmap follow TASK --load DIR [--say S ...]``: a saved follower, no exploration and no fit."""
    from goalmap.follower import InstructionFollower
    from goalmap.say import LANGUAGE_FILE, load_task

    for flag, value in (("--budget-steps", args.budget_steps), ("--demos", args.demos), ("--save", args.save),
                        ("--video", args.video), ("--targets", args.targets), ("--waypoints", args.waypoints)):
        if value is not None:
            raise ValueError(f"{flag} is not used with --load (the saved follower has its buffer and layout)")
    if not args.load.is_dir():
        raise ValueError(f"--load {str(args.load)!r} is not a folder holding a saved follower")
    follower = InstructionFollower.load(args.load)
    if follower.info.get("task_name") != args.task:
        raise ValueError(f"--load {str(args.load)!r} holds a follower of {follower.info.get('task_name')!r}, "
                         f"not of {args.task!r}")
    english = (args.load / LANGUAGE_FILE).is_file()
    if args.say and not english:
        raise ValueError(f"--say needs a follower trained on English sentences; {str(args.load)!r} holds one of "
                         f"one-hot codes (train one with --instruction-set english --save DIR)")
    if english:
        task = load_task(args.load, follower)
    else:
        from goalmap.tasks import make_task

        info = follower.info.get("task") or {}
        task = make_task(args.task, targets=info.get("targets"),
                         waypoints=info.get("waypoints") if args.task.endswith("-traj") else None)
    print(f"{task.name}: follower loaded from {args.load} ({len(follower.buffer)} buffer entries, "
          f"{follower.code_dim}-D codes)", file=out)
    if args.say:
        _say(follower, task, args.say, args, out)
        return 0
    if english:  # load_task checked the task (its codes refitted here, equal up to rounding)
        scores, _ = follower.follow_codes(task, task.instructions, np.arange(task.n_instructions), search=args.search,
                                          seed=args.seed)
    else:
        scores, _ = follower.follow(task, search=args.search, seed=args.seed)
    success = task.success(scores)
    rows = [[task.meanings[k], f"{scores[k]:.4f}", "yes" if success[k] else "no"] for k in range(task.n_instructions)]
    print(text_table(["instruction", "score", "success"], rows), file=out)
    print(f"mean score {scores.mean():.4f}, success {success.mean():.0%}", file=out)
    return 0


def run_follow(args, out=None) -> int:
    """Run ``goalmap follow``; returns the exit status."""
    out = sys.stdout if out is None else out  # looked up at call time (stdout may be swapped)
    if args.load is not None:
        if args.instruction_set != "onehot":
            raise ValueError("--instruction-set is not used with --load (the saved follower knows its own)")
        return run_follow_loaded(args, out)
    if args.budget_steps is None or args.demos is None:
        raise ValueError("--budget-steps and --demos are required (unless --load DIR follows a saved follower)")
    if args.say and args.instruction_set != "english":
        raise ValueError("--say needs --instruction-set english (or --load DIR of a follower trained on it)")
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from goalmap import plots
    from goalmap.exploration import explore_for
    from goalmap.follower import InstructionFollower
    from goalmap.io import write_bytes_atomic
    from goalmap.tasks import make_task

    task = make_task(args.task, targets=args.targets, waypoints=args.waypoints,
                     instruction_set=args.instruction_set, seed=args.seed)
    # every output is checked before any compute
    check_output_dir(args.save, "--save", follower=True)
    check_output_file(args.figure, "--figure")
    from goalmap.plots.animation import ANIMATION_SUFFIXES

    check_output_file(args.video, "--video", suffixes=ANIMATION_SUFFIXES)
    check_memory(task, args.budget_steps, args.demos)
    progress = not args.quiet
    t0 = time.perf_counter()
    demos = task.demonstrate(args.demos, seed=args.seed)  # also what GEP explores towards on trajectory tasks
    buffer = explore_for(task, args.budget_steps, demos, seed=args.seed, progress=progress)
    t1 = time.perf_counter()
    if task.language is None:
        follower = InstructionFollower(progress=progress).fit(task, buffer, demos, seed=args.seed)
    else:
        from goalmap.say import fit_english

        follower = fit_english(task, buffer, demos, seed=args.seed, progress=progress)
    t2 = time.perf_counter()
    scores, trajectories = follower.follow(task, search=args.search, seed=args.seed)
    success = task.success(scores)

    print(f"{task.name}: {len(buffer)} policies from {buffer.steps} environment steps ({t1 - t0:.1f} s), "
          f"follower fitted on {len(demos)} demonstrations ({t2 - t1:.1f} s), search={follower.config.search}", file=out)
    rows = []
    for k in range(task.n_instructions):
        _, tgt = task.instruction_points([k])
        rows.append([task.meanings[k], f"({tgt[0, 0]:+.3f}, {tgt[0, 1]:+.3f})", f"{scores[k]:.4f}",
                     "yes" if success[k] else "no"])
    print(text_table(["instruction", "target", "score", "success"], rows), file=out)
    print(f"mean score {scores.mean():.4f}, success {success.mean():.0%} "
          f"(threshold {task.success_threshold})", file=out)
    if task.language is not None:
        from goalmap.experiments.language import evaluate_splits

        splits = evaluate_splits(task, lambda c, i: follower.follow_codes(task, c, i, search=args.search,
                                                                           seed=args.seed)[0])
        print(text_table(["sentences", "count", "success", "mean score"],
                         [[k, v["n"], f"{v['success']:.0%}", f"{v['score']:.4f}"] for k, v in splits.items()]),
              file=out)
        if args.say:
            _say(follower, task, args.say, args, out)

    if args.save:  # saved before the figure is drawn: a failing figure cannot lose the follower
        follower.save(args.save)
        if task.language is not None:
            from goalmap.say import save_language

            save_language(task, args.save)
        result = {"task": task.name, "budget_steps": args.budget_steps, "demos": args.demos, "seed": args.seed,
                  "search": args.search or follower.config.search, "scores": scores.tolist(), "success": success.tolist(),
                  "meanings": list(task.meanings)}
        write_bytes_atomic(args.save / "scores.json", json.dumps(result, indent=1).encode())
        print(f"follower saved in {args.save}", file=out)
    figure = args.figure or (args.save / "follow.png" if args.save else Path(f"follow-{task.name}.png"))
    fig = Figure(figsize=(2.4 * min(5, task.n_instructions), 2.6 * int(np.ceil(task.n_instructions / 5))))
    axes = fig.subplots(int(np.ceil(task.n_instructions / 5)), min(5, task.n_instructions), squeeze=False)
    plots.draw_followed(axes, task, trajectories, scores, demos=demos)
    fig.tight_layout()
    figure.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    fig.savefig(buf, dpi=120, format=figure.suffix.lstrip(".") or "png")
    write_bytes_atomic(figure, buf.getvalue())
    print(f"figure: {figure}", file=out)
    if args.video:
        from goalmap.plots.animation import follow_frames, save_animation

        params = follower.policy_for(task.instructions, search=args.search, seed=args.seed)
        args.video.parent.mkdir(parents=True, exist_ok=True)
        save_animation(follow_frames(task, params), args.video)
        print(f"video: {args.video}", file=out)
    return 0


#: Subcommands: name -> (add its parser, run it). Further subcommands register here.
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
    p.add_argument("--seeds", nargs="+", type=int, default=None, help="seeds (default: the profile's)")
    p.add_argument("--jobs", type=_positive_int, default=None,
                   help="parallel runs (default: the core count; with --backend ray, the cluster's CPUs over "
                        "--cpus-per-run)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="where the runs execute: local worker processes (default), or one Ray task per run on "
                        "a Ray cluster (needs the [cluster] extra: pip install 'goalmap[cluster]')")
    p.add_argument("--address", default=None,
                   help="with --backend ray: the cluster to join (HOST:PORT, or auto; default: RAY_ADDRESS, "
                        "else a Ray instance started on this machine)")
    p.add_argument("--cpus-per-run", type=_positive_int, default=1,
                   help="with --backend ray: CPUs each run asks of the cluster, and its torch threads (default: 1)")
    p.add_argument("--results", default="results", help="results folder (default: results)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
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
                          address=args.address, cpus_per_run=args.cpus_per_run)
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

    from goalmap.experiments import experiment_names, report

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


COMMANDS = {
    "follow": (add_follow_parser, run_follow),
    "experiment": (add_experiment_parser, run_experiment),
    "report": (add_report_parser, run_report),
}


def build_parser() -> argparse.ArgumentParser:
    """The ``goalmap`` argument parser, one subparser per entry of :data:`COMMANDS`."""
    from goalmap.version import __version__

    parser = argparse.ArgumentParser(prog="goalmap",
                                     description="Mapping instructions to robot policies through goals.",
                                     epilog="run 'goalmap COMMAND --help' for a command's options and an example")
    parser.add_argument("--version", action="version", version=f"goalmap {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add, _ in COMMANDS.values():
        add(sub)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``goalmap`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command][1](args)
    except (ValueError, TypeError, ImportError) as exc:  # ImportError: an optional extra is missing
        print(f"goalmap {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
