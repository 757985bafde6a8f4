"""``strawpush dataset validate|info|export``: check, summarise and export a dataset folder.

``validate`` prints one line per problem, the first bad item and a verdict, and exits 0 when the
dataset is valid (notes allowed), 1 when it has problems (:func:`strawpush.data.validate.validate`).
``info`` prints the sizes and statistics (:func:`strawpush.data.info.dataset_info`) and can save
their histograms. ``export`` writes a push dataset as a LeRobotDataset v3.0 or a Minari dataset
(:func:`strawpush.data.export.export_dataset`; docs/dataset.md, "Exporting").
"""

from __future__ import annotations

import argparse
from pathlib import Path

from strawpush.cli.common import check_outputs
from strawpush.core.files import write_json_atomic
from strawpush.data.export import FORMATS, MINARI_ID, export_dataset
from strawpush.data.info import dataset_info, format_info, save_hist
from strawpush.data.validate import validate

__all__ = ["export_main", "info_main", "register", "validate_main"]


def register(sub: argparse._SubParsersAction) -> None:
    ds = sub.add_parser("dataset", help="inspect and export datasets (validate | info | export)")
    dsub = ds.add_subparsers(dest="what", required=True, metavar="WHAT")
    v = dsub.add_parser("validate", help="check a dataset folder")
    v.add_argument("dir", type=Path, help="dataset folder (holds meta/info.json)")
    v.add_argument(
        "--quick",
        action="store_true",
        help="check metadata, kinds, indices, keys, shapes, dtypes, stored frames and checksums "
        "only (no values or ranges)",
    )
    v.add_argument(
        "--max-problems",
        type=int,
        default=100,
        metavar="N",
        help="print at most N problem lines (0: all; default 100)",
    )
    v.add_argument("--json", type=Path, default=None, help="also write the report to this file")
    v.set_defaults(handler=validate_main)
    i = dsub.add_parser("info", help="sizes and statistics of a dataset")
    i.add_argument("dir", type=Path, help="dataset folder (holds meta/info.json)")
    i.add_argument(
        "--hist",
        type=Path,
        default=None,
        metavar="PNG",
        help="save histograms (displacement or locations/forces) and per-zone counts here",
    )
    i.add_argument("--json", type=Path, default=None, help="also write the figures to this file")
    i.set_defaults(handler=info_main)
    e = dsub.add_parser(
        "export", help="write a push dataset as a LeRobotDataset v3.0 or a Minari dataset"
    )
    e.add_argument("dir", type=Path, help="push dataset folder (holds meta/info.json)")
    e.add_argument(
        "--format",
        choices=FORMATS,
        required=True,
        help="lerobot: LeRobotDataset v3.0 (parquet, PNG frames); minari: a Minari dataset of "
        "the strawpush/StemPush-v0 episodes",
    )
    e.add_argument(
        "--out",
        type=Path,
        required=True,
        help="new output folder (written to OUT.tmp, renamed when complete; an existing "
        "non-empty folder is refused)",
    )
    e.add_argument(
        "--minari-id",
        default=MINARI_ID,
        metavar="ID",
        help=f"the Minari dataset id, namespace/name-vN (default {MINARI_ID}); load it with "
        "MINARI_DATASETS_PATH=OUT and minari.load_dataset(ID)",
    )
    e.add_argument("--no-progress", action="store_true", help="no progress bar")
    e.set_defaults(handler=export_main)


def validate_main(args: argparse.Namespace) -> int:
    """Print one line per problem, the first bad item, a verdict; 0 valid, 1 problems."""
    check_outputs(args.dir, json=args.json)
    rep = validate(args.dir, quick=args.quick)
    unit = "episodes" if rep.kind == "push" else "shards" if rep.kind == "clm" else "items"
    what = "frames" if rep.kind == "push" else "samples"
    mode = " (quick: metadata, shapes and checksums; no value checks)" if rep.quick else ""
    print(f"validating {rep.root} ({rep.kind or 'unknown kind'}, {rep.items} {unit}){mode}")
    limit = args.max_problems if args.max_problems > 0 else len(rep.problems)
    for p in rep.problems[:limit]:
        print(p)
    if len(rep.problems) > limit:
        print(f"... and {len(rep.problems) - limit} more problems (--max-problems 0 shows all)")
    for p in rep.notes[: max(limit, 20)]:
        print(f"note: {p}")
    if len(rep.notes) > max(limit, 20):
        print(f"... and {len(rep.notes) - max(limit, 20)} more notes")
    fb = rep.first_bad_item
    if fb is not None:
        print(f"first bad item: {fb}")
    if rep.ok:
        notes = f" ({len(rep.notes)} notes)" if rep.notes else ""
        print(f"VALID: {rep.items} {unit}, {rep.frames} {what}, no problems{notes}")
    else:
        print(
            f"INVALID: {len(rep.problems)} problem(s); {len(rep.bad_items)} of {rep.items} "
            f"{unit} bad"
        )
    if args.json:
        write_json_atomic(Path(args.json), rep.to_json())
    return 0 if rep.ok else 1


def info_main(args: argparse.Namespace) -> int:
    check_outputs(args.dir, hist=args.hist, json=args.json)
    inf = dataset_info(args.dir)
    print(format_info(inf))
    if args.hist:
        print(f"wrote {save_hist(inf, args.hist)}")
    if args.json:
        write_json_atomic(Path(args.json), inf)
        print(f"wrote {args.json}")
    return 0


def export_main(args: argparse.Namespace) -> int:
    extra = {"dataset_id": args.minari_id} if args.format == "minari" else {}
    summary = export_dataset(
        args.dir, args.out, args.format, progress=not args.no_progress, **extra
    )
    what = f"{summary['frames']} frames" if "frames" in summary else f"{summary['steps']} steps"
    print(f"wrote {args.out} ({args.format}: {summary['episodes']} episodes, {what})")
    if args.format == "minari":
        print(
            f"load it with: MINARI_DATASETS_PATH={args.out} and "
            f"minari.load_dataset({summary['dataset_id']!r})"
        )
    return 0
