"""``goalmap follow``: the method on one task (:func:`goalmap.method.pipeline.follow_task`), its table, figure
and video; ``--load DIR`` follows with a saved follower, ``--say`` a typed sentence (:mod:`goalmap.method.say`)."""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

import numpy as np

from goalmap.cli.args import check_output_dir, check_output_file, points_arg, positive_int, seed_arg
from goalmap.core.tables import text_table
from goalmap.envs import optional_task_names, split_task_name, task_names


def video_path(video: Path | None, folder: Path | None, task_name: str) -> Path | None:
    """Where ``--video`` writes: the path given, or for ``--video`` alone ``follow.gif`` in ``folder`` (the
    follower's, from ``--save`` or ``--load``), else ``follow-TASK.gif`` in the current folder."""
    if video is not DEFAULT_VIDEO:
        return video
    return folder / DEFAULT_VIDEO.name if folder is not None else Path(f"follow-{task_name}.gif")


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
    names = (*task_names(), *(t for t in optional_task_names() if t not in task_names()))  # PointMaze's: on demand
    p.add_argument("task", choices=names, metavar="TASK", help=f"one of {', '.join(names)}")
    p.add_argument("--budget-steps", type=positive_int, default=None,
                   help="environment steps of the exploration (GEP); required unless --load")
    p.add_argument("--demos", type=positive_int, default=None,
                   help="demonstrations per instruction; required unless --load")
    p.add_argument("--instruction-set", choices=("onehot", "english"), default="onehot",
                   help="the instructions: one-hot codes (default), or English sentences (the [language] extra, "
                        "pip install -e '.[language]': Dist_phi trained on demonstrations labelled with the training "
                        "sentences)")
    p.add_argument("--load", type=Path, default=None, metavar="DIR",
                   help="follow with the follower saved in DIR (no exploration, no fit)")
    p.add_argument("--say", action="append", default=None, metavar="SENTENCE",
                   help="follow this typed English sentence (repeatable; '-' reads one sentence per line from "
                        "standard input, the sentence model loaded once for all): prints its confidence, then the "
                        "goal, the buffer entry and, when known, the score against the instruction it was meant as; "
                        "or why it was refused")
    p.add_argument("--min-confidence", type=unit_interval, default=None, metavar="C",
                   help="with --say: refuse (do not move for) a sentence whose confidence is below C, in [0, 1] "
                        "(default 0.05: less typical than 95%% of held-out sentences; 0: never on confidence)")
    p.add_argument("--seed", type=seed_arg, default=0, help="seed of every random draw, in [0, 2**32) (default 0)")
    p.add_argument("--search", choices=("cem", "enumerate"), default=None,
                   help="goal search: CEM then the nearest buffer goal, or enumeration (default: the task's "
                        "kind's, CEM on goal tasks and enumeration on trajectory tasks)")
    p.add_argument("--targets", type=points_arg, default=None,
                   help='target layout as JSON, e.g. "[[-0.5, 0.5], [0.5, 0.5]]" (default: the task\'s)')
    p.add_argument("--waypoints", type=points_arg, default=None, help="waypoint layout as JSON (trajectory tasks)")
    p.add_argument("--save", type=Path, default=None, metavar="DIR",
                   help="save the follower, the scores and the figure in DIR (a new or empty folder, or one "
                        "holding a saved follower with --overwrite)")
    p.add_argument("--overwrite", action="store_true",
                   help="let --save replace the follower saved in DIR (refused otherwise)")
    p.add_argument("--figure", type=Path, default=None, metavar="PATH",
                   help="where to write the figure (default DIR/follow.png with --save, else follow-TASK.png; "
                        "with --load, only when given)")
    p.add_argument("--video", type=Path, nargs="?", const=DEFAULT_VIDEO, default=None, metavar="FILE",
                   help="also write an animation of every instruction followed (.gif or .webp): the Reacher "
                        "rendered by MuJoCo, MassPoint in its arena; FILE is taken as given (relative to the "
                        "current folder), and --video alone writes follow.gif beside the follower (DIR of "
                        "--save or --load, else follow-TASK.gif here)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


#: The most instructions ``goalmap follow`` draws a figure for (one panel each).
FIGURE_PANELS = 25
#: What ``--video`` alone stands for: ``follow.gif`` beside the follower (:func:`video_path`).
DEFAULT_VIDEO = Path("follow.gif")


def unit_interval(text: str) -> float:
    """A number in ``[0, 1]`` (for argparse)."""
    import argparse

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 1], got {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 1], got {text!r}")
    return value


