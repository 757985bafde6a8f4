"""``strawpush demo``: a quick Table I on the default scene and the shipped weights.

Two parts. First, for each requested contact zone, one bang-bang push with no residual
rotation (the open-loop baseline) is recorded for pictures. Then a quick Table I - single stem,
linear push, zones 1-3, open loop vs PD vs d-FPC with the shipped CLM and TFM, ``trials``
seeded trials each (``strawpush bench --tables I`` with fewer trials) - is run and printed.
The demo writes

* ``tactile_contact_sheet.png`` - tactile frames over the push (one row per zone) and, below each,
  the difference from the untouched reference image (amplified x4),
* ``stem_location.png`` - ground-truth stem location along the cone axis and contact force
  over time,
* ``summary.json`` - the figures printed at the end,
* ``bench/`` - the quick Table I: ``table.md``, ``results.json``, ``trials.csv``, ``plots/``.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from strawpush.bench.experiments import BenchConfig
from strawpush.bench.metrics import SLIP_THRESHOLD_NORM, max_displacement, slip_instances
from strawpush.bench.report import figure, markdown_table, ratio_table, save_figure
from strawpush.bench.run import run_bench
from strawpush.control.base import OpenLoop, run_push
from strawpush.core.delays import delay_from
from strawpush.core.files import make_dir, write_atomic, write_json_atomic
from strawpush.task.push import PushTask, TaskOptions

__all__ = ["PushRecord", "record_push", "run_demo"]


#: one push's arrays: t, location_mm, force, in_contact, ee_pose, twist, images, reference
PushRecord = dict[str, Any]


def record_push(options: TaskOptions) -> tuple[PushRecord, PushTask]:
    """Run one open-loop push through :func:`~strawpush.control.run_push` and record every
    frame."""
    task = PushTask(options)
    physics = task.physics
    wall0 = time.perf_counter()
    setup = dataclasses.replace(task.setup, truth=lambda: (physics.time, physics.contact_state()))
    log = run_push(setup, OpenLoop(), keep_images=True)
    wall = time.perf_counter() - wall0
    frames = log.truth[1:]  # the frames after each command
    contact = [c for _, c in frames]
    rec = dict(
        t=np.asarray([t for t, _ in frames]),
        location_mm=np.asarray([c.location_mm for c in contact]),
        force=np.asarray([c.force for c in contact]),
        in_contact=np.asarray([c.in_contact for c in contact]),
        ee_pose=log.ee_pose[1:],
        twist=log.twist[1:],
        images=log.tactile,
        reference=task.sensor.reference(),
        wall_s=wall,
    )
    return rec, task


def _label(img: np.ndarray, text: str) -> np.ndarray:
    out = img.copy()
    cv2.putText(out, text, (3, 11), cv2.FONT_HERSHEY_SIMPLEX, 0.33, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def contact_sheet(records: dict[int, PushRecord], n_cols: int = 8, scale: int = 3) -> np.ndarray:
    """Grid of tactile frames over each push, each labelled with its zone, time and the stem's
    location, and under each row their differences from the reference (x4, labelled)."""
    rows = []
    for zone, rec in records.items():
        imgs = rec["images"]
        idx = np.linspace(0, len(imgs) - 1, n_cols).round().astype(int)
        top, bot = [], []
        for i in idx:
            big = cv2.resize(imgs[i], None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
            t = 0.0 if i == 0 else rec["t"][i - 1]
            loc = np.nan if i == 0 else rec["location_mm"][i - 1]
            txt = f"z{zone} t={t:.2f}s" + ("" if np.isnan(loc) else f" {loc:.0f}mm")
            top.append(_label(big, txt))
            diff = cv2.absdiff(imgs[i], rec["reference"])
            diff = np.clip(diff.astype(np.int32) * 4, 0, 255).astype(np.uint8)
            big = cv2.resize(diff, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
            bot.append(_label(big, f"z{zone} |frame - reference| x4"))
        rows.append(np.concatenate(top, axis=1))
        rows.append(np.concatenate(bot, axis=1))
    return np.concatenate(rows, axis=0)


def location_plot(records: dict[int, PushRecord], finger_length_mm: float, path: Path) -> None:
    fig, (ax1, ax2) = figure(2, 1, figsize=(7, 5.5), sharex=True)
    for zone, rec in records.items():
        (line,) = ax1.plot(rec["t"], rec["location_mm"], label=f"zone {zone}")
        ax1.axhline(rec["reference_mm"], color=line.get_color(), ls=":", lw=1)
        ax2.plot(rec["t"], rec["force"], color=line.get_color())
    ax1.set_ylabel("stem location [mm from lens]")
    ax1.set_title(
        f"Open-loop push: stem slides along the finger (length {finger_length_mm:.0f} mm)"
    )
    ax1.legend(loc="best")
    ax1.grid(alpha=0.3)
    ax2.set_ylabel("contact force [N]")
    ax2.set_xlabel("time [s]")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)


def run_demo(
    out: Path,
    zones: list[int] | None = None,
    scene: str = "single",
    trajectory: str = "linear",
    seed: int = 0,
    trials: int = 2,
    controllers: list[str] | None = None,
    table: bool = True,
    delay: str | None = "lab",
) -> dict[str, Any]:
    """``delay``: the quick table's loop (default ``lab``, the loop the shipped weights were
    trained under; ``ideal``: no delays); the pictures' open-loop pushes have none."""
    zones = zones or [1, 2, 3]
    out = Path(out)
    names = controllers or ["open_loop", "pd", "dfpc"]
    # the quick table's configuration (trials bounded) and the output folder, before any push
    cfg = BenchConfig(
        controllers={c: {} for c in names}, trials=trials, seed=seed, delay=delay_from(delay)
    )
    make_dir(out, "out")
    records: dict[int, PushRecord] = {}
    summary: dict[str, Any] = {"scene": scene, "trajectory": trajectory, "zones": {}}
    finger_len = 0.0
    for zone in tqdm(zones, desc="pushes", unit="push"):
        rec, task = record_push(
            TaskOptions(trajectory=trajectory, scene=scene, zone=zone, seed=seed)
        )
        finger_len = task.finger_length_mm
        rec["reference_mm"] = task.reference_location_mm
        records[zone] = rec
        loc = rec["location_mm"]
        sim_t = float(rec["t"][-1] - rec["t"][0]) + task.control_dt
        summary["zones"][zone] = {
            "reference_mm": task.reference_location_mm,
            "final_location_mm": float(loc[np.isfinite(loc)][-1])
            if np.isfinite(loc).any()
            else None,
            "max_displacement_mm": max_displacement(loc),
            "max_displacement_frac": max_displacement(loc) / finger_len,
            "slips": slip_instances(loc / finger_len, SLIP_THRESHOLD_NORM),
            "max_force_N": float(np.max(rec["force"])),
            "contact_fraction": float(np.mean(rec["in_contact"])),
            "realtime_factor": sim_t / rec["wall_s"],
        }
    ok, png = cv2.imencode(".png", contact_sheet(records))
    if not ok:
        raise OSError(f"could not encode {out / 'tactile_contact_sheet.png'}")
    write_atomic(out / "tactile_contact_sheet.png", png.tobytes())
    location_plot(records, finger_len, out / "stem_location.png")
    write_json_atomic(out / "summary.json", summary)
    print(
        f"\nstrawpush demo - open-loop {trajectory} push, {scene} scene "
        f"(finger length {finger_len:.0f} mm)"
    )
    print(
        f"{'zone':>4} {'start mm':>9} {'end mm':>8} {'max disp mm':>12} {'% length':>9} "
        f"{'slips':>6} {'max F [N]':>10} {'x realtime':>11}"
    )
    for zone, z in summary["zones"].items():
        end = z["final_location_mm"]
        print(
            f"{zone:>4} {z['reference_mm']:>9.1f} {end if end is not None else float('nan'):>8.1f} "
            f"{z['max_displacement_mm']:>12.1f} {100 * z['max_displacement_frac']:>8.0f}% "
            f"{z['slips']:>6d} {z['max_force_N']:>10.2f} {z['realtime_factor']:>11.1f}"
        )
    print(
        f"wrote {out / 'tactile_contact_sheet.png'}, {out / 'stem_location.png'}, "
        f"{out / 'summary.json'}"
    )
    if table:
        summary["table_I"] = _quick_table(out, cfg, zones, names, trials, delay)
        write_json_atomic(out / "summary.json", summary)
    return summary


def _quick_table(
    out: Path, cfg: BenchConfig, zones: list[int], names: list[str], trials: int, delay: str | None
) -> dict[str, Any]:
    """Run and print the quick Table I into ``out/bench``; its rows and ratios."""
    print(
        f"\nquick Table I: single stem, linear push, zones {zones}, "
        f"{', '.join(names)}, {trials} trial(s) each, loop {cfg.delay_config.name} "
        f"(strawpush bench --tables I --trials {trials} --delay {delay or 'ideal'})"
    )
    res = run_bench(out / "bench", cfg, tables=["I"], zones=zones, quiet=True)
    print(markdown_table(res["rows"], "gt"))
    print("\n" + ratio_table(res["ratios_gt"], res["comparisons_gt"]))
    print(f"wrote {out / 'bench'}/table.md, results.json, trials.csv, plots/")
    return {"rows": res["rows"], "ratios": res["ratios_gt"]}
