"""``strawpush sweep pd|dfpc``: grid or random search over gains and scene settings;
``strawpush delay-sweep``: max displacement vs sensing delay for PD, d-FPC and the oracle."""

from __future__ import annotations

import argparse
from pathlib import Path

from strawpush.bench.delay_sweep import CONTROLLERS, parse_delays, run_delay_sweep
from strawpush.bench.experiments import BenchConfig
from strawpush.bench.sweep import OBJECTIVES, run_sweep, sweep_points
from strawpush.cli.common import (
    add_config_flags,
    add_loop_arguments,
    add_parallel_arguments,
    argument_type,
    backend_of,
    config_from_args,
    controllers,
    positive_int,
)
from strawpush.cli.common import tables as table_list
from strawpush.cli.common import zones as zone_list
from strawpush.control.registry import controller_entry
from strawpush.core.delays import delay_from
from strawpush.sim.camera import camera_from

__all__ = ["register", "run", "run_delay_sweep_command"]

#: a sweep's trials: 2 per case from seed 100, never the benchmark's own (5 from seed 0), so a
#: tuned setting is reported on trials it was not tuned on
SWEEP_TRIALS = BenchConfig(controllers={}, trials=2, seed=100)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="grid/random search over controller gains and scene")
    p.add_argument(
        "controller",
        type=argument_type(lambda name: controller_entry(name).name, "controller"),
        help="the controller to tune: pd, dfpc, or any registered name or module:Class of "
        "your own (its settings CTRL.KEY, if it has any, and scene.KEY)",
    )
    p.add_argument("--out", type=Path, default=Path("out/sweep"), help="output folder")
    p.add_argument(
        "--grid",
        dest="grids",
        action="append",
        default=[],
        metavar="NAME=v1,v2,...",
        help="a grid axis: CTRL.KEY or scene.KEY and its values (repeat for more axes; the "
        "points are every combination)",
    )
    p.add_argument(
        "--random",
        dest="n_random",
        type=int,
        default=0,
        metavar="N",
        help="N random points drawn from the --range axes instead of a grid",
    )
    p.add_argument(
        "--range",
        dest="ranges",
        action="append",
        default=[],
        metavar="NAME=lo:hi[:log]",
        help="a random-search axis: uniform in [lo, hi], or log-uniform with :log",
    )
    p.add_argument(
        "--fix",
        dest="fixed",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a setting held at VALUE at every point",
    )
    p.add_argument(
        "--couple",
        action="append",
        default=[],
        metavar="NAME=OTHER*FACTOR",
        help="a setting tied to another at every point, e.g. pd.kd=pd.kp*0.125",
    )
    p.add_argument("--tables", type=table_list, default=["I"], help="e.g. I,II")
    p.add_argument("--zones", type=zone_list, default=[1, 2, 3], help="contact zones, e.g. 1,3")
    p.add_argument(
        "--objective",
        default="max_displacement_mm",
        metavar="METRIC",
        help=f"what ranks the points (lower is better): {', '.join(OBJECTIVES)}",
    )
    add_loop_arguments(p)
    add_config_flags(p, SWEEP_TRIALS, ["trials", "seed", "variant", "clm", "tfm"])
    add_parallel_arguments(p, "trials")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=run)
    _register_delay_sweep(sub)


def run(args: argparse.Namespace) -> int:
    base = config_from_args(BenchConfig, args, SWEEP_TRIALS).replace(
        controllers={args.controller: {}},
        delay=delay_from(args.delay),
        camera=camera_from(args.camera),
    )
    pts = sweep_points(
        args.grids, args.ranges, args.n_random, args.fixed, args.couple, seed=base.seed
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


def _register_delay_sweep(sub: argparse._SubParsersAction) -> None:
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
        type=controllers,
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
    p.set_defaults(handler=run_delay_sweep_command)


def run_delay_sweep_command(args: argparse.Namespace) -> int:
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