def _sentences(said, stdin=None):
    """The sentences of ``--say`` flags, ``-`` read as the non-empty lines of ``stdin`` (default: sys.stdin)."""
    import sys

    for s in said:
        if s == "-":
            yield from (line.strip() for line in (stdin or sys.stdin) if line.strip())
        else:
            yield s


def _say(follower, task, sentences, args, out) -> None:
    from goalmap.method.say import describe, say

    for sentence in _sentences(sentences):
        said = say(follower, task, sentence, search=args.search, seed=args.seed,
                   min_confidence=getattr(args, "min_confidence", None))
        for line in describe(task, said):
            print(line, file=out, flush=True)


def print_scores(task, scores, out) -> None:
    """The table of every instruction's target, score and success, then the mean and the threshold."""
    success = task.success(scores)
    rows = []
    for k in range(task.n_instructions):
        _, tgt = task.instruction_points([k])
        rows.append([task.meanings[k], f"({tgt[0, 0]:+.3f}, {tgt[0, 1]:+.3f})", f"{scores[k]:.4f}",
                     "yes" if success[k] else "no"])
    print(text_table(["instruction", "target", "score", "success"], rows), file=out)
    print(f"mean score {scores.mean():.4f}, success {success.mean():.0%} "
          f"(success: a score at most the threshold {task.success_threshold})", file=out)


def write_outputs(task, follower, trajectories, scores, *, demos, figure, video, args, out) -> None:
    """The figure of the followed trajectories (``figure``, unless ``None``) and the animation (``video``)."""
    if figure is None and video is None:
        return
    if task.n_instructions > FIGURE_PANELS:
        print(f"figure and video: not drawn for {task.n_instructions} instructions (one panel each, at most "
              f"{FIGURE_PANELS}); the table lists them all", file=out)
        return
    if figure is not None:
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib.figure import Figure

        from goalmap import plots
        from goalmap.core.io import write_bytes_atomic

        fig = Figure(figsize=plots.followed_figsize(task), layout="constrained")
        axes = fig.subplots(int(np.ceil(task.n_instructions / 5)), min(5, task.n_instructions), squeeze=False)
        plots.draw_followed(axes, task, trajectories, scores, demos=demos, legend=True)
        figure.parent.mkdir(parents=True, exist_ok=True)
        buf = io.BytesIO()
        fig.savefig(buf, dpi=120, format=figure.suffix.lstrip(".") or "png")
        write_bytes_atomic(figure, buf.getvalue())
        print(f"figure: {figure}", file=out)
    if video is not None:
        from goalmap.plots.animation import follow_frames, save_animation

        params = follower.policy_for(task.instructions, search=args.search, seed=args.seed)
        video.parent.mkdir(parents=True, exist_ok=True)
        save_animation(follow_frames(task, params, progress=not args.quiet), video)
        print(f"video: {video}", file=out)


