"""Contact sheet of the marker flow: tactile image, difference and dot displacements as arrows.

For the open-loop linear pushes of zones 1, 2 and 3, two fingers side by side: the ``shear``
membrane (``TaskOptions(finger={"membrane": "shear"})``, its own friction 0.3) seen through the
``dense`` dot pattern (``TactileStyle()``), and the ``pins`` membrane seen through the ``pins``
pattern (the old finger, ``TactileStyle.pins()``). Three frames per push (the same instants for
both fingers): loading (the first frame over 0.15 N), the frame of largest shear of the shear
membrane, and the push's last frame (the stem has slipped and the shear relaxed). Each frame has
three panels:

* the tactile image (analytic backend);
* |image - reference| x 4;
* the marker flow: the reference, dimmed, with one arrow per dot in view: the dot's displacement
  (``Physics.pin_displacement()`` interpolated to the dots, ``DotField.at_dots``) projected to the
  image through the lens's Jacobian and scaled by ``--scale`` (default x5: an arrow is five times
  the dot's image motion). Orange: the part along the pin's normal (the dent); cyan: the part in
  the membrane's tangent plane (its shear). The pins membrane's markers move along their normals
  only, so it has no cyan.

    MUJOCO_GL=egl python experiments/contact_sheet.py [--out docs/img/tactile_flow.png]

Runs ~5 s.
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np

from strawpush.sim.tactile import TactileRenderer, TactileStyle
from strawpush.task.push import PushTask, TaskOptions

UP = 3  # panel upscale
PANEL = 64 * UP
GAP, LEFT, TOP, FOOT = 6, 150, 58, 52
ORANGE, CYAN, WHITE, GREY = (40, 150, 255), (255, 220, 60), (235, 235, 235), (150, 150, 150)
FINGERS = (
    ("shear", TactileStyle(), "shear membrane", "dense dots (144)"),
    ("pins", TactileStyle.pins(), "pins membrane", "pins dots (70)"),
)
STAGES = ("loading", "largest shear", "end of push")


def push(zone: int, membrane: str) -> dict[str, np.ndarray]:
    """Per frame of an open-loop linear push: pin displacements, force, contact location, time."""
    task = PushTask(TaskOptions(zone=zone, finger={"membrane": membrane}))
    out: dict[str, list] = {"disp": [], "force": [], "loc": [], "t": []}
    while task.k < task.trajectory.n_steps:
        res = task.step(0.0)
        out["disp"].append(task.physics.pin_displacement())
        out["force"].append(res.contact.force)
        out["loc"].append(res.contact.location_mm)
        out["t"].append(task.physics.data.time)
    return {k: np.array(v) for k, v in out.items()}


def split(r: TactileRenderer, disp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A displacement field (n_pins, 3) at the dots: (normal part, tangential part) (n_dots, 3)."""
    d = r.dots.at_dots(disp)
    n = r.dots.normal
    normal = np.einsum("ij,ij->i", d, n)[:, None] * n
    return normal, d - normal


