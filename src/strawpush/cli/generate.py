"""``strawpush generate clm|push``: the synthetic datasets."""

from __future__ import annotations

import argparse
from pathlib import Path

from strawpush.cli.common import (
    FINGER_FLAGS,
    add_config_flags,
    add_parallel_arguments,
    argument_type,
    backend_of,
    config_from_args,
)
from strawpush.collect import generate_clm, generate_push
from strawpush.collect.clm_plan import ClmConfig
from strawpush.collect.generate_push import DEFAULT_EPISODES, GeneratorConfig
from strawpush.core.config import parse_set
from strawpush.task.finger import Finger

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    gen = sub.add_parser("generate", help="generate synthetic datasets (clm | push)")
    gsub = gen.add_subparsers(dest="what", required=True, metavar="WHAT")
    c = gsub.add_parser("clm", help="CLM calibration set: a rod pressed on the fixed finger")
    add_clm_arguments(c)
    c.set_defaults(handler=run_clm)
    p = gsub.add_parser("push", help="pushing episodes: linear, circular and planner-like pushes")
    add_push_arguments(p)
    p.set_defaults(handler=run_push_generator)


# --- generate push ------------------------------------------------------------------------------
#: ``--mix``: the trajectory kinds' weights, in the one ``KEY=VALUE`` grammar
MIX_FORM = "linear=0.35,circular=0.35,planner=0.3"


def add_push_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="dataset folder (created or resumed)")
    p.add_argument(
        "--episodes",
        type=int,
        default=DEFAULT_EPISODES,
        help=f"number of episodes (default {DEFAULT_EPISODES}, the paper's size)",
    )
    add_parallel_arguments(p, "episodes")
    p.add_argument(
        "--mix",
        type=argument_type(lambda s: parse_set(s.split(","), param="mix", form=MIX_FORM), "mix"),
        default=None,
        help=f"trajectory mix, e.g. {MIX_FORM} (default: that)",
    )
    # mix: --mix above; finger: its own fields' flags
    add_config_flags(p, GeneratorConfig, skip=("mix", "finger"), flags={"noise_std": "--noise"})
    add_config_flags(p, Finger, flags=FINGER_FLAGS)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _print_push_summary(s: dict, out: Path, backend: str) -> None:
    print(
        f"push dataset {out}: {s['total_done']}/{s['requested']} episodes done "
        f"({s['written']} now, {s['already_done']} before), {len(s['failed'])} dropped "
        f"(unstable physics), {s['untouched']} never touched the stem"
        + (f"; {s['redone']} corrupt file(s) redone" if s.get("redone") else "")
    )
    for p in s.get("corrupt_set_aside", [])[:10]:
        print(f"  damaged file set aside: {p}")
    for f in s["failed"][:10]:
        print(f"  dropped episode {f['index']:06d}: {f['reason']}")
    where = f"{s['workers']} Ray task slot(s)" if backend == "ray" else f"{s['workers']} worker(s)"
    print(
        f"throughput: {s['episodes_per_s']:.2f} episodes/s, {s['frames_per_s']:.0f} frames/s "
        f"with {where}, {s['wall_s']:.1f} s; "
        f"{s['bytes_per_frame']:.0f} bytes per frame on disk"
    )
    if s["written"]:
        print(
            f"scheduling: start-up {s['startup_s']:.1f} s, then {s['steady_episodes_per_s']:.2f} "
            f"episodes/s; overhead {s['overhead_ms']:.1f} ms per episode"
        )


def run_push_generator(args: argparse.Namespace) -> int:
    mix = {} if args.mix is None else {"mix": tuple(args.mix.items())}
    cfg = config_from_args(GeneratorConfig, args)
    cfg = cfg.replace(finger=config_from_args(Finger, args), **mix)
    backend, address = backend_of(args)
    try:
        s = generate_push.generate(
            args.out,
            args.episodes,
            cfg,
            workers=args.workers,
            progress=not args.no_progress,
            backend=backend,
            address=address,
        )
    except KeyboardInterrupt:
        print(
            f"interrupted: finished episodes in {args.out} are kept; re-run the same command "
            "to resume"
        )
        return 130
    _print_push_summary(s, args.out, backend)
    return 0


# --- generate clm -------------------------------------------------------------------------------
def add_clm_arguments(p: argparse.ArgumentParser) -> None:
    """The options: one per :class:`ClmConfig` field, its help, range and default read from
    the field (an error naming the field is printed with its flag)."""
    p.description = (
        "CLM calibration set: a rod pressed on the fixed finger at LOCATIONS points SPACING mm "
        "apart along the cone axis, on each face, at each penetration (default 10 x 5 x 3 = 150 "
        "samples, the paper's set). Re-running the same command resumes."
    )
    p.add_argument("--out", type=Path, required=True, help="dataset folder (created or resumed)")
    add_config_flags(p, ClmConfig, skip=("finger",), flags=CLM_FLAGS)
    add_config_flags(p, Finger, flags=FINGER_FLAGS)
    add_parallel_arguments(p, "shards")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


#: generate clm's flags drop their field's unit (``spacing_mm``: ``--spacing``, ``mounting_px``:
#: ``--mounting``; the unit is in the help), and noise_std is ``--noise`` as in generate push
CLM_FLAGS = {"noise_std": "--noise"} | {
    n: "--" + n.rsplit("_", 1)[0].replace("_", "-")
    for n in ClmConfig.field_names()
    if n.endswith(("_mm", "_deg", "_s", "_px"))
}


def _print_clm_summary(s: dict, backend: str) -> None:
    kib = s["bytes_per_sample"] / 1024.0
    where = f"{s['workers']} Ray task slot(s)" if backend == "ray" else f"{s['workers']} worker(s)"
    print(
        f"clm: {s['samples_new']} new samples in {s['shards_new']} shards "
        f"({s['shards_skipped']} finished shards kept) in {s['seconds']:.1f} s: "
        f"{s['samples_per_s']:.1f} samples/s with {where}"
        + (f"; {s['shards_redone']} corrupt shard(s) redone" if s.get("shards_redone") else "")
    )
    for p in s.get("corrupt_set_aside", [])[:10]:
        print(f"  clm: damaged file set aside: {p}")
    if s["shards_new"] and (backend == "ray" or s["workers"] > 1):
        print(
            f"clm: scheduling start-up {s['startup_s']:.1f} s, overhead "
            f"{s['overhead_ms']:.1f} ms per shard"
        )
    print(
        f"clm: {s['out']}: {s['samples_total']} samples in {s['shards_total']} shards, "
        f"{s['bytes_total'] / 1e6:.2f} MB, {kib:.1f} KiB per sample (tactile + reference image)"
    )
    if s["dropped_total"]:
        print(
            f"clm: {s['dropped_total']} samples dropped (unstable physics or no contact), listed "
            f"in {Path(s['out']) / 'meta' / 'failed.jsonl'}"
        )


def run_clm(args: argparse.Namespace) -> int:
    cfg = config_from_args(ClmConfig, args).replace(finger=config_from_args(Finger, args))
    backend, address = backend_of(args)
    s = generate_clm.generate(
        cfg,
        args.out,
        workers=args.workers,
        progress_bar=not args.no_progress,
        backend=backend,
        address=address,
    )
    _print_clm_summary(s, backend)
    return 0
