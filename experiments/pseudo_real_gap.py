"""The sim-to-real gap on the held-out pseudo-real finger, per representation, and calibration.

    python experiments/pseudo_real_gap.py OUT --nominal CLM_NOM --randomized CLM_RAND \
        --pseudo CLM_PR --test CLM_PR_TEST --nominal-test CLM_NOM_TEST --calibration CLM_PR_CAL \
        --image nominal=RUN randomized=RUN pseudo=RUN calibrated=RUN ... \
        [--markers-on NAME=CLM_SET ...] [--also NAME=CLM_SET ...]

All data are CLM calibration sets (``strawpush generate clm``): ``--nominal`` on the nominal
finger through the ideal camera, ``--randomized`` on it through the randomized cameras,
``--pseudo`` on the pseudo-real finger (``--finger pseudo_real``: its membrane, dots, LEDs and
the real camera), ``--test`` held-out presses of the pseudo-real finger (another grid and
seed), ``--nominal-test`` the same presses on the nominal finger through the ideal camera, and
``--calibration`` a few dozen presses of the pseudo-real finger (what a lab records on a new
finger). ``--image NAME=RUN``: image CLM runs (``strawpush train clm``) trained on them
(``nominal``, ``randomized``, ``pseudo``; ``calibrated*``: fine-tuned on ``--calibration``;
any other name is reported too, e.g. ``domain-randomized``). ``--also NAME=SET``: more
held-out presses every model is scored on (MAE, no gap: no model is trained on them; e.g. the
nominal finger through the real camera, or another unit). The marker CLMs
(:mod:`strawpush.models.marker_clm`) are fitted here on the same sets (seeded, one thread),
and calibrated by going on from the nominal ones on ``--calibration`` mixed with the set they
were fitted on (:func:`marker_models`); ``--markers-on NAME=SET`` fits one more on SET the
same way (e.g. ``domain-randomized=`` a set with the finger's physics randomised too).

The gap of a model trained on nominal sim is its MAE on ``--test`` minus the MAE there of the
same representation trained on the pseudo-real finger (``pseudo``); the goal is <= 0.3 mm.
Prints the table and writes OUT/gap.json and the marker models (OUT/marker_*.pt).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from strawpush.control.perception import ContactEstimator
from strawpush.models.clm_task import CLMTask
from strawpush.models.marker_clm import MarkerCLM, clm_samples, fit_marker_clm, marker_features

GOAL_MM = 0.3
MARKER_EPOCHS = 60
CALIBRATION_EPOCHS = 20
CAL_REPEAT = 8


def scores(pred: np.ndarray, true: np.ndarray) -> dict:
    """MAE [mm] overall and per zone (CLMTask's figures, the constant baseline left out)."""
    f = CLMTask.figures(pred, true, float(np.mean(true)))
    return {
        "mae_mm": f["mae_mm"],
        "zones": {z: v.get("mae_mm") for z, v in f["zones"].items()},
        "n": f["n"],
    }


def load(root: Path) -> dict:
    t, r, loc = clm_samples(root)
    return {"tactile": t, "reference": r, "location_mm": loc, "features": marker_features(t, r)}


def marker_models(sets: dict, cal: dict | None, more: dict | None = None) -> dict[str, MarkerCLM]:
    """The marker CLMs fitted on the nominal, randomized and pseudo-real sets (and on each set
    of ``more``, by its name), and the nominal ones calibrated: going on from them on the
    calibration presses (repeated :data:`CAL_REPEAT` times) mixed with the set they were fitted
    on, :data:`CALIBRATION_EPOCHS` passes at a quarter of the learning rate."""
    models = {}
    fitted = {n: sets[n] for n in ("nominal", "randomized", "pseudo")} | (more or {})
    for name, s in fitted.items():
        models[name] = fit_marker_clm(s["features"], s["location_mm"], MARKER_EPOCHS)
    if cal is not None:
        for name in ("nominal", "randomized"):
            s = sets[name]
            x = np.concatenate([s["features"], *[cal["features"]] * CAL_REPEAT])
            y = np.concatenate([s["location_mm"], *[cal["location_mm"]] * CAL_REPEAT])
            models[f"calibrated {name}"] = fit_marker_clm(
                x, y, CALIBRATION_EPOCHS, lr=5e-4, init=models[name]
            )
    return models


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    for name in ("nominal", "randomized", "pseudo", "test", "nominal-test"):
        ap.add_argument(f"--{name}", type=Path, required=True, metavar="CLM_SET")
    ap.add_argument("--calibration", type=Path, default=None, metavar="CLM_SET")
    ap.add_argument("--image", nargs="*", default=[], metavar="NAME=RUN")
    ap.add_argument("--markers-on", nargs="*", default=[], metavar="NAME=CLM_SET")
    ap.add_argument("--also", nargs="*", default=[], metavar="NAME=CLM_SET")
    args = ap.parse_args()
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    names = ("nominal", "randomized", "pseudo", "test", "nominal_test")
    sets = {n: load(getattr(args, n)) for n in names}
    more = {n: load(Path(p)) for n, p in (x.split("=", 1) for x in args.markers_on)}
    also = {n: load(Path(p)) for n, p in (x.split("=", 1) for x in args.also)}
    cal = load(args.calibration) if args.calibration else None
    rows = []
    for spec in args.image:
        name, run = spec.split("=", 1)
        clm = ContactEstimator(run)
        rows.append(
            ("image", name, run, lambda s, c=clm: c.locate_mm(s["tactile"], s["reference"]))
        )
    args.out.mkdir(parents=True, exist_ok=True)
    for name, m in marker_models(sets, cal, more).items():
        rows.append(
            ("markers", name, "fitted here", lambda s, m=m: m.predict_features(s["features"]))
        )
        m.save(args.out / f"marker_{name.replace(' ', '_')}.pt")
    results = []
    for rep, name, source, predict in rows:
        r = {"representation": rep, "trained on": name, "source": source}
        for key in ("test", "nominal_test"):
            s = sets[key]
            r[key] = scores(np.asarray(predict(s)), s["location_mm"])
        r["also"] = {n: scores(np.asarray(predict(s)), s["location_mm"]) for n, s in also.items()}
        results.append(r)
    oracle = {
        r["representation"]: r["test"]["mae_mm"] for r in results if r["trained on"] == "pseudo"
    }
    lines = [
        f"{'repr.':<8} {'trained on':<26} {'PR test MAE z1/z2/z3 [mm]':<26} {'all':>6} "
        f"{'gap':>6} {'nominal test':>12}" + "".join(f" {n:>14}" for n in also)
    ]
    for r in results:
        t, z = r["test"], r["test"]["zones"]
        r["gap_mm"] = (
            t["mae_mm"] - oracle[r["representation"]] if r["representation"] in oracle else None
        )
        zs = " / ".join(f"{z[k]:.2f}" for k in ("1", "2", "3"))
        gap = "-" if r["gap_mm"] is None or r["trained on"] == "pseudo" else f"{r['gap_mm']:+.2f}"
        lines.append(
            f"{r['representation']:<8} {r['trained on']:<26} {zs:<26} {t['mae_mm']:>6.2f} "
            f"{gap:>6} {r['nominal_test']['mae_mm']:>12.2f}"
            + "".join(f" {a['mae_mm']:>14.2f}" for a in r["also"].values())
        )
    lines.append(f"goal: gap <= {GOAL_MM} mm; {time.perf_counter() - t0:.0f} s")
    print("\n".join(lines))
    (args.out / "gap.json").write_text(json.dumps({"goal_mm": GOAL_MM, "rows": results}, indent=1))


if __name__ == "__main__":
    main()
