"""The marker tracker at work: the dots it finds and how far they moved, ideal vs real camera.

    python experiments/marker_sheet.py [--out docs/img/marker_flow.png]

One open-loop linear push in zone 3 (the default finger), its frame 60 (the stem pressed and
sliding), as the ``ideal`` and the ``real`` camera deliver it. Each panel is the frame at 8x with
the tracked markers (:class:`strawpush.sim.markers.MarkerTracker`): a green circle at each
marker's rest position and a red arrow to where it is now, drawn 4x its length. The title of each
panel says the camera, the frame and the markers' largest and median displacement.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np
from camera_sheet import frames  # the same push and frame as the camera sheet

from strawpush.sim.markers import MarkerTracker

SCALE = 8
ARROW = 4.0


def panel(camera: str) -> np.ndarray:
    ref, img = frames(camera)
    tracker = MarkerTracker(ref)
    d = tracker.displacements(img)
    big = cv2.resize(img, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_NEAREST)
    for (u, v), (du, dv) in zip(tracker.rest.tolist(), d.tolist(), strict=True):
        p0 = (round((u + 0.5) * SCALE), round((v + 0.5) * SCALE))
        p1 = (round((u + 0.5 + ARROW * du) * SCALE), round((v + 0.5 + ARROW * dv) * SCALE))
        cv2.circle(big, p0, 3, (0, 200, 0), 1, cv2.LINE_AA)
        if du * du + dv * dv > 0.01:
            cv2.arrowedLine(big, p0, p1, (0, 0, 255), 2, cv2.LINE_AA, tipLength=0.25)
    n = np.linalg.norm(d, axis=1)
    bar = np.zeros((46, big.shape[1], 3), np.uint8)
    lines = (
        f"{camera} camera, zone 3 open-loop push, frame 60: {tracker.n_markers} markers",
        f"|displacement| max {n.max():.2f} px, median {np.median(n):.2f} px (arrows x{ARROW:g})",
    )
    for i, text in enumerate(lines):
        cv2.putText(bar, text, (6, 18 + 20 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255,) * 3, 1, 16)
    return np.concatenate([bar, big], axis=0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("docs/img/marker_flow.png"))
    out = ap.parse_args().out
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), np.concatenate([panel("ideal"), panel("real")], axis=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
