"""``strawpush bench``: the paper's Tables I-III; ``strawpush demo``: a quick Table I (open loop,
PD, d-FPC) and tactile pictures."""

from __future__ import annotations

import argparse
from pathlib import Path

from strawpush.bench.demo import run_demo
from strawpush.bench.experiments import TABLES, BenchConfig, controller_list
from strawpush.bench.run import bench_config, run_bench
from strawpush.cli.common import (
    add_config_flags,
    add_loop_arguments,
    add_parallel_arguments,
    backend_of,
    check_outputs,
    config_from_args,
    controllers,
    positive_int,
)
from strawpush.cli.common import tables as table_list
from strawpush.cli.common import zones as zone_list
from strawpush.core.config import parse_set
from strawpush.core.files import write_atomic

__all__ = ["register", "run", "run_demo_command"]

#: the BenchConfig fields with flags of their own: --controllers, --set, --delay, --camera
_NOT_FLAGS = ("controllers", "scene", "delay", "camera")


def register(sub: argparse._SubParsersAction) -> None:
    _register_demo(sub)
    p = sub.add_parser("bench", help="the paper's Tables I-III: open loop vs PD vs d-FPC")
    p.add_argument("--out", type=Path, default=Path("out/bench"), help="output folder")
    p.add_argument("--tables", type=table_list, default=list(TABLES), help="e.g. I,II,III")
    p.add_argument(
        "--controllers",
        type=controllers,
        default=["open_loop", "pd", "dfpc"],
        help="comma list of controller names: open_loop, pd, dfpc, oracle_dfpc, oracle_frames (the "
        "oracles read the simulator's future: privileged, sim only), a registered name or "
        "module:Class of your own (docs/controllers.md)",
    )
    p.add_argument("--zones", type=zone_list, default=[1, 2, 3], help="contact zones, e.g. 1,2,3")
    p.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="CTRL.KEY=VALUE",
        help="controller setting, JSON value, e.g. pd.kp=20 or dfpc.kp=[1,1,...]; scene.KEY: a "
        "TaskOptions field for every trial, e.g. scene.membrane_model=shear, "
        "scene.tactile_style=dense",
    )
    add_loop_arguments(p)
    add_config_flags(p, BenchConfig, skip=_NOT_FLAGS)
    add_parallel_arguments(p, "trials")
    p.add_argument("--json", type=Path, default=None, help="also copy results.json here")
    p.add_argument("--csv", type=Path, default=None, help="also copy trials.csv here")
    p.add_argument("--no-plots", action="store_true", help="write no plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    # the copies go outside the benchmark folder, which is read on resume (OUT/trials/*.json)
    check_outputs(args.out, json=args.json, csv=args.csv)
    fields = config_from_args(BenchConfig, args).to_dict()
    for name in _NOT_FLAGS:
        fields.pop(name)
    cfg = bench_config(
        args.controllers,
        parse_set(args.settings, param="settings", form="CTRL.KEY=VALUE (e.g. pd.kp=12)"),
        delay=args.delay,
        camera=args.camera,
        **fields,
    )
    backend, address = backend_of(args)
    run_bench(
        args.out,
        cfg,
        tables=args.tables,
        zones=args.zones,
        workers=args.workers,
        backend=backend,
        address=address,
        progress=not args.no_progress,
        plots=not args.no_plots,
    )
    for src, dst in (("results.json", args.json), ("trials.csv", args.csv)):
        if dst:  # DatasetError naming dst when it cannot be written
            write_atomic(dst, (args.out / src).read_bytes())
    return 0


def _register_demo(sub: argparse._SubParsersAction) -> None:
    d = sub.add_parser("demo", help="quick Table I (open loop, PD, d-FPC) + tactile pictures")
    d.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder")
    d.add_argument("--zones", type=zone_list, default=[1, 2, 3], help="contact zones, e.g. 1,2,3")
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
    d.set_defaults(handler=run_demo_command)


def run_demo_command(args: argparse.Namespace) -> int:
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
