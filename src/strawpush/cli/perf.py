"""``strawpush perf``: speed of tactile synthesis, the whole push per membrane model, the IK."""

from __future__ import annotations

import argparse
from pathlib import Path

from strawpush.bench.perf import DEFAULT_MEMBRANE, membrane_list, run_perf
from strawpush.cli.common import argument_type, bounded_int
from strawpush.core.files import check_out_file, write_json_atomic
from strawpush.scene.config import MEMBRANE_MODELS

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    b = sub.add_parser("perf", help="speed benchmarks: tactile synthesis, whole push, IK")
    frames, pushes = bounded_int(1_000_000, "frames"), bounded_int(1000, "pushes")
    b.add_argument("--frames", type=frames, default=3000, help="frames for tactile fps")
    b.add_argument("--pushes", type=pushes, default=3, help="pushes per scene/trajectory")
    b.add_argument(
        "--membrane",
        type=argument_type(membrane_list, "membrane"),
        default=MEMBRANE_MODELS,
        help=f"membrane models to time, comma list (default {','.join(MEMBRANE_MODELS)}); the "
        f"pushes alternate and the ratio to the default ({DEFAULT_MEMBRANE}) is printed",
    )
    b.add_argument("--json", type=Path, default=None, help="also write figures to this file")
    b.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    check_out_file(args.json, "json")
    figures = run_perf(frames=args.frames, pushes=args.pushes, membranes=args.membrane)
    if args.json:
        write_json_atomic(args.json, figures)
        print(f"wrote {args.json}")
    return 0
