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

The same is given for the controllers' reading with ``separate`` on (``pd.separate`` /
``dfpc.separate``: :meth:`strawpush.control.perception.ContactEstimator.separate`, run by the
controllers' ``ReferenceTracker``), and for a privileged route: the CLM reading a difference image
masked to the band the main stem presses. In the default finger's image the dots run along
rays from the cone's tip (the bottom centre), and a contact's distance from there falls with its
location along the axis; ``r(mm)`` is fitted (least squares) on the data's frames with the main
stem alone, and the band keeps the pixels within ``--band-px`` of ``r`` at the main stem's true
location: what a perfect separation of the two contacts would give this CLM.
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

from strawpush.control.pd import ReferenceTracker
from strawpush.control.perception import ContactEstimator, radius_px
from strawpush.data.alignment import image_frames
from strawpush.data.store import Dataset
from strawpush.sim.physics import CONTACT_FORCE_MIN

#: neighbour-force bins [N] of the frames the main stem and a neighbour touch together
BINS = (CONTACT_FORCE_MIN, 0.1, 0.3, np.inf)


def fit_radius(diffs: list[np.ndarray], truths: list[np.ndarray], alone: list[np.ndarray]):
    """``r = a * mm + b`` [px]: the difference energy's mean radius against the main stem's
    location, least squares over the frames where it touches alone."""
    r = radius_px()
    xs, ys = [], []
    for d, t, m in zip(diffs, truths, alone, strict=True):
        e = np.abs(d[m]).sum(1)
        xs.append(t[m])
        ys.append((e * r).sum((1, 2)) / np.maximum(e.sum((1, 2)), 1e-9))
    return np.polyfit(np.concatenate(xs), np.concatenate(ys), 1)


def episode_rows(est: ContactEstimator, arrays: dict, meta: dict) -> dict:
    """Per frame: truth, neighbour force and location, the difference image, the CLM's reading
    and whether the image check calls the frame touched."""
    n = len(arrays["timestamp"])
    shown = np.clip(image_frames(meta, n), 0, n - 1)
    est.set_reference(arrays["tactile"][0])
    diff = est.diff(arrays["tactile"])
    # the controllers' reading with the second contact read apart (control.pd.ReferenceTracker)
    tracker = ReferenceTracker(est, settle=2, ref_frames=4, separate=True)
    apart = np.array([tracker.update(k, im) for k, im in enumerate(arrays["tactile"])])
    return {
        "truth": arrays["stem_location_mm"][shown].astype(float),
        "nf": arrays["neighbour_force"][shown].astype(float),
        "nx": arrays["neighbour_location_mm"][shown].astype(float),
        "diff": diff,
        "plain": est.locate_diff_mm(diff).astype(float),
        "apart": apart,
        "seen": np.array([est.in_contact(im) for im in arrays["tactile"]]),
    }


def band_readings(est: ContactEstimator, rows: dict, fit: np.ndarray, band_px: float) -> None:
    """``rows["masked"]``: the CLM on the difference image masked to the main stem's band."""
    r, t = radius_px(), rows["truth"]
    centre = np.polyval(fit, np.nan_to_num(t, nan=float(np.nanmean(t))))
    keep = np.abs(r[None] - centre[:, None, None]) <= band_px
    rows["masked"] = est.locate_diff_mm(rows["diff"] * keep[:, None]).astype(float)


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
        for reading in ("plain", "apart", "masked"):
            ok = np.isfinite(rows[reading][sel])  # the tracker reads nothing before it sees
            e = (rows[reading][sel] - t[sel])[ok]  # contact
            toward = e * np.sign(np.nan_to_num(nx[sel][ok] - t[sel][ok]))
            g[reading] = {
                "mae_mm": float(np.abs(e).mean()) if len(e) else None,
                "off_2mm": float((np.abs(e) > 2.0).mean()) if len(e) else None,
                "toward_neighbour_mm": float(toward.mean()) if beside and len(e) else None,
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
    ap.add_argument("--band-px", type=float, default=12.0, help="half width of the band [px]")
    ap.add_argument("--out", type=Path, default=None, help="write the summary here (JSON)")
    a = ap.parse_args()
    ds = Dataset.open(a.data)
    est = ContactEstimator(a.clm)
    eps: list[dict] = []
    skipped, paths = 0, ds.item_paths()
    for path in paths:
        arrays, meta = ds.read_item(path)
        if arrays["in_contact"][0]:
            skipped += 1
            continue
        eps.append(episode_rows(est, arrays, meta))
    alone = [np.isfinite(e["truth"]) & (e["nf"] <= CONTACT_FORCE_MIN) for e in eps]
    fit = fit_radius([e["diff"] for e in eps], [e["truth"] for e in eps], alone)
    for e in eps:
        band_readings(est, e, fit, a.band_px)
        del e["diff"]
    rows = {k: np.concatenate([e[k] for e in eps]) for k in eps[0]}
    s = summarise(rows)
    print(f"{len(paths) - skipped} episodes of {a.data} ({skipped} touched at frame 0, skipped); "
          f"CLM {est.source}; band: r = {fit[0]:.3f} px/mm * mm + {fit[1]:.1f} px, "
          f"+-{a.band_px:g} px")  # fmt: skip
    print("\n| frames | n | apart [mm] | MAE [mm] | > 2 mm off | toward the neighbour [mm] | "
          "separated: MAE | > 2 mm | toward | band: MAE | > 2 mm | toward |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, g in s.items():
        if name == "neighbours alone":
            continue
        p, q, m = g["plain"], g["apart"], g["masked"]
        f = lambda x, spec=".2f": "-" if x is None else format(x, spec)  # noqa: E731
        print(f"| {name} | {g['frames']} | {f(g.get('distance_mm'), '.1f')} | {f(p['mae_mm'])} | "
              f"{f(p['off_2mm'], '.0%')} | {f(p['toward_neighbour_mm'])} | {f(q['mae_mm'])} | "
              f"{f(q['off_2mm'], '.0%')} | {f(q['toward_neighbour_mm'])} | {f(m['mae_mm'])} | "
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
