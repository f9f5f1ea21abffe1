"""What the command line checks of its arguments before any compute: numbers, points, output files and folders."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from goalmap.core.checks import check_seed

__all__ = ["FIGURE_SUFFIXES", "check_output_dir", "check_output_file", "points_arg", "positive_int", "seed_arg"]


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def seed_arg(text: str) -> int:
    """A seed on the command line: an integer in ``[0, 2**32)`` (:func:`goalmap.core.checks.check_seed`)."""
    try:
        return check_seed(int(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer seed in [0, 2**32), got {text!r}") from None


#: Figure formats ``--figure`` accepts (Matplotlib's Agg and vector backends).
FIGURE_SUFFIXES = (".png", ".svg", ".pdf", ".jpg", ".jpeg")


def check_output_dir(path: Path | None, flag: str, *, follower: bool = False, overwrite: bool = False) -> None:
    """Refuse, before any compute, an output folder that cannot be written.

    ``path`` must be a folder or not exist yet, with a writable folder above
    it; with ``follower``, a folder holding other files than a saved follower
    is refused too (a save replaces the folder whole), and so is one holding a
    saved follower unless ``overwrite`` (``--overwrite``).
    """
    if path is None:
        return
    if path.exists() and not path.is_dir():
        raise ValueError(f"{flag} {str(path)!r} is a file, not a folder")
    if follower and path.is_dir() and any(path.iterdir()) and not (path / "follower.json").is_file():
        raise ValueError(f"{flag} {str(path)!r} holds files that are not a saved follower: give a new or empty folder")
    if follower and not overwrite and (path / "follower.json").is_file():
        raise ValueError(f"{flag} {str(path)!r} holds a saved follower already: give --overwrite to replace it, "
                         f"or a new folder")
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


def points_arg(text: str) -> list:
    try:
        points = json.loads(text)
    except json.JSONDecodeError:
        raise argparse.ArgumentTypeError(f"expected a JSON list of [x, y] points, got {text!r}") from None
    return points  # checked as a layout by make_task (goalmap.envs.layouts.validate_layout)