def image_motion(r: TactileRenderer, d: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Image motion (n_dots, 2) [px] of the dots at rest moved by ``d`` (n_dots, 3), to first
    order (the lens's Jacobian)."""
    rest = r.dots.rest
    return (r.lens.project(rest + eps * d) - r.lens.project(rest)) / eps


def big(img: np.ndarray) -> np.ndarray:
    return cv2.resize(img, (PANEL, PANEL), interpolation=cv2.INTER_NEAREST)


def flow_panel(r: TactileRenderer, disp: np.ndarray, scale: float) -> np.ndarray:
    """The dimmed reference with the dots' displacement arrows (x ``scale``)."""
    panel = (big(r.reference).astype(np.float32) * 0.45).astype(np.uint8)
    uv = r.lens.project(r.dots.rest)
    seen = np.all((uv >= 0) & (uv < r.style.size), axis=1)
    normal, shear = split(r, disp)
    for part, color in ((normal, ORANGE), (shear, CYAN)):
        arrow = scale * image_motion(r, part)
        for p, a in zip(uv[seen], arrow[seen], strict=True):
            if np.hypot(*a) * UP < 1.5:  # under 1.5 panel px: no arrow (dots at rest)
                continue
            p0 = tuple(int(c) for c in np.rint(p * UP))
            p1 = tuple(int(c) for c in np.rint((p + a) * UP))
            cv2.arrowedLine(panel, p0, p1, color, 1, cv2.LINE_AA, tipLength=0.3)
    return panel


def text(img: np.ndarray, s: str, org: tuple[int, int], size: float = 0.45, color=WHITE) -> None:
    cv2.putText(img, s, org, cv2.FONT_HERSHEY_SIMPLEX, size, color, 1, cv2.LINE_AA)


def frames_of(run: dict[str, np.ndarray]) -> list[int]:
    """Loading, largest shear and last frame of the shear membrane's push."""
    loading = int(np.flatnonzero(run["force"] > 0.15)[0])
    r = TactileRenderer(style=TactileStyle.pins())
    shear = [np.linalg.norm(split(r, d)[1], axis=1).max() for d in run["disp"]]
    return [loading, int(np.argmax(shear)), len(run["force"]) - 1]


def sheet(scale: float) -> np.ndarray:
    runs = {(z, m): push(z, m) for z in (1, 2, 3) for m in ("shear", "pins")}
    renderers = {m: TactileRenderer(style=st) for m, st, _, _ in FINGERS}
    group = 3 * PANEL + 2 * GAP
    width = LEFT + 3 * group + 2 * 4 * GAP
    height = TOP + 6 * (PANEL + GAP + 16) + FOOT
    out = np.full((height, width, 3), 24, np.uint8)
    for j, stage in enumerate(STAGES):
        x = LEFT + j * (group + 4 * GAP)
        text(out, stage, (x + 4, 20), 0.6)
        for i, name in enumerate(("image", "|image - ref| x4", f"dot motion x{scale:g}")):
            text(out, name, (x + i * (PANEL + GAP) + 4, 44), 0.45, GREY)
    for row, (zone, (m, _, mem, dots)) in enumerate((z, f) for z in (1, 2, 3) for f in FINGERS):
        y = TOP + row * (PANEL + GAP + 16)
        text(out, f"zone {zone}", (8, y + 24), 0.6)
        text(out, mem, (8, y + 48), 0.45, GREY)
        text(out, dots, (8, y + 68), 0.45, GREY)
        r, run = renderers[m], runs[(zone, m)]
        ref = r.reference.astype(np.int16)
        for j, k in enumerate(frames_of(runs[(zone, "shear")])):
            x = LEFT + j * (group + 4 * GAP)
            img = r.render(run["disp"][k])
            diff = np.clip(4 * np.abs(img.astype(np.int16) - ref), 0, 255).astype(np.uint8)
            panels = (big(img), big(diff), flow_panel(r, run["disp"][k], scale))
            for i, p in enumerate(panels):
                out[y : y + PANEL, x + i * (PANEL + GAP) : x + i * (PANEL + GAP) + PANEL] = p
            loc = run["loc"][k]
            where = "" if np.isnan(loc) else f", at {loc:.1f} mm"
            label = f"t {run['t'][k]:.2f} s, F {run['force'][k]:.2f} N{where}"
            text(out, label, (x + 2, y + PANEL + 13), 0.4, GREY)
    legend = (
        f"arrows: each dot's displacement (Physics.pin_displacement() interpolated to the dots) "
        f"projected to the image, x{scale:g}."
    )
    text(out, legend, (8, height - 30), 0.45)
    text(
        out,
        "orange: along the pin normal (the dent)   cyan: in the membrane's tangent plane (shear)",
        (8, height - 10),
        0.45,
        CYAN,
    )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/img/tactile_flow.png", help="PNG to write")
    ap.add_argument("--scale", type=float, default=5.0, help="arrow length / dot image motion")
    args = ap.parse_args()
    cv2.imwrite(args.out, sheet(args.scale))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
