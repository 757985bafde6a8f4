"""Sizes and statistics of a dataset folder: :func:`dataset_info`, its text and its figure.

:func:`dataset_info` reads only the small arrays (no images) and gives sizes, per-zone counts,
contact fraction and stem displacement (push) or location/penetration/force ranges and faces
(clm); :func:`format_info` is its text (``strawpush dataset info``, :mod:`strawpush.cli.dataset`)
and :func:`save_hist` draws its histograms.
"""

from __future__ import annotations

import contextlib
import io
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from strawpush.core.errors import DatasetError
from strawpush.core.files import write_atomic
from strawpush.data.item_checks import load_item
from strawpush.data.store import Dataset
from strawpush.data.validate import short_list
from strawpush.scene.finger import FingerGeometry, zone_of

__all__ = ["dataset_info", "format_info", "save_hist"]


def _summary(x: np.ndarray) -> dict | None:
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return None
    return {
        "min": float(x.min()),
        "median": float(np.median(x)),
        "p90": float(np.percentile(x, 90)),
        "max": float(x.max()),
    }


def _initial_zone(meta: dict, zone: np.ndarray, contact: np.ndarray) -> tuple[int, str]:
    v = meta.get("initial_zone")  # as generate_push and record write it
    if type(v) is int and 0 <= v <= 3:  # JSON: an int, not a bool
        return v, "attrs"
    idx = np.flatnonzero(contact)
    return (int(zone[idx[0]]) if len(idx) else 0), "first contact frame"


def dataset_info(root: Path | str) -> dict:
    """Sizes and statistics of a dataset, reading no images. Items that fail their checks
    (:func:`~strawpush.data.item_checks.load_item`) are skipped and listed under
    ``unreadable`` (run :func:`validate` for why)."""
    ds = Dataset.open(root)
    paths = ds.item_paths()
    item_bytes = sum(p.stat().st_size for p in paths)
    folder_bytes = sum(p.stat().st_size for p in ds.root.rglob("*") if p.is_file())
    out: dict[str, Any] = {
        "root": str(ds.root),
        "kind": ds.kind,
        "items": len(paths),
        "fps": ds.info.get("fps"),
        "bytes_items": item_bytes,
        "bytes_total": folder_bytes,
        "failed": None,
        "unreadable": [],
    }
    with contextlib.suppress(DatasetError):  # meta/failed.jsonl unreadable: validate says why
        out["failed"] = len(ds.failures())
    loaded: list[tuple[dict[str, np.ndarray], dict]] = []
    for p in paths:
        try:
            item = load_item(p, ds.kind, images=False)
        except DatasetError:
            out["unreadable"].append(p.relative_to(ds.root).as_posix())
            continue
        loaded.append((item.arrays, item.meta))
    first_key = "timestamp" if ds.kind == "push" else "location_mm"
    n = sum(len(a[first_key]) for a, _ in loaded)
    out["frames" if ds.kind == "push" else "samples"] = n
    out["bytes_per_frame" if ds.kind == "push" else "bytes_per_sample"] = (
        item_bytes / n if n else None
    )
    if ds.kind == "push":
        out.update(_push_info(loaded, out["fps"]))
    else:
        out.update(_clm_info(loaded))
    return out


def _push_info(loaded: list[tuple[dict[str, np.ndarray], dict]], fps: Any) -> dict:
    lengths = np.array([len(a["timestamp"]) for a, _ in loaded])
    ep_zone: Counter = Counter()
    zone_src: Counter = Counter()
    frames_zone = np.zeros(4, dtype=np.int64)
    disp: list[float] = []
    forces: list[np.ndarray] = []
    dts: list[np.ndarray] = []
    n_contact = 0
    for a, meta in loaded:
        contact = a["in_contact"].astype(bool)
        zone = a["zone"].astype(np.int64)
        z0, src = _initial_zone(meta, zone, contact)
        ep_zone[z0] += 1
        zone_src[src] += 1
        frames_zone += np.bincount(np.clip(zone, 0, 3), minlength=4)[:4]
        n_contact += int(contact.sum())
        s = a["stem_location_mm"].astype(np.float64)[contact]
        s = s[np.isfinite(s)]
        if len(s):
            disp.append(float(np.max(np.abs(s - s[0]))))
        forces.append(a["contact_force"][contact])
        if len(a["timestamp"]) > 1:
            dts.append(np.diff(a["timestamp"]))
    n = int(lengths.sum())
    dt = float(np.median(np.concatenate(dts))) if dts else None
    return {
        "episode_frames": _summary(lengths),
        "duration_s": n / fps if fps else None,  # fps: checked by Dataset.open
        "fps_timestamps": (1.0 / dt) if dt else None,
        "contact_fraction": n_contact / n if n else None,
        "episodes_per_zone": {str(z): int(ep_zone.get(z, 0)) for z in range(4)},
        "zone_source": dict(zone_src),
        "frames_per_zone": {str(z): int(frames_zone[z]) for z in range(4)},
        "episodes_with_contact": len(disp),
        "max_displacement_mm": _summary(np.array(disp)),
        "max_displacement_mm_per_episode": disp,
        "contact_force_N": _summary(np.concatenate(forces)) if forces else None,
    }


