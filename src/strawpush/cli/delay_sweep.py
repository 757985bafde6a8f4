"""``strawpush delay-sweep``: max displacement vs sensing delay for PD, d-FPC and the oracle."""

from __future__ import annotations

import argparse
from pathlib import Path

from strawpush.bench.delay_sweep import CONTROLLERS, parse_delays, run_delay_sweep
from strawpush.bench.experiments import controller_list
from strawpush.cli.common import argument_type, positive_int

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "delay-sweep",
        help="max displacement vs sensing delay: PD, d-FPC and the privileged oracle",
        description="For each sensing delay (frames of 1/60 s) the benchmark's Table I zones 1-3 "
        "and Table II circular zone 3 run with PD, d-FPC and oracle_dfpc (same gains, on the "
        "first two frames after the action takes effect), open loop once; one resumable "
        "benchmark folder per point. See docs/results.md and docs/delays.md.",
    )
    p.add_argument(
        "--delays",
        type=argument_type(parse_delays, "delays"),
        default=list(range(0, 9)),
        help="sensing delays LO:HI in frames (default 0:8)",
    )
    p.add_argument(
        "--controllers",
        type=argument_type(controller_list, "controllers"),
        default=list(CONTROLLERS),
        help="comma list of controller names (a module:Class of your own too); d-FPC and the "
        "oracle run with the sweep's gains",
    )
    p.add_argument("--compute-frames", type=int, default=0, help="compute delay on top [frames]")
    p.add_argument("--trials", type=positive_int, default=2, help="trials per point")
    p.add_argument("--workers", type=positive_int, default=1, help="local worker processes")
    p.add_argument("--out", type=Path, default=Path("out/latency_sweep"), help="output folder")
    p.add_argument(
        "--img", type=Path, default=Path("out/latency_sweep/latency_sweep.png"), help="figure"
    )
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    md = run_delay_sweep(
        args.out,
        args.delays,
        args.img,
        compute_frames=args.compute_frames,
        trials=args.trials,
        workers=args.workers,
        controllers=args.controllers,
    )
    print(md)
    print(f"wrote {args.img}")
    return 0
