"""``strawpush demo``: a quick Table I (open loop, PD, d-FPC) and tactile pictures."""

from __future__ import annotations

import argparse
from pathlib import Path

from strawpush.bench.demo import run_demo
from strawpush.bench.experiments import controller_list
from strawpush.cli.common import positive_int, zones

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    d = sub.add_parser("demo", help="quick Table I (open loop, PD, d-FPC) + tactile pictures")
    d.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder")
    d.add_argument("--zones", type=zones, default=[1, 2, 3], help="contact zones, e.g. 1,2,3")
    d.add_argument(
        "--scene", choices=["single", "cluster"], default="single", help="one stem or the cluster"
    )
    d.add_argument(
        "--trajectory", choices=["linear", "circular"], default="linear", help="the reference push"
    )
    d.add_argument("--seed", type=int, default=0, help="seed of the trials' draws")
    d.add_argument("--trials", type=positive_int, default=2, help="trials per zone and controller")
    d.add_argument(
        "--controllers",
        default="open_loop,pd,dfpc",
        help="comma list of controller names (any that bench takes)",
    )
    d.add_argument(
        "--delay",
        default="lab",
        metavar="PROFILE|KEY=VALUE,...",
        help="the quick table's loop delay (default lab: the loop the shipped weights were "
        "trained under; ideal: none)",
    )
    d.add_argument("--no-table", action="store_true", help="only the open-loop pictures")
    d.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    run_demo(
        args.out,
        zones=args.zones,
        scene=args.scene,
        trajectory=args.trajectory,
        seed=args.seed,
        trials=args.trials,
        # checked when the demo runs: a ConfigError naming --controllers, exit code 2
        controllers=controller_list(args.controllers),
        table=not args.no_table,
        delay=args.delay,
    )
    return 0
