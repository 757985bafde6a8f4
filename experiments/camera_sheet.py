"""The tactile camera's profiles side by side: ideal camera, real camera, pseudo-real finger.

    python experiments/camera_sheet.py [--out docs/img/camera_profiles.png]

One open-loop linear push in zone 3, its frame 60 (the stem pressed and sliding). Columns: the
reference (untouched membrane), the pressed frame, and their difference x4. Rows: the default
finger through the ``ideal`` camera (the renderer's image) and the ``real`` one (480 px sensor,
shot and read noise, MJPEG 75, LANCZOS to 64, optics; docs/tactile.md), then the held-out
``pseudo_real`` finger (its softer membrane, its own dots, camera mounting and LEDs, through
the real camera); the bottom row is ``real`` minus ``ideal`` x4 (what the camera adds) and the
pseudo-real finger minus the real camera's frame x4 (what the unit adds). Images at 4x,
nearest neighbour.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from strawpush.task.push import PushTask, TaskOptions

SCALE = 4
WHITE = (255, 255, 255)


def frames(camera: str, k: int = 60, unit: str = "nominal") -> tuple[np.ndarray, np.ndarray]:
    """(reference, frame ``k``) of zone 3's open-loop push through ``camera`` on finger
    ``unit``."""
    task = PushTask(TaskOptions(zone=3, seed=3, finger={"unit": unit}), camera=camera)
    img = task.observe().image
    while task.k < k:
        img = task.step(0.0).image
    return task.sensor.reference(), img


def _big(img: np.ndarray) -> np.ndarray:
    return cv2.resize(img, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_NEAREST)


def _diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.clip(4 * np.abs(a.astype(int) - b.astype(int)), 0, 255).astype(np.uint8)


def _label(img: np.ndarray, text: str) -> np.ndarray:
    bar = np.zeros((22, img.shape[1], 3), np.uint8)
    cv2.putText(bar, text, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, WHITE, 1, cv2.LINE_AA)
    return np.concatenate([bar, img], axis=0)


def sheet() -> np.ndarray:
    rows = []
    got = {cam: frames(cam) for cam in ("ideal", "real")}
    got["pseudo-real"] = frames("ideal", unit="pseudo_real")  # its own camera: real
    for cam, (ref, img) in got.items():
        cells = [
            _label(_big(ref), f"{cam}: reference"),
            _label(_big(img), f"{cam}: frame 60, pressed"),
            _label(_big(_diff(img, ref)), f"{cam}: |frame - reference| x4"),
        ]
        rows.append(np.concatenate(cells, axis=1))
    (ri, ii), (rr, ir), (_, ip) = got["ideal"], got["real"], got["pseudo-real"]
    cells = [
        _label(_big(_diff(rr, ri)), "|real - ideal| x4: reference"),
        _label(_big(_diff(ir, ii)), "|real - ideal| x4: frame 60"),
        _label(_big(_diff(ip, ir)), "|pseudo-real - real| x4: fr. 60"),
    ]
    rows.append(np.concatenate(cells, axis=1))
    return np.concatenate(rows, axis=0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("docs/img/camera_profiles.png"))
    out = ap.parse_args().out
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), sheet())
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
