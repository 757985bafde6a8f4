"""Do the analytic and the offscreen (MuJoCo OpenGL) tactile backends agree, and how fast are they?

For open-loop linear pushes in zones 1, 2 and 3 (the pin displacements of every frame), both
backends render every frame of the ``pins`` pattern (``TactileStyle.pins()``) and of the
default, ``dense`` one. Printed:

* frames/s of each backend on one core (the calling process; pin it with ``taskset -c 0``);
* dot centroid agreement: intensity centroids of each dot (5x5 window at the projected dot
  centre, the image's 30th-percentile grey subtracted) in both images, median / 99th percentile
  / max distance [px] over all visible, isolated dots of all frames;
* CLM agreement (``pins`` pattern on the ``pins`` membrane, the old finger): the
  shipped CLM (``ContactEstimator``, as the controllers run it) on image minus reference of
  each backend, |difference| [mm]:
  median and max over the frames in contact, and p95 / max / frames over 1 mm over the frames
  with contact force > 0.1 N;
* the zone-1 / zone-2 ratio of the largest fraction of pixels changed by more than 10 grey
  levels in a frame, for both patterns (analytic backend), with the ``pins`` membrane and with
  the ``shear`` membrane (``TaskOptions(finger={"membrane": "shear"})``, its own friction 0.3).

A contact sheet (both backends side by side over the zone-3 push) is written to ``--sheet``.

    MUJOCO_GL=egl taskset -c 0 python experiments/renderer_agreement.py [--sheet out.png]

Runs ~30 s on one core of the development VM.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from strawpush.control.perception import ContactEstimator
from strawpush.sim.render_offscreen import OffscreenTactileRenderer
from strawpush.sim.tactile import TactileRenderer, TactileStyle
from strawpush.task.push import PushTask, TaskOptions


def push_travels(zone: int, membrane: str = "pins") -> tuple[np.ndarray, np.ndarray]:
    """(pin displacements (frames, 70, 3), contact force per frame) of an open-loop linear
    push with the ``membrane`` model."""
    task = PushTask(TaskOptions(zone=zone, finger={"membrane": membrane}))
    disp, force = [], []
    while task.k < task.trajectory.n_steps:
        res = task.step(0.0)
        disp.append(task.physics.pin_displacement())
        force.append(res.contact.force)
    return np.array(disp), np.array(force)


def fps(renderer, travels: np.ndarray, n: int = 600) -> float:
    frames = [travels[i % len(travels)] for i in range(n)]
    for q in frames[:20]:
        renderer.render(q)
    t0 = time.perf_counter()
    for q in frames:
        renderer.render(q)
    return n / (time.perf_counter() - t0)


def centroids(img: np.ndarray, uv: np.ndarray, h: int) -> np.ndarray:
    """Intensity centroids (n, 2) in (2h+1)^2 windows at ``uv`` (NaN near the border)."""
    g = img.astype(np.float64).mean(-1)
    g = np.maximum(g - np.percentile(g, 30), 0.0)
    out = np.full((len(uv), 2), np.nan)
    ys, xs = np.mgrid[-h : h + 1, -h : h + 1] + 0.5
    for i, (u, v) in enumerate(uv):
        iu, iv = int(np.floor(u)), int(np.floor(v))
        if h <= iu < img.shape[1] - h and h <= iv < img.shape[0] - h:
            w = g[iv - h : iv + h + 1, iu - h : iu + h + 1]
            if w.sum() > 0:
                out[i] = ((w * (xs + iu)).sum() / w.sum(), (w * (ys + iv)).sum() / w.sum())
    return out


def isolated(uv: np.ndarray, min_px: float) -> np.ndarray:
    """Dots whose nearest neighbour is at least ``min_px`` away (their windows hold one dot)."""
    d = np.linalg.norm(uv[:, None] - uv[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    return d.min(1) >= min_px


def compare(style: TactileStyle, pushes: dict, clm: ContactEstimator | None) -> dict:
    a, b = TactileRenderer(style=style), OffscreenTactileRenderer(style=style)
    errs, clm_diff, clm_all, sheet = [], [], [], []
    h = 2 if style.pattern == "pins" else 1  # window half-width: the dense dots are ~3 px apart
    for z, (travels, force) in pushes.items():
        ia = np.array([a.render(q) for q in travels])
        ib = np.array([b.render(q) for q in travels])
        for k, q in enumerate(travels):
            uv = a.lens.project(a.dots.positions(q))
            keep = isolated(uv, 2 * h - 0.5)
            e = np.linalg.norm(centroids(ia[k], uv, h) - centroids(ib[k], uv, h), axis=1)[keep]
            errs.append(e[np.isfinite(e)])
        if clm is not None:
            c = force > 1e-3
            la = clm.locate_mm(ia[c], a.reference)
            lb = clm.locate_mm(ib[c], b.reference)
            clm_diff.append(np.abs(la - lb)[force[c] > 0.1])
            clm_all.append(np.abs(la - lb))
            print(
                f"  zone {z}: CLM |analytic - offscreen| median {np.median(clm_all[-1]):.2f}, "
                f"max {clm_all[-1].max():.2f} mm; force > 0.1 N: max {clm_diff[-1].max():.2f} "
                f"mm, {int((clm_diff[-1] > 1).sum())} of {len(clm_diff[-1])} frames over 1 mm"
            )
        if z == 3:
            pick = np.linspace(0, len(travels) - 1, 6).astype(int)
            sheet = [np.vstack([ia[k], ib[k]]) for k in pick]
    e = np.concatenate(errs)
    out = {
        "fps_analytic": fps(a, pushes[3][0]),
        "fps_offscreen": fps(b, pushes[3][0]),
        "centroid_px": (np.median(e), np.percentile(e, 99), e.max(), len(e)),
        "clm_mm": None,
        "sheet": np.hstack(sheet),
    }
    if clm is not None:
        every, pressed = np.concatenate(clm_all), np.concatenate(clm_diff)
        out["clm_mm"] = (
            float(np.median(every)),
            float(every.max()),
            float(np.percentile(pressed, 95)),
            float(pressed.max()),
            int((pressed > 1.0).sum()),
            len(pressed),
        )
    return out


def pixel_ratio(style: TactileStyle, pushes: dict) -> tuple[float, float]:
    """Largest % of pixels changed by > 10 grey levels in any frame: zone 1, zone 2."""
    r = TactileRenderer(style=style)
    ref = r.reference.astype(int)
    frac = {}
    for z in (1, 2):
        imgs = np.array([r.render(q) for q in pushes[z][0]]).astype(int)
        frac[z] = 100.0 * (np.abs(imgs - ref).max(-1) > 10).mean((1, 2)).max()
    return frac[1], frac[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sheet", default="renderer_agreement.png", help="contact sheet PNG")
    args = ap.parse_args()
    pushes = {z: push_travels(z) for z in (1, 2, 3)}
    sheared = {z: push_travels(z, "shear") for z in (1, 2)}
    clm = ContactEstimator()
    sheets = []
    for name, style in (("pins", TactileStyle.pins()), ("dense (default)", TactileStyle())):
        print(f"{name}: {TactileRenderer(style=style).n_dots} dots")
        for membrane, runs in (("pins", pushes), ("shear", sheared)):
            z1, z2 = pixel_ratio(style, runs)
            print(f"  {membrane} membrane, pixels changed > 10 levels: zone 1 {z1:.2f} %, ", end="")
            print(f"zone 2 {z2:.2f} %, ratio {z1 / z2:.2f}")
        res = compare(style, pushes, clm if name.startswith("pins") else None)
        med, p99, mx, n = res["centroid_px"]
        fa, fb = res["fps_analytic"], res["fps_offscreen"]
        print(f"  frames/s on one core: analytic {fa:.0f}, offscreen {fb:.0f}")
        print(
            f"  dot centroids analytic vs offscreen [px]: median {med:.3f}, p99 {p99:.3f}", end=""
        )
        print(f", max {mx:.3f} ({n} dots)")
        if res["clm_mm"] is not None:
            cmed, cmax, p95, cmax_f, over, n_f = res["clm_mm"]
            print(
                f"  shipped CLM, analytic vs offscreen |difference| [mm]: frames in contact: "
                f"median {cmed:.2f}, max {cmax:.2f}; force > 0.1 N: p95 {p95:.2f}, max "
                f"{cmax_f:.2f}, {over} of {n_f} frames over 1 mm"
            )
        sheets.append(res["sheet"])
    sheet = np.vstack(sheets)
    big = cv2.resize(
        sheet, (sheet.shape[1] * 2, sheet.shape[0] * 2), interpolation=cv2.INTER_NEAREST
    )
    cv2.imwrite(args.sheet, big)
    print(f"contact sheet: {args.sheet} (rows: pins analytic / offscreen, dense analytic /", end="")
    print(" offscreen; six frames of the zone-3 push; x2)")


if __name__ == "__main__":
    main()