def _clm_info(loaded: list[tuple[dict[str, np.ndarray], dict]]) -> dict:
    def cat(k: str) -> np.ndarray:
        return (
            np.concatenate([a[k] for a, _ in loaded]).astype(np.float64) if loaded else np.zeros(0)
        )

    loc, pen, force, face = cat("location_mm"), cat("penetration_mm"), cat("force"), cat("face_deg")
    geom = FingerGeometry()
    zones = Counter(zone_of(geom, float(x) / 1000.0) for x in loc if np.isfinite(x))
    faces = Counter(round(float(x), 1) for x in face if np.isfinite(x))

    def rng(x: np.ndarray) -> list[float] | None:
        x = x[np.isfinite(x)]
        return [float(x.min()), float(x.max())] if len(x) else None

    return {
        "samples_per_shard": _summary(np.array([len(a["location_mm"]) for a, _ in loaded])),
        "location_mm_range": rng(loc),
        "membrane_mm": [geom.x_base * 1000.0, geom.x_tip * 1000.0],
        "penetration_mm_range": rng(pen),
        "force_N_range": rng(force),
        "force_N": _summary(force),
        "stiffness_N_per_m_range": rng(cat("membrane_stiffness")),
        # a shard attribute (sets made before it was recorded: None)
        "friction_range": rng(
            np.asarray([f for _, m in loaded for f in m.get("membrane_friction", [])], float)
        ),
        # each sample's printing and mounting (generate clm's print options; none: None)
        "print_ranges": _print_ranges([m.get("print") for _, m in loaded]),
        "samples_per_face_deg": {f"{k:g}": v for k, v in sorted(faces.items())},
        "samples_per_zone": {str(z): int(zones.get(z, 0)) for z in range(4)},
        "locations_mm": [float(x) for x in loc],
        "forces_N": [float(x) for x in force],
    }


def _print_ranges(prints: list[list[dict] | None]) -> dict[str, list[float]] | None:
    """[min, max] of each drawn printing field over the samples (the mounting's u and v
    apart); None when no shard records them."""
    rows = [d for shard in prints if shard for d in shard]
    if not rows:
        return None
    vals: dict[str, list[float]] = {}
    for d in rows:
        for k, v in d.items():
            if k == "mounting_px":
                vals.setdefault("mounting_u_px", []).append(float(v[0]))
                vals.setdefault("mounting_v_px", []).append(float(v[1]))
            elif k != "dot_seed":
                vals.setdefault(k, []).append(float(v))
    return {k: [min(v), max(v)] for k, v in sorted(vals.items())}


def _bytes(n: float | None) -> str:
    if n is None:
        return "-"
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if abs(n) < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return f"{n}"  # pragma: no cover


def _stat_line(s: dict | None, fmt: str = ".2f") -> str:
    if s is None:
        return "-"
    return " / ".join(f"{s[k]:{fmt}}" for k in ("min", "median", "p90", "max"))


