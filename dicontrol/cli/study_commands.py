"""`dic study FILE.yaml`: its options, and the call into dicontrol.studies."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from dicontrol.common.errors import DicError
from dicontrol.common.exit_codes import MISSED, STOPPED
from dicontrol.config.command_defaults import STUDY_VERIFIED as VERIFY_DISTRIBUTED
from dicontrol.options.command_parser import CommandParser


def add_study(sub: Any) -> None:
    """`dic study` under ``sub``, the command line's subparsers."""
    p = sub.add_parser(
        "study",
        help="run a grid of experiment points (a study file's axes × seeds) on a Dask "
        "cluster: the table, the figures, theory beside measurement; resumable",
    )
    p.add_argument("file", type=Path, metavar="FILE.yaml", help="the study (docs/studies.md)")
    p.add_argument(
        "--out", type=Path, help="its folder: results.csv, study.md, figures/, points/ (default out/study/FILE's name)"
    )
    p.add_argument(
        "--jobs",
        type=int,
        metavar="N",
        help="worker processes of the local cluster (default: the cores this process may use)",
    )
    p.add_argument(
        "--cluster",
        metavar="ADDRESS",
        help="a running Dask scheduler, tcp://HOST:PORT, whose workers run the points instead (docs/studies.md)",
    )
    p.add_argument(
        "--distributed",
        action="store_true",
        help="run every point as real processes on a Zenoh router on loopback, not in one process",
    )
    p.add_argument(
        "--verify-distributed",
        type=int,
        default=VERIFY_DISTRIBUTED,
        metavar="K",
        help="then run K of the points, drawn at random, again over real processes and compare their "
        f"metrics bit for bit; the study fails if one differs (default {VERIFY_DISTRIBUTED}; 0: "
        "none)",
    )
    p.set_defaults(func=cmd_study)


def cmd_study(args: argparse.Namespace) -> int:
    from dicontrol.studies.run_study import run_study

    if args.jobs is not None and args.jobs < 1:
        raise DicError(f"--jobs must be at least 1, got {args.jobs}")
    if args.verify_distributed < 0:
        raise DicError(f"--verify-distributed must be 0 or more, got {args.verify_distributed}")
    if args.jobs is not None and args.cluster is not None:
        raise DicError("--jobs sizes the local cluster; with --cluster the cluster's own workers run the points")
    out = args.out if args.out is not None else Path("out/study") / args.file.stem
    outcome = run_study(
        args.file,
        out,
        jobs=args.jobs,
        cluster=args.cluster,
        distributed=args.distributed,
        verify_distributed=args.verify_distributed,
    )
    print(outcome.summary())
    if outcome.interrupted:
        print("dic study: stopped by Ctrl-C", file=sys.stderr)
        return STOPPED
    if not outcome.passed:
        print("dic study: a point ran over real processes did not give its in-process metrics", file=sys.stderr)
        return MISSED
    return 0


def add_study_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic study`."""
    add_study(sub)
