"""``strawpush perf``: speed of tactile synthesis, the whole push per membrane model, the IK;
``strawpush latency``: one d-FPC step's inference time on one core."""

from __future__ import annotations

import argparse
from pathlib import Path

from strawpush.bench.latency_report import VARIANTS, format_table, parse_variants
from strawpush.bench.perf import DEFAULT_MEMBRANE, membrane_list, run_perf
from strawpush.cli.common import argument_type, bounded_int
from strawpush.core.files import check_out_file, refuse_inside, write_json_atomic
from strawpush.scene.config import MEMBRANE_MODELS

__all__ = ["register", "run", "run_latency_command"]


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
    _register_latency(sub)


def run(args: argparse.Namespace) -> int:
    check_out_file(args.json, "json")
    figures = run_perf(frames=args.frames, pushes=args.pushes, membranes=args.membrane)
    if args.json:
        write_json_atomic(args.json, figures)
        print(f"wrote {args.json}")
    return 0


def _register_latency(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "latency",
        help="d-FPC inference latency: TFM rollout + CLM, the location predictor, one core",
    )
    p.add_argument(
        "--tfm",
        default=None,
        metavar="RUN|PT|random",
        help="TFM run folder or checkpoint; default: the shipped weights if there, "
        "else random initialisation ('random' forces it)",
    )
    p.add_argument(
        "--clm",
        default=None,
        metavar="RUN|PT|random",
        help="CLM run folder or checkpoint; default as for --tfm",
    )
    p.add_argument(
        "--locpred",
        default=None,
        metavar="RUN|PT|random",
        help="location predictor run folder or checkpoint (the location variants); default as "
        "for --tfm",
    )
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1: one core)")
    p.add_argument("--repeats", type=int, default=200, help="timed steps per variant")
    p.add_argument("--warmup", type=int, default=20, help="untimed steps first")
    p.add_argument(
        "--variants",
        default=",".join(VARIANTS),
        help=f"comma-separated, from {','.join(VARIANTS)}, or 'all'",
    )
    p.add_argument("--json", type=Path, default=None, help="write the figures to this file")
    p.set_defaults(handler=run_latency_command)


def run_latency_command(args: argparse.Namespace) -> int:
    from strawpush.bench.latency import run_latency  # loads torch: not for `strawpush --help`

    # the figures may not overwrite the weights they time ('random' names no file)
    weights = [w for w in (args.tfm, args.clm, args.locpred) if w not in (None, "random")]
    refuse_inside(args.json, *weights, param="json")
    check_out_file(args.json, "json")
    res = run_latency(
        args.tfm,
        args.clm,
        parse_variants(args.variants),
        repeats=args.repeats,
        warmup=args.warmup,
        threads=args.threads,
        locpred=args.locpred,
    )
    loc = (
        f"; location predictor: {res['locpred']} ({res['locpred_parameters']} parameters)"
        if "locpred" in res
        else ""
    )
    print(
        f"TFM: {res['tfm']} ({res['tfm_parameters']} parameters); CLM: {res['clm']} "
        f"({res['clm_parameters']} parameters){loc}"
    )
    print(format_table(res))
    if args.json:
        write_json_atomic(args.json, res, indent=1)
    return 0