def _saved_demos(folder: Path, task):
    """The demonstrations a saved follower was fitted on, drawn again from its ``scores.json`` (count and seed:
    every draw is seeded), or ``None`` when the folder does not say."""
    import json

    try:
        record = json.loads((folder / "scores.json").read_text())
        demos, seed = int(record["demos"]), int(record["seed"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return task.demonstrate(demos, seed=seed) if demos >= 1 else None


def run_follow_loaded(args, out) -> int:
    """``goalmap follow TASK --load DIR [--say S ...]``: a saved follower, no exploration and no fit."""
    from goalmap.method.follower import InstructionFollower
    from goalmap.method.say import LANGUAGE_FILE, load_task

    for flag, value in (("--budget-steps", args.budget_steps), ("--demos", args.demos), ("--save", args.save),
                        ("--targets", args.targets), ("--waypoints", args.waypoints)):
        if value is not None:
            raise ValueError(f"{flag} is not used with --load (the saved follower has its buffer and layout)")
    if args.overwrite:
        raise ValueError("--overwrite is not used with --load (it lets --save replace a saved follower)")
    if not args.load.is_dir():
        raise ValueError(f"--load {str(args.load)!r} is not a folder holding a saved follower")
    from goalmap.plots.animation import ANIMATION_SUFFIXES

    video = video_path(args.video, args.load, args.task)
    check_output_file(args.figure, "--figure")
    check_output_file(video, "--video", suffixes=ANIMATION_SUFFIXES)
    if args.say and (args.figure is not None or video is not None):
        raise ValueError("--figure and --video are not used with --say (they show every instruction followed)")
    follower = InstructionFollower.load(args.load, progress=not args.quiet)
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
                         waypoints=info.get("waypoints") if split_task_name(args.task)[1] == "traj" else None)
    print(f"{task.name}: follower loaded from {args.load} ({len(follower.buffer)} buffer entries, "
          f"{follower.code_dim}-D codes)", file=out)
    if args.say:
        _say(follower, task, args.say, args, out)
        return 0
    if english:  # load_task checked the task (its codes refitted here, equal up to rounding)
        scores, trajectories = follower.follow_codes(task, task.instructions, np.arange(task.n_instructions),
                                                     search=args.search, seed=args.seed)
    else:
        scores, trajectories = follower.follow(task, search=args.search, seed=args.seed)
    print_scores(task, scores, out)
    demos = _saved_demos(args.load, task) if args.figure is not None else None
    write_outputs(task, follower, trajectories, scores, demos=demos, figure=args.figure, video=video, args=args,
                  out=out)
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
    from goalmap.method.pipeline import follow_task
    from goalmap.plots.animation import ANIMATION_SUFFIXES
    from goalmap.tasks import make_task

    task = make_task(args.task, targets=args.targets, waypoints=args.waypoints,
                     instruction_set=args.instruction_set, seed=args.seed)
    # every output is checked before any compute (follow_task checks the memory)
    check_output_dir(args.save, "--save", follower=True, overwrite=args.overwrite)
    if args.overwrite and args.save is None:
        raise ValueError("--overwrite needs --save DIR (it lets the save replace the follower in DIR)")
    figure = args.figure or (args.save / "follow.png" if args.save else Path(f"follow-{task.name}.png"))
    video = video_path(args.video, args.save, task.name)
    check_output_file(figure, "--figure")
    check_output_file(video, "--video", suffixes=ANIMATION_SUFFIXES)
    run = follow_task(task, args.budget_steps, args.demos, seed=args.seed, search=args.search,
                      progress=not args.quiet)
    follower, buffer, scores = run.follower, run.buffer, run.scores
    print(f"{task.name}: {len(buffer)} policies from {buffer.steps} environment steps "
          f"({run.seconds['explore']:.1f} s), "
          f"follower fitted on {len(run.demos)} demonstrations ({run.seconds['fit']:.1f} s), "
          f"search={follower.config.search}", file=out)
    print_scores(task, scores, out)
    if run.splits is not None:
        print(text_table(["sentences", "count", "success", "mean score"],
                         [[k, v["n"], f"{v['success']:.0%}", f"{v['score']:.4f}"] for k, v in run.splits.items()]),
              file=out)
        if args.say:
            _say(follower, task, args.say, args, out)

    if args.save:  # saved before the figure is drawn: a failing figure cannot lose the follower
        run.save(args.save, budget_steps=args.budget_steps, seed=args.seed)
        print(f"follower saved in {args.save}", file=out)
    write_outputs(task, follower, run.trajectories, scores, demos=run.demos, figure=figure, video=video, args=args,
                  out=out)
    return 0
