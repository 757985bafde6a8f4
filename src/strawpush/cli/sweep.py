"""``strawpush sweep pd|dfpc``: grid or random search over gains and scene settings."""

from __future__ import annotations

import argparse
from pathlib import Path

from strawpush.bench.experiments import BenchConfig
from strawpush.bench.report import METRICS
from strawpush.bench.sweep import run_sweep, sweep_points
from strawpush.cli.common import (
    add_parallel_arguments,
    argument_type,
    backend_of,
    check_seed,
    positive_int,
)
from strawpush.cli.common import tables as table_list
from strawpush.cli.common import zones as zone_list
from strawpush.control.registry import controller_entry
from strawpush.core.delays import delay_from
from strawpush.core.errors import ConfigError

__all__ = ["register", "run"]


def controller_entry_name(name: str) -> str:
    """``name`` if the registry resolves it (ConfigError otherwise)."""
    return controller_entry(name).name


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="grid/random search over controller gains and scene")
    p.add_argument(
        "controller",
        type=argument_type(controller_entry_name, "controller"),
        help="the controller to tune: pd, dfpc, or any registered name or module:Class of "
        "your own (its settings CTRL.KEY, if it has any, and scene.KEY)",
    )
    p.add_argument("--out", type=Path, default=Path("out/sweep"))
    p.add_argument("--grid", dest="grids", action="append", default=[], metavar="NAME=v1,v2,...")
    p.add_argument(
        "--random", dest="n_random", type=int, default=0, metavar="N", help="N random points"
    )
    p.add_argument(
        "--range", dest="ranges", action="append", default=[], metavar="NAME=lo:hi[:log]"
    )
    p.add_argument("--fix", dest="fixed", action="append", default=[], metavar="NAME=JSON")
    p.add_argument("--couple", action="append", default=[], metavar="NAME=OTHER*FACTOR")
    p.add_argument("--tables", type=table_list, default=["I"])
    p.add_argument("--zones", type=zone_list, default=[1, 2, 3])
    p.add_argument("--trials", type=positive_int, default=2)
    p.add_argument(
        "--seed", type=int, default=100, help="trial seed (default 100: not the benchmark's seed 0)"
    )
    p.add_argument("--objective", default="max_displacement_mm")
    p.add_argument(
        "--delay",
        default=None,
        metavar="PROFILE|KEY=VALUE,...",
        help="loop delay of every trial, as for bench (default: ideal)",
    )
    p.add_argument(
        "--variant",
        default=None,
        metavar="NAME|KEY=VALUE,...",
        help="scene variant of every trial, as for bench (default: nominal)",
    )
    p.add_argument("--clm", default=None)
    p.add_argument("--tfm", default=None)
    add_parallel_arguments(p, "trials")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(handler=run)


#: what ``--objective`` may rank by: a benchmark metric (the mean of its ground truth, gt_*)
OBJECTIVES = (*(k for k, _, _ in METRICS), "compute_ms_median")


def run(args: argparse.Namespace) -> int:
    check_seed(args.seed)
    if args.objective not in OBJECTIVES:
        raise ConfigError(
            f"objective must be one of {', '.join(OBJECTIVES)}, got {args.objective!r}",
            param="objective",
        )
    pts = sweep_points(
        args.grids, args.ranges, args.n_random, args.fixed, args.couple, seed=args.seed
    )
    base = BenchConfig(
        controllers={args.controller: {}},
        trials=args.trials,
        seed=args.seed,
        clm=args.clm,
        tfm=args.tfm,
        delay=delay_from(args.delay),
        variant=args.variant,
    )
    backend, address = backend_of(args)
    run_sweep(
        args.out,
        args.controller,
        pts,
        base,
        args.tables,
        args.zones,
        args.objective,
        args.workers,
        backend,
        address,
        progress=not args.no_progress,
    )
    return 0