def format_info(inf: dict) -> str:
    """The human-readable text of :func:`dataset_info`."""
    push = inf["kind"] == "push"
    what = "frames" if push else "samples"
    unit = "episodes" if push else "shards"
    per = inf.get("bytes_per_frame" if push else "bytes_per_sample")
    lines = [
        f"dataset {inf['root']}",
        f"  kind               {inf['kind']}",
        f"  {unit:<18} {inf['items']}"
        + (f"  (+{inf['failed']} dropped, see meta/failed.jsonl)" if inf["failed"] else ""),
        f"  {what:<18} {inf[what]}",
        f"  on disk            {_bytes(inf['bytes_items'])} in items ({inf['bytes_items']} "
        f"bytes), {_bytes(per)} per {what[:-1]}; folder {_bytes(inf['bytes_total'])}",
    ]
    if inf["unreadable"]:
        lines.append(
            f"  UNREADABLE         {len(inf['unreadable'])} item(s) skipped: "
            f"{short_list(inf['unreadable'], 5)} (run `strawpush dataset validate`)"
        )
    if push:
        fps = inf["fps"]
        ts = inf["fps_timestamps"]
        lines += [
            f"  fps                {fps}"
            + (f"  (timestamps: {ts:.2f})" if ts else "")
            + (f"; {inf['duration_s']:.1f} s in all" if inf["duration_s"] else ""),
            f"  frames/episode     {_stat_line(inf['episode_frames'], '.0f')}"
            "  (min/median/p90/max)",
            f"  contact fraction   {inf['contact_fraction']:.3f}"
            if inf["contact_fraction"] is not None
            else "  contact fraction   -",
            "  episodes per zone  "
            + "  ".join(
                f"{'none' if z == '0' else 'z' + z}: {c}"
                for z, c in inf["episodes_per_zone"].items()
            )
            + "  (initial contact zone; from "
            + ", ".join(f"{k} x{v}" for k, v in inf["zone_source"].items())
            + ")",
            "  frames per zone    "
            + "  ".join(f"z{z}: {c}" for z, c in inf["frames_per_zone"].items())
            + "  (zone key; z0 = no zone)",
            f"  max stem displacement per episode, mm (min/median/p90/max): "
            f"{_stat_line(inf['max_displacement_mm'])}  "
            f"({inf['episodes_with_contact']} episodes with contact)",
            f"  contact force N, in contact (min/median/p90/max): "
            f"{_stat_line(inf['contact_force_N'], '.3f')}",
        ]
    else:

        def r(x: list | None, fmt: str = ".2f") -> str:
            return "-" if x is None else f"{x[0]:{fmt}} .. {x[1]:{fmt}}"

        lines += [
            f"  samples/shard      {_stat_line(inf['samples_per_shard'], '.0f')}  "
            "(min/median/p90/max)",
            f"  location mm        {r(inf['location_mm_range'])}  (membrane "
            f"{r(inf['membrane_mm'], '.1f')})",
            f"  penetration mm     {r(inf['penetration_mm_range'])}",
            f"  force N            {r(inf['force_N_range'], '.3f')}  (median "
            + (f"{inf['force_N']['median']:.3f})" if inf["force_N"] else "-)"),
            f"  stiffness N/m      {r(inf['stiffness_N_per_m_range'], '.1f')}",
            f"  friction           {r(inf.get('friction_range'), '.3f')}",
            *(
                [
                    "  printing           "
                    + "  ".join(f"{k} {r(v, '.3f')}" for k, v in inf["print_ranges"].items())
                ]
                if inf.get("print_ranges")
                else []
            ),
            "  samples per face   "
            + "  ".join(f"{k} deg: {v}" for k, v in inf["samples_per_face_deg"].items()),
            "  samples per zone   "
            + "  ".join(
                f"{'off' if z == '0' else 'z' + z}: {c}" for z, c in inf["samples_per_zone"].items()
            ),
        ]
    return "\n".join(lines)


def save_hist(inf: dict, path: Path | str) -> Path:
    """Save the histogram figure of :func:`dataset_info` as PNG, atomically
    (:func:`~strawpush.core.files.write_atomic`)."""
    # matplotlib is heavy: loaded only when a figure is drawn. No pyplot: no global backend
    from matplotlib.figure import Figure  # Agg canvas, as above
    from matplotlib.ticker import MaxNLocator  # matplotlib: only when drawing, as above

    path = Path(path)
    push = inf["kind"] == "push"
    fig = Figure(figsize=(12, 3.6), dpi=100, layout="constrained")
    axs = fig.subplots(1, 3)
    zlabels = ["none", "1", "2", "3"] if push else ["off", "1", "2", "3"]
    if push:
        d = inf["max_displacement_mm_per_episode"]
        axs[0].hist(d, bins=max(5, min(40, len(d) // 3 or 1)), color="tab:blue")
        axs[0].set(
            xlabel="max |s - s0| per episode [mm]",
            ylabel="episodes",
            title=f"stem displacement ({len(d)} episodes with contact)",
        )
        axs[1].bar(zlabels, list(inf["episodes_per_zone"].values()), color="tab:green")
        axs[1].set(xlabel="initial contact zone", ylabel="episodes", title="episodes per zone")
        axs[2].bar(["0", "1", "2", "3"], list(inf["frames_per_zone"].values()), color="tab:orange")
        axs[2].set(xlabel="zone", ylabel="frames", title="frames per zone")
    else:
        loc, force = inf["locations_mm"], inf["forces_N"]
        axs[0].hist(loc, bins=40, color="tab:blue")
        for x in inf["membrane_mm"]:
            axs[0].axvline(x, color="k", lw=0.8, ls="--")
        axs[0].set(xlabel="location [mm from the lens]", ylabel="samples", title="locations")
        axs[1].hist(force, bins=40, color="tab:red")
        axs[1].set(xlabel="force [N]", ylabel="samples", title="forces")
        axs[2].bar(zlabels, list(inf["samples_per_zone"].values()), color="tab:green")
        axs[2].set(xlabel="zone", ylabel="samples", title="samples per zone")
    for ax in axs:
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    fig.suptitle(f"{inf['root']} ({inf['kind']}, {inf['items']} items)", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    write_atomic(path, buf.getvalue())
    return path
