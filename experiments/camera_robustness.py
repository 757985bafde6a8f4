"""Perception and control under the ideal and the real tactile camera, for a set of CLM weights.

    python experiments/camera_robustness.py OUT [--clm RUN_OR_PT] [--tfm RUN_OR_PT]
        [--cameras ideal real ideal,read_noise=3 ...] [--trials 2] [--seed 7] [--workers 2]
        [--controllers open_loop,pd,dfpc]

For each camera (each a ``--camera`` spec of ``strawpush bench``), two benchmarks of
Table I (``strawpush bench``, the given CLM and TFM, else the shipped ones):

* **perception**, open loop in the ``ideal`` loop (no delay, so each image is the frame it is
  compared with): the CLM's reading of every frame against the simulator's stem location, per
  contact zone - MAE over frames where both exist; frames the image check calls touched while
  the stem is not on the membrane ("false contact", the fraction of untouched frames); and the
  reading's frame-to-frame jitter, the std of the frame differences of its error (reading minus
  truth) over consecutive contact frames: the truth's own motion taken out, since an open-loop
  push never holds the stem still (fewer than 2 frames per trial move under 0.02 mm);
* **control**, the given controllers in the ``lab`` loop: the max stem displacement per zone.

It prints one Markdown table per part and writes ``OUT/summary.json``. The benchmarks' folders
(``OUT/<camera>_perception``, ``OUT/<camera>_control``) resume like any benchmark's.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from strawpush.bench.report import result_key


def _bench(out: Path, camera: str, delay: str, controllers: str, a: argparse.Namespace) -> Path:
    cmd = [sys.executable, "-m", "strawpush.cli", "bench", "--out", str(out), "--tables", "I",
           "--controllers", controllers, "--trials", str(a.trials), "--seed", str(a.seed),
           "--camera", camera, "--delay", delay, "--workers", str(a.workers),
           "--no-plots", "--no-progress"]  # fmt: skip
    for flag in ("clm", "tfm"):
        if getattr(a, flag):
            cmd += [f"--{flag}", getattr(a, flag)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return out


def _series(rec: dict) -> tuple[np.ndarray, np.ndarray]:
    s = rec["series"]
    gt = np.array([np.nan if v is None else v for v in s["gt_mm"]], float)
    cl = np.array([np.nan if v is None else v for v in s["clm_mm"]], float)
    return gt, cl


def perception(folder: Path) -> dict[int, dict[str, float]]:
    """Per zone: MAE [mm], false-contact fraction of untouched frames, jitter [mm]."""
    out = {}
    for zone in (1, 2, 3):
        errs, jit, false, untouched = [], [], 0, 0
        for p in sorted((folder / "trials").glob(f"I_single_linear_zone{zone}_open_loop_*.json")):
            gt, cl = _series(json.loads(p.read_text()))
            both = np.isfinite(gt) & np.isfinite(cl)
            errs.extend(np.abs(cl[both] - gt[both]))
            untouched += int(np.sum(~np.isfinite(gt)))
            false += int(np.sum(~np.isfinite(gt) & np.isfinite(cl)))
            pair = both[1:] & both[:-1]
            jit.extend(np.diff(cl - gt)[pair])
        out[zone] = {
            "mae_mm": float(np.mean(errs)),
            "false_contact": false / max(untouched, 1),
            "jitter_mm": float(np.std(jit)) if jit else float("nan"),
        }
    return out


def control(folder: Path) -> dict[str, dict[int, float]]:
    """Per controller and zone: the mean max stem displacement [mm] over the trials."""
    res = json.loads((folder / "results.json").read_text())
    out: dict[str, dict[int, float]] = {}
    for row in res["rows"]:
        if row["table"] == "I" and row["scene"] == "single" and row["trajectory"] == "linear":
            key = result_key("gt", "max_displacement_mm")
            out.setdefault(row["controller"], {})[int(row["zone"])] = float(row[key])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--clm", default=None, help="CLM weights (default: the shipped)")
    ap.add_argument("--tfm", default=None, help="TFM weights (default: the shipped)")
    ap.add_argument("--cameras", nargs="+", default=["ideal", "real"], help="--camera specs")
    ap.add_argument("--controllers", default="open_loop,pd,dfpc")
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    summary: dict = {"clm": a.clm or "shipped", "tfm": a.tfm or "shipped", "trials": a.trials}
    summary["seed"] = a.seed
    print(f"CLM: {summary['clm']}; TFM: {summary['tfm']}; Table I, {a.trials} trial(s) per zone")
    print(f"from seed {a.seed}\n")
    print("| camera | MAE z1 / z2 / z3 [mm] | false contact | jitter z1 / z2 / z3 [mm] |")
    print("|---|---|---|---|")
    for cam in a.cameras:
        tag = re.sub(r"[^A-Za-z0-9_.-]+", "_", cam)
        per = perception(_bench(a.out / f"{tag}_perception", cam, "ideal", "open_loop", a))
        ctl = control(_bench(a.out / f"{tag}_control", cam, "lab", a.controllers, a))
        summary[cam] = {"perception": per, "control": ctl}
        mae = " / ".join(f"{per[z]['mae_mm']:.2f}" for z in (1, 2, 3))
        fc = max(per[z]["false_contact"] for z in (1, 2, 3))
        jit = " / ".join(f"{per[z]['jitter_mm']:.3f}" for z in (1, 2, 3))
        print(f"| {cam} | {mae} | {100 * fc:.1f} % | {jit} |")
    print("\n| camera | " + " | ".join(f"{c} z1 / z2 / z3 [mm]" for c in a.controllers.split(","))
          + " |")  # fmt: skip
    print("|---|" + "---|" * len(a.controllers.split(",")))
    for cam in a.cameras:
        ctl = summary[cam]["control"]
        cells = [
            " / ".join(f"{ctl[c][z]:.2f}" for z in (1, 2, 3)) for c in a.controllers.split(",")
        ]
        print(f"| {cam} | " + " | ".join(cells) + " |")
    (a.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(f"\nwrote {a.out / 'summary.json'}")


if __name__ == "__main__":
    main()
