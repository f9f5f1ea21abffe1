"""``goalmap verify``: rerun committed results and compare (:mod:`goalmap.experiments.verify`)."""

from __future__ import annotations

import sys
from pathlib import Path

from goalmap.cli.args import positive_int, seed_arg


def add_verify_parser(sub) -> None:
    """``goalmap verify [--run ID ...] [--sample N] [--max-seconds S] [--seed S] [--results DIR]``."""
    p = sub.add_parser("verify", help="rerun committed results and compare them with their files",
                       description="Rerun a sample of the committed full-profile runs (chosen at random among "
                                   "those that took at most --max-seconds, or named with --run) from their own "
                                   "records, and compare: bit for bit on the CPU model that made them, within "
                                   "the tolerance on another.",
                       epilog="example: goalmap verify --sample 3 --max-seconds 5")
    p.add_argument("--run", nargs="+", default=None, metavar="ID", help="run ids to rerun (default: a sample)")
    p.add_argument("--sample", type=positive_int, default=3, help="runs to draw at random (default: 3)")
    p.add_argument("--max-seconds", type=float, default=30.0,
                   help="draw among runs that took at most this long (default: 30)")
    p.add_argument("--seed", type=seed_arg, default=0, help="seed of the draw (default: 0)")
    p.add_argument("--results", default="results", help="results folder (default: results)")
    p.add_argument("--record", type=Path, default=None, metavar="PATH",
                   help="also write the checks as JSON to PATH, with the code and machine they ran on")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run_verify(args, out=None) -> int:
    """Print one line per rerun run; exit 1 if any differs."""
    import numpy as np

    from goalmap.core.tables import text_table
    from goalmap.experiments.verify import TOLERANCE, candidates, verify

    out = sys.stdout if out is None else out
    results = Path(args.results)
    if not results.is_dir():
        raise ValueError(f"--results {args.results!r} is not a folder")
    if args.run:
        found = {p.stem: p for p in results.glob("*/*.json")}
        missing = [r for r in args.run if r not in found]
        if missing:
            raise ValueError(f"--run: no committed result {', '.join(missing)} under {results}")
        paths = [found[r] for r in args.run]
    else:
        pool = candidates(results, max_seconds=args.max_seconds)
        if not pool:
            raise ValueError(f"no committed full-profile result under {results} took at most --max-seconds "
                             f"{args.max_seconds:g}")
        rng = np.random.default_rng(args.seed)
        paths = [pool[i] for i in sorted(rng.choice(len(pool), min(args.sample, len(pool)), replace=False))]
    if args.record is not None:
        from goalmap.cli.args import check_output_file

        check_output_file(args.record, "--record", suffixes=(".json",))
    checks = verify(paths, progress=not args.quiet)
    if args.record is not None:
        from dataclasses import asdict

        from goalmap.core.io import write_json_atomic
        from goalmap.experiments.results import provenance

        write_json_atomic(args.record, {"checks": [asdict(c) for c in checks], "tolerance": TOLERANCE,
                                        "provenance": provenance()})
    number = lambda x: "" if x is None else f"{x:.2e}"  # noqa: E731
    rows = [[c.run_id, c.made_on, c.rerun_on, c.verdict + (f" ({c.why})" if c.why else ""), number(c.max_difference),
             number(c.max_instruction_difference), f"{c.seconds:.1f}"] for c in checks]
    print(text_table(["run", "made on", "rerun on", "verdict", "mean scores |diff|", "instructions |diff|",
                      "seconds"], rows), file=out)
    bad = [c for c in checks if c.verdict == "differs"]
    print(f"{len(checks) - len(bad)} of {len(checks)} agree (bit for bit on the CPU model that made them, within "
          f"{TOLERANCE:g} of every mean score on another)", file=out)
    return 1 if bad else 0
