"""``strawpush generate clm|push``: the synthetic datasets."""

from __future__ import annotations

import argparse
from pathlib import Path

from strawpush.cli.common import add_finger_arguments, add_ray_argument, backend_of, finger_of_args
from strawpush.collect import generate_clm, generate_push
from strawpush.collect.clm_plan import ClmConfig
from strawpush.collect.generate_push import DEFAULT_EPISODES, GeneratorConfig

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
def _mix(s: str) -> dict[str, float]:
    out: dict[str, float] = {}
    try:
        for part in s.split(","):
            k, v = part.split("=")
            out[k.strip()] = float(v)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--mix must look like linear=0.35,circular=0.35,planner=0.3; got {s!r}"
        ) from None
    return out


def add_push_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="dataset folder (created or resumed)")
    p.add_argument(
        "--episodes",
        type=int,
        default=DEFAULT_EPISODES,
        help=f"number of episodes (default {DEFAULT_EPISODES}, the paper's size)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="parallel processes (default 1); with --ray: most episodes running at once "
        "(default: the cluster's CPUs)",
    )
    add_ray_argument(p, "episodes")
    p.add_argument("--seed", type=int, default=GeneratorConfig.seed)
    p.add_argument(
        "--mix",
        type=_mix,
        default=None,
        help="trajectory mix, e.g. linear=0.35,circular=0.35,planner=0.3",
    )
    p.add_argument("--cluster-fraction", type=float, default=GeneratorConfig.cluster_fraction)
    p.add_argument(
        "--minus-y-fraction",
        type=float,
        default=GeneratorConfig.minus_y_fraction,
        help="fraction of pushes along -y (mirrored finger mount)",
    )
    p.add_argument(
        "--residual-max",
        type=float,
        default=GeneratorConfig.residual_max,
        help="peak random residual wrist rotation rate [rad/s]",
    )
    p.add_argument(
        "--residual-fraction",
        type=float,
        default=GeneratorConfig.residual_fraction,
        help="fraction of episodes with a random residual rotation",
    )
    p.add_argument(
        "--no-randomize-scene",
        action="store_true",
        help="keep the default scene parameters and push profile",
    )
    p.add_argument(
        "--noise",
        type=float,
        default=GeneratorConfig.noise_std,
        dest="noise_std",
        metavar="NOISE",
        help="tactile pixel noise std [grey levels]",
    )
    p.add_argument(
        "--delay",
        default=GeneratorConfig.delay,
        metavar="PROFILE|KEY=VALUE,...",
        help="the simulated loop's delays while recording: a profile (ideal, lab) or fields, "
        "e.g. lab,compute_frames=4 (docs/delays.md; default: ideal)",
    )
    p.add_argument(
        "--camera",
        default=GeneratorConfig.camera,
        metavar="PROFILE[,KEY=VALUE,...]",
        help="the tactile camera: ideal (none) or real (480 px MJPEG, noise, optics; "
        "docs/tactile.md), optionally with CameraModel fields (default: ideal)",
    )
    add_finger_arguments(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def push_config_from_args(args: argparse.Namespace) -> GeneratorConfig:
    mix = GeneratorConfig.mix if args.mix is None else tuple(args.mix.items())
    return GeneratorConfig(
        seed=args.seed,
        mix=mix,
        cluster_fraction=args.cluster_fraction,
        minus_y_fraction=args.minus_y_fraction,
        residual_max=args.residual_max,
        residual_fraction=args.residual_fraction,
        randomize_scene=not args.no_randomize_scene,
        noise_std=args.noise_std,
        delay=args.delay,
        camera=args.camera,
        finger=finger_of_args(args),
    )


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
    cfg = push_config_from_args(args)
    backend, address = backend_of(args)
    try:
        s = generate_push.generate(
            args.out,
            args.episodes,
            cfg,
            workers=args.workers,
            progress=not args.quiet,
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
def _float_list(s: str) -> list[float]:
    """One token of a list option: a number or a comma list of numbers."""
    out = []
    for part in s.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            out.append(float(part))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected numbers, got {s!r}") from None
    return out


def add_clm_arguments(p: argparse.ArgumentParser) -> None:
    """The options; each ``dest`` is the :class:`ClmConfig` field it sets, so that an error
    naming the field is printed with the flag."""
    p.description = (
        "CLM calibration set: a rod pressed on the fixed finger at LOCATIONS points SPACING mm "
        "apart along the cone axis, on each face, at each penetration (default 10 x 5 x 3 = 150 "
        "samples, the paper's set). Re-running the same command resumes."
    )
    p.add_argument("--out", type=Path, required=True, help="dataset folder (created or resumed)")
    p.add_argument(
        "--locations", type=int, default=ClmConfig.locations, help="rod locations along the axis"
    )
    p.add_argument(
        "--spacing",
        type=float,
        default=ClmConfig.spacing_mm,
        dest="spacing_mm",
        metavar="SPACING",
        help="location spacing [mm]",
    )
    p.add_argument(
        "--faces",
        type=_float_list,
        nargs="+",
        default=None,
        dest="faces_deg",
        metavar="DEG",
        help="faces around the cone axis [deg], e.g. --faces -60 -30 0 30 60 (the default) or "
        "--faces=-60,0,60",
    )
    p.add_argument(
        "--penetrations",
        type=_float_list,
        nargs="+",
        default=None,
        dest="penetrations_mm",
        metavar="MM",
        help="rod penetrations [mm] (default 1 2 3)",
    )
    p.add_argument(
        "--random-angles",
        type=float,
        default=ClmConfig.random_angles_deg,
        dest="random_angles_deg",
        metavar="DEG",
        help="rod tilt drawn uniformly in +-DEG per sample (default 0: straight across)",
    )
    p.add_argument(
        "--stiffness-range",
        type=float,
        nargs=2,
        default=None,
        metavar=("LO", "HI"),
        help="membrane pin stiffness drawn uniformly in [LO, HI] N/m per sample (default: the "
        "scene's 60 N/m; above ~400 N/m the pins are unstable at the scene's 1/180 s timestep and "
        "such samples are dropped)",
    )
    _add_clm_run_arguments(p)


def _add_clm_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--noise",
        type=float,
        default=ClmConfig.noise_std,
        dest="noise_std",
        metavar="NOISE",
        help="pixel noise std [grey levels]",
    )
    p.add_argument(
        "--lighting",
        type=float,
        default=ClmConfig.lighting,
        metavar="FRAC",
        help="LED brightness jitter per sample, e.g. 0.2 = +-20%%",
    )
    p.add_argument(
        "--samples-per-shard",
        type=int,
        default=ClmConfig.samples_per_shard,
        help="samples per shard file",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="processes, each doing whole shards (default 1); with --ray: most shards running "
        "at once (default: the cluster's CPUs)",
    )
    add_ray_argument(p, "shards")
    p.add_argument("--seed", type=int, default=ClmConfig.seed)
    p.add_argument(
        "--rod-radius",
        type=float,
        default=ClmConfig.rod_radius_mm,
        dest="rod_radius_mm",
        metavar="ROD_RADIUS",
        help="rod radius [mm] (a stem is 1.2-2 mm)",
    )
    add_finger_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _flatten(v: list | None, default: tuple[float, ...]) -> tuple[float, ...]:
    if v is None:
        return default
    return tuple(x for token in v for x in (token if isinstance(token, list) else [token]))


def clm_config_from_args(args: argparse.Namespace) -> ClmConfig:
    sr = args.stiffness_range
    return ClmConfig(
        locations=args.locations,
        spacing_mm=args.spacing_mm,
        faces_deg=_flatten(args.faces_deg, ClmConfig.faces_deg),
        penetrations_mm=_flatten(args.penetrations_mm, ClmConfig.penetrations_mm),
        random_angles_deg=args.random_angles_deg,
        stiffness_range=tuple(sr) if sr is not None else None,
        noise_std=args.noise_std,
        lighting=args.lighting,
        samples_per_shard=args.samples_per_shard,
        seed=args.seed,
        rod_radius_mm=args.rod_radius_mm,
        finger=finger_of_args(args),
    )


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
    cfg = clm_config_from_args(args)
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
