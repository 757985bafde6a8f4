"""How a cluster's neighbours, pressing on the finger beside the main stem, mislead the CLM.

    python experiments/neighbour_contacts.py DATA [--clm RUN_OR_PT] [--out summary.json]

``DATA`` is a push dataset (``strawpush generate push``, ``format_version`` >= 3, so its episodes
carry the simulator's ``neighbour_force`` / ``neighbour_location_mm`` labels), e.g. a cluster-only
set in the lab loop::

    strawpush generate push --out cl --episodes 80 --cluster-fraction 1 --delay lab --seed 11

Every frame's image is read by the CLM (the shipped one, or ``--clm``) against the episode's
first, untouched frame, and compared with the labels of the moment the image shows
(``data.alignment``). Frames are grouped by what touches the finger: the main stem alone, the
main stem with neighbours (by the neighbours' force), neighbours alone. For each group: frames,
how far apart the two press (the median distance along the axis), the CLM's MAE against the
main stem, the share read more than 2 mm off, and how far the reading moves toward the
neighbours (the mean of ``(reading - truth) * sign(neighbour - truth)``).

The same is given for one route to robustness that needs no training: the CLM reading a
difference image masked to the sector the main stem presses (``--sector-deg`` either side of
the image's vertical through the cone's tip, where the push meets the stem; the cluster's
neighbours press on the flanks). The mask is tied to the default finger's image layout.
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

from strawpush.control.perception import ContactEstimator
from strawpush.data.alignment import image_frames
from strawpush.data.store import Dataset
from strawpush.sim.physics import CONTACT_FORCE_MIN

#: neighbour-force bins [N] of the frames the main stem and a neighbour touch together
BINS = (CONTACT_FORCE_MIN, 0.1, 0.3, np.inf)


def sector_mask(deg: float, size: int = 64) -> np.ndarray:
    """(size, size) bool: pixels within ``deg`` of the vertical through the bottom centre (the
    cone's tip in the default finger's image), the sector the main stem presses."""
    v, u = np.mgrid[0:size, 0:size]
    angle = np.degrees(np.arctan2(u - (size - 1) / 2, (size - 1) - v + 0.5))
    return np.abs(angle) <= deg


def episode_rows(est: ContactEstimator, arrays: dict, meta: dict, mask: np.ndarray) -> dict:
    """Per frame: truth, neighbour force and location, the CLM's plain and masked readings."""
    n = len(arrays["timestamp"])
    shown = np.clip(image_frames(meta, n), 0, n - 1)
    est.set_reference(arrays["tactile"][0])
    diff = est.diff(arrays["tactile"])
    plain = est.locate_diff_mm(diff).astype(float)
    masked = est.locate_diff_mm(diff * mask).astype(float)
    touched = np.array([est.in_contact(im) for im in arrays["tactile"]])
    return {
        "truth": arrays["stem_location_mm"][shown].astype(float),
        "nf": arrays["neighbour_force"][shown].astype(float),
        "nx": arrays["neighbour_location_mm"][shown].astype(float),
        "plain": plain,
        "masked": masked,
        "seen": touched,
    }


def summarise(rows: dict) -> dict:
    """The groups' figures (module docstring) for the plain and the masked reading."""
    t, nf, nx = rows["truth"], rows["nf"], rows["nx"]
    main, nb = np.isfinite(t), nf > CONTACT_FORCE_MIN
    groups = {"main stem alone": main & ~nb}
    for lo, hi in itertools.pairwise(BINS):
        groups[f"main + neighbours {lo:.3g}-{hi:.3g} N"] = main & (nf > lo) & (nf <= hi)
    groups["main + neighbours, all"] = main & nb
    out: dict = {}
    for name, sel in groups.items():
        g: dict = {"frames": int(sel.sum())}
        if name != "main stem alone" and sel.any():  # how far apart the two press
            g["distance_mm"] = float(np.median(np.abs(nx[sel] - t[sel])))
        beside = name != "main stem alone" and sel.any()
        for reading in ("plain", "masked"):
            e = rows[reading][sel] - t[sel]
            toward = e * np.sign(np.nan_to_num(nx[sel] - t[sel]))
            g[reading] = {
                "mae_mm": float(np.abs(e).mean()) if sel.any() else None,
                "off_2mm": float((np.abs(e) > 2.0).mean()) if sel.any() else None,
                "toward_neighbour_mm": float(toward.mean()) if beside else None,
            }
        out[name] = g
    alone = ~main & nb
    out["neighbours alone"] = {
        "frames": int(alone.sum()),
        "seen_as_contact": float(rows["seen"][alone].mean()) if alone.any() else None,
    }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data", type=Path)
    ap.add_argument("--clm", default=None, help="CLM run folder or .pt (default: the shipped)")
    ap.add_argument("--sector-deg", type=float, default=45.0)
    ap.add_argument("--out", type=Path, default=None, help="write the summary here (JSON)")
    a = ap.parse_args()
    ds = Dataset.open(a.data)
    est, mask = ContactEstimator(a.clm), sector_mask(a.sector_deg)
    parts: dict[str, list] = {}
    skipped, paths = 0, ds.item_paths()
    for path in paths:
        arrays, meta = ds.read_item(path)
        if arrays["in_contact"][0]:
            skipped += 1
            continue
        for k, v in episode_rows(est, arrays, meta, mask).items():
            parts.setdefault(k, []).append(v)
    rows = {k: np.concatenate(v) for k, v in parts.items()}
    s = summarise(rows)
    print(f"{len(paths) - skipped} episodes of {a.data} ({skipped} touched at frame 0, skipped); "
          f"CLM {est.source}; mask: +-{a.sector_deg:g} deg")  # fmt: skip
    print("\n| frames | n | apart [mm] | MAE [mm] | > 2 mm off | toward the neighbour [mm] | "
          "masked: MAE | > 2 mm | toward |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for name, g in s.items():
        if name == "neighbours alone":
            continue
        p, m = g["plain"], g["masked"]
        f = lambda x, spec=".2f": "-" if x is None else format(x, spec)  # noqa: E731
        print(f"| {name} | {g['frames']} | {f(g.get('distance_mm'), '.1f')} | {f(p['mae_mm'])} | "
              f"{f(p['off_2mm'], '.0%')} | {f(p['toward_neighbour_mm'])} | {f(m['mae_mm'])} | "
              f"{f(m['off_2mm'], '.0%')} | {f(m['toward_neighbour_mm'])} |")  # fmt: skip
    na = s["neighbours alone"]
    seen = na["seen_as_contact"]
    print(f"\nneighbours alone on the finger: {na['frames']} frames, read as a contact on "
          f"{'-' if seen is None else format(seen, '.0%')}")  # fmt: skip
    if a.out:
        summary = {"data": str(a.data), "clm": est.source, "summary": s}
        a.out.write_text(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
