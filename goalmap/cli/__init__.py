"""The ``goalmap`` command line.

``goalmap follow TASK --budget-steps N --demos K [--seed S] [--save DIR]``
explores the task's environment with the Goal Exploration Process, fits the
instruction follower on ``K`` demonstrations per instruction, follows every
instruction, prints a table of scores and writes a figure of the followed
trajectories; with ``--instruction-set english`` the instructions are
sentences (:mod:`goalmap.method.say`), and ``--load DIR --say "..."`` follows a
typed sentence with a saved English follower. Each subcommand lives in its
own ``add_*_parser`` / ``run_*`` pair, registered in :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import os  # noqa: F401  (tests patch os.access through it)
import sys

from goalmap.cli.args import FIGURE_SUFFIXES, check_output_dir, check_output_file  # noqa: F401
from goalmap.core.io import DiskFull
from goalmap.cli.experiment import add_experiment_parser, add_report_parser, plan_all, run_experiment, run_report
from goalmap.cli.follow import add_follow_parser, run_follow
from goalmap.cli.verify import add_verify_parser, run_verify

__all__ = ["COMMANDS", "build_parser", "main", "plan_all"]


#: Subcommands: name -> (add its parser, run it). Further subcommands register here.
COMMANDS = {
    "follow": (add_follow_parser, run_follow),
    "experiment": (add_experiment_parser, run_experiment),
    "report": (add_report_parser, run_report),
    "verify": (add_verify_parser, run_verify),
}


def build_parser() -> argparse.ArgumentParser:
    """The ``goalmap`` argument parser, one subparser per entry of :data:`COMMANDS`."""
    from goalmap.core.version import __version__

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
    except DiskFull as exc:  # one line, naming the folder and what was kept
        print(f"goalmap {args.command}: error: {exc.strerror}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM in a sweep (goalmap.experiments.runner): one line
        print(f"goalmap {args.command}: stopped; every result already written is kept, and the same command "
              f"resumes", file=sys.stderr)
        return 130
