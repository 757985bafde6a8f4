"""Why d-FPC loses the cluster's circular push: the loss split by predictor, reference and phase.

    python experiments/cluster_diagnosis.py record OUT [--trials 5] [--seed 31] [--delay lab]
    python experiments/cluster_diagnosis.py report OUT

``record`` runs the Table III trials (cluster, linear and circular, zone 3) exactly as
``strawpush bench --tables III --delay lab --seed 31`` draws them, for open loop, PD, d-FPC on
each predictor (``tfm``, ``copy_last``, ``location``, the privileged ``oracle`` and
``oracle_frames``), d-FPC with ``separate`` on, and PD and d-FPC whose reference, once fixed,
is replaced by the true location of the first frame in contact (``*_trueref``, privileged), and
writes one ``.npz`` per trial (an existing one is kept: a rerun resumes) with what the bench's
trial files do not keep: per frame the controller's reference and estimate, its
decided and applied rate, the true main-stem location and the neighbours' force and location
(the simulator's labels) and d-FPC's predicted locations. ``report`` prints the tables of the
diagnosis (docs/results.md, "Why the targets are missed"):

1. max stem displacement per controller (mean over trials) and its paired difference to PD's
   with the 95 % Student-t interval and the verdict (ahead / behind / tie), as the bench's;
2. the reference each controller fixes minus the true location at that frame, and minus the
   true location of the first contact frame;
3. per phase of the push (thirds of the contact frames) the mean |stem displacement from its
   first-contact location|, the share of frames at the rate limit and the sign changes of the
   rate, PD against d-FPC;
3b. the stem's excursion toward the base and the tip, and from which frame d-FPC is behind PD;
4. the neighbours' contact: frames above 0.3 N, peak force, and the phase in which they press;
5. the controller's reading of the present frame minus the truth, per phase;
6. d-FPC's predicted change of the location over the frames its default gains read (t+D+1 ..
   t+D+5, D the loop delay in frames) against the change its reading then shows.

``--scene single`` records the same draws on the single plant (Tables I and II, zone 3): the
same pushes without neighbours. The findings and the commands are in docs/results.md.

Privileged (oracle) runs read the simulator's future: sim only.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np

from strawpush.bench.experiments import BenchConfig, Case, trial_options
from strawpush.control.base import run_push
from strawpush.control.oracle import SimHandle
from strawpush.control.registry import is_privileged, make_controller
from strawpush.core.delays import delay_from
from strawpush.core.errors import TrainingConditionWarning
from strawpush.task.push import PushTask

#: label -> (registry name, settings)
CONTROLLERS: dict[str, tuple[str, dict]] = {
    "open_loop": ("open_loop", {}),
    "pd": ("pd", {}),
    "dfpc": ("dfpc", {}),
    "copy_last": ("dfpc", {"predictor": "copy_last"}),
    "location": ("dfpc", {"predictor": "location"}),
    "oracle_frames": ("oracle_frames", {}),
    "oracle": ("oracle_dfpc", {}),
    "dfpc_separate": ("dfpc", {"separate": True}),
    # privileged: the reference replaced by the true first-contact location once it is fixed
    "pd_trueref": ("pd", {}),
    "dfpc_trueref": ("dfpc", {}),
}
TRAJECTORIES = ("linear", "circular")
NEIGHBOUR_N = 0.3  # a neighbour "presses" above this force [N] (docs/models.md)


def record_trial(case: Case, trial: int, label: str, cfg: BenchConfig) -> dict[str, np.ndarray]:
    """One trial of ``case`` under controller ``label``: the per-frame arrays."""
    name, settings = CONTROLLERS[label]
    ctrl = make_controller(name, **settings)
    task = PushTask(trial_options(case, trial, cfg))
    privileged = is_privileged(name) or bool(getattr(ctrl, "privileged", False))
    if privileged:
        ctrl.attach(SimHandle.from_task(task))
    ref, est, pred = [], [], []
    horizon = int(getattr(getattr(ctrl, "config", None), "horizon", 0))
    tracker = getattr(ctrl, "tracker", None)
    true_ref = label.endswith("_trueref")
    first: list[float] = []  # the true location at the first frame in contact
    fixed = [False]

    def on_step(k: int) -> None:
        if true_ref and tracker is not None:
            c = task.robot.physics.contact_state()  # the state after command k, as gt_mm[k]
            if not first and c.in_contact:
                first.append(float(c.location_mm))
            if tracker.ready and not fixed[0]:
                tracker.reference_mm, fixed[0] = first[0], True
        ref.append(np.nan if tracker is None else tracker.reference_mm)
        est.append(ctrl.estimate_mm())
        pred.append(getattr(ctrl, "last_prediction_mm", np.full(horizon, np.nan)))

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TrainingConditionWarning)
            log = run_push(task.setup, ctrl, delay=cfg.delay, on_step=on_step)
    finally:
        if privileged:
            ctrl.attach(None)
    truth = log.truth[1:]  # the state after each command, as the benchmark's gt
    return {
        "gt_mm": np.array([c.location_mm if c.in_contact else np.nan for c in truth]),
        "neighbour_n": np.array([c.other_force for c in truth], float),
        "neighbour_mm": np.array([c.other_location_mm for c in truth], float),
        "rate": np.asarray(log.rate[1:], float),
        "decided": np.asarray(log.decided_rate, float),
        "reference_mm": np.asarray(ref, float),
        "estimate_mm": np.asarray(est, float),
        # d-FPC's predicted locations of frames t+1 .. t+H at step t (NaN: none)
        "prediction_mm": np.asarray(pred, float).reshape(len(est), horizon),
        "max_rate": np.array(float(getattr(getattr(ctrl, "config", None), "max_rate", np.nan))),
    }


def record(
    out: Path, trials: int, seed: int, delay: str, labels: list[str], scene: str = "cluster"
) -> None:
    cfg = BenchConfig(
        controllers={"open_loop": {}}, trials=trials, seed=seed, delay=delay_from(delay)
    )
    out.mkdir(parents=True, exist_ok=True)
    table = "III" if scene == "cluster" else {"linear": "I", "circular": "II"}
    for tr in TRAJECTORIES:
        case = Case(table if isinstance(table, str) else table[tr], scene, tr, 3)
        for label in labels:
            for i in range(trials):
                path = out / f"{scene}_{tr}_{label}_{i}.npz"
                if path.exists():  # resume
                    continue
                arrays = record_trial(case, i, label, cfg)
                tmp = path.with_suffix(".tmp.npz")
                np.savez(tmp, **arrays)
                tmp.replace(path)
                md = np.nanmax(arrays["gt_mm"]) - np.nanmin(arrays["gt_mm"])
                print(f"{scene} {tr} {label} {i}: max displacement {md:.2f} mm", flush=True)


def load(out: Path, case: str, label: str) -> list[dict[str, np.ndarray]]:
    """The trials of ``case`` (``SCENE_TRAJECTORY``) under ``label``, in trial order."""
    paths = sorted(out.glob(f"{case}_{label}_[0-9]*.npz"))
    paths = [p for p in paths if not p.name.endswith(".tmp.npz")]
    return [dict(np.load(p)) for p in sorted(paths, key=lambda p: int(p.stem.split("_")[-1]))]


def cases(out: Path) -> list[str]:
    """The cases recorded in ``out`` (``SCENE_TRAJECTORY``), cluster first."""
    found = {"_".join(p.name.split("_")[:2]) for p in out.glob("*_*_*.npz")}
    return sorted(found, key=lambda c: (not c.startswith("cluster"), c))


def max_disp(a: dict) -> float:
    return float(np.nanmax(a["gt_mm"]) - np.nanmin(a["gt_mm"]))


def paired(v: np.ndarray, pd: np.ndarray) -> str:
    """``v - pd`` per trial: the mean, its 95 % Student-t interval and the verdict."""
    from scipy import stats  # only the intervals need it

    d = v - pd
    half = float(stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d)))
    lo, hi = d.mean() - half, d.mean() + half
    verdict = "ahead" if hi < 0 else "behind" if lo > 0 else "tie"
    return f"{d.mean():+.2f} ({lo:+.2f} .. {hi:+.2f}) {verdict}"


def table_displacement(out: Path, labels: list[str]) -> None:
    print(
        "\n## 1. max stem displacement [mm], mean over trials; minus PD's, paired by trial "
        "(95 % interval, verdict)\n"
    )
    cs = cases(out)
    print("| controller | " + " | ".join(cs) + " |")
    print("|---|" + "---|" * len(cs))
    for lab in labels:
        cells = []
        for tr in cs:
            v = np.array([max_disp(a) for a in load(out, tr, lab)])
            pd = np.array([max_disp(a) for a in load(out, tr, "pd")])
            cell = f"{v.mean():.2f}" if len(v) else "-"
            if lab != "pd" and len(v) == len(pd) > 1:
                cell += " " + paired(v, pd)
            cells.append(cell)
        print(f"| {lab} | " + " | ".join(cells) + " |")


def first_contact(a: dict) -> int:
    return int(np.flatnonzero(np.isfinite(a["gt_mm"]))[0])


def table_reference(out: Path, labels: list[str]) -> None:
    print("\n## 2. the controller's reference minus the truth [mm] (mean; min .. max)\n")
    print(
        "| case | controller | ref - true at the frame it is fixed | ref - true first contact "
        "| frame fixed (after first contact) | neighbour N then |"
    )
    print("|---|---|---|---|---|---|")
    for tr in cases(out):
        for lab in labels:
            rows = []
            for a in load(out, tr, lab):
                r = a["reference_mm"]
                if not np.isfinite(r).any():
                    continue
                k = int(np.flatnonzero(np.isfinite(r))[0])
                k0 = first_contact(a)
                rows.append(
                    (r[k] - a["gt_mm"][k], r[k] - a["gt_mm"][k0], k - k0, a["neighbour_n"][k])
                )
            if not rows:
                continue
            m = np.array(rows)
            cells = [
                f"{m[:, j].mean():+.2f} ({m[:, j].min():+.2f} .. {m[:, j].max():+.2f})"
                for j in (0, 1)
            ]
            print(
                f"| {tr} | {lab} | {cells[0]} | {cells[1]} | {m[:, 2].mean():.1f} | "
                f"{m[:, 3].mean():.2f} |"
            )


def phase_stats(a: dict, parts: int = 3) -> list[tuple[float, float, float, float]]:
    """Per phase (equal thirds of the frames from first contact): mean |gt - gt_0|, the share
    of frames with the decided rate at its limit, rate sign changes, mean decided rate."""
    k0 = first_contact(a)
    gt, dec = a["gt_mm"][k0:], a["decided"][k0:]
    lim = float(a["max_rate"])
    out = []
    for idx in np.array_split(np.arange(len(gt)), parts):
        g, d = gt[idx] - gt[0], dec[idx]
        sat = float(np.mean(np.abs(d) >= 0.999 * lim)) if np.isfinite(lim) else 0.0
        flips = int(np.sum(np.diff(np.sign(d[np.abs(d) > 1e-6])) != 0))
        out.append((float(np.nanmean(np.abs(g))), sat, flips, float(np.mean(d))))
    return out


def table_phases(out: Path, labels: list[str]) -> None:
    print(
        "\n## 3. per third of the push from first contact: mean |s - s_0| [mm] / "
        "share at max_rate / rate sign flips / mean rate [rad/s]\n"
    )
    print("| case | controller | first third | second third | last third |")
    print("|---|---|---|---|---|")
    for tr in cases(out):
        for lab in labels:
            runs = load(out, tr, lab)
            if not runs:
                continue
            st = np.array([phase_stats(a) for a in runs]).mean(axis=0)
            cells = [f"{p[0]:.2f} / {p[1]:.0%} / {p[2]:.1f} / {p[3]:+.2f}" for p in st]
            print(f"| {tr} | {lab} | " + " | ".join(cells) + " |")


def table_extremes(out: Path, labels: list[str]) -> None:
    print(
        "\n## 3b. the stem's excursion from its first-contact location s_0 [mm]: most toward "
        "the base (min; mm grow toward the tip) and the tip (max), the frame of the larger "
        "(from first contact, of n), and the frame the paired PD trial is first passed by 0.5 mm\n"
    )
    print(
        "| case | controller | min s - s_0 | max s - s_0 | frame of the extreme | "
        "behind PD from frame |"
    )
    print("|---|---|---|---|---|---|")
    for tr in cases(out):
        pds = load(out, tr, "pd")
        for lab in labels:
            rows = []
            for i, a in enumerate(load(out, tr, lab)):
                k0 = first_contact(a)
                g = a["gt_mm"][k0:] - a["gt_mm"][k0]
                ke = int(np.nanargmax(np.abs(g)))
                behind = np.nan
                if i < len(pds):
                    p = pds[i]["gt_mm"][first_contact(pds[i]) :]
                    n = min(len(p), len(g))
                    worse = np.abs(g[:n]) > np.abs(p[:n] - p[0]) + 0.5
                    behind = float(np.argmax(worse)) if worse.any() else np.nan
                rows.append((np.nanmin(g), np.nanmax(g), ke, len(g), behind))
            if not rows:
                continue
            m = np.array(rows, float)
            print(
                f"| {tr} | {lab} | {m[:, 0].mean():+.2f} | {m[:, 1].mean():+.2f} | "
                f"{m[:, 2].mean():.0f} of {m[:, 3].mean():.0f} | "
                f"{np.nanmean(m[:, 4]) if np.isfinite(m[:, 4]).any() else float('nan'):.0f} "
                f"({int(np.isfinite(m[:, 4]).sum())}/{len(m)}) |"
            )


def table_neighbours(out: Path, labels: list[str]) -> None:
    print(
        f"\n## 4. neighbours on the finger: frames > {NEIGHBOUR_N} N / peak N / "
        "median location [mm] / frames > 0.3 N per third of the push / estimate - truth "
        "there [mm]\n"
    )
    print("| case | controller | frames | peak | location | per third | est - true |")
    print("|---|---|---|---|---|---|---|")
    for tr in cases(out):
        for lab in labels:
            rows = []
            for a in load(out, tr, lab):
                k0 = first_contact(a)
                f, loc = a["neighbour_n"][k0:], a["neighbour_mm"][k0:]
                on = f > NEIGHBOUR_N
                thirds = [int(on[i].sum()) for i in np.array_split(np.arange(len(f)), 3)]
                err = (a["estimate_mm"] - a["gt_mm"])[k0:][on]
                rows.append(
                    (
                        on.sum(),
                        f.max(),
                        np.nanmedian(loc[on]) if on.any() else np.nan,
                        *thirds,
                        np.nanmean(err) if on.any() else np.nan,
                    )
                )
            if not rows:
                continue
            m = np.array(rows, float)
            th = "/".join(f"{x:.1f}" for x in np.nanmean(m[:, 3:6], axis=0))
            print(
                f"| {tr} | {lab} | {m[:, 0].mean():.1f} | {m[:, 1].mean():.2f} | "
                f"{np.nanmean(m[:, 2]):.1f} | {th} | {np.nanmean(m[:, 6]):+.2f} |"
            )


def table_reading(out: Path, labels: list[str]) -> None:
    print(
        "\n## 5. the controller's reading of the present frame minus the truth [mm] / the "
        "neighbours' mean force [N], per third of the push from first contact\n"
    )
    print("| case | controller | first third | second third | last third |")
    print("|---|---|---|---|---|")
    for tr in cases(out):
        for lab in labels:
            runs = [a for a in load(out, tr, lab) if np.isfinite(a["reference_mm"]).any()]
            if not runs:
                continue
            st = []
            for a in runs:
                k0 = first_contact(a)
                err, f = (a["estimate_mm"] - a["gt_mm"])[k0:], a["neighbour_n"][k0:]
                parts = np.array_split(np.arange(len(err)), 3)
                st.append([(np.nanmean(err[i]), np.mean(f[i])) for i in parts])
            m = np.nanmean(np.array(st), axis=0)
            cells = [f"{e:+.2f} / {n:.2f}" for e, n in m]
            print(f"| {tr} | {lab} | " + " | ".join(cells) + " |")


def table_prediction(out: Path, labels: list[str], delay: str) -> None:
    d = delay_from(delay).total_frames
    print(
        f"\n## 6. d-FPC's predicted change of the location over the frames its gains read "
        f"(t+{d + 1} .. t+{d + 5}: pred - reading at t) against the change its reading then "
        "shows (reading at t+j - reading at t) [mm], per third of the push; the oracles are "
        "left out (they roll out from the simulator's present, not from the image's frame)\n"
    )
    print("| case | controller | first third | second third | last third |")
    print("|---|---|---|---|---|")
    for tr in cases(out):
        for lab in labels:
            runs = load(out, tr, lab)
            runs = [a for a in runs if np.isfinite(a.get("prediction_mm", np.nan)).any()]
            if not runs or lab.startswith("oracle"):
                continue
            st = []
            for a in runs:
                k0, n = first_contact(a), len(a["gt_mm"])
                P, e = a["prediction_mm"], a["estimate_mm"]
                row = []
                for idx in np.array_split(np.arange(k0, n), 3):
                    pc, rc = [], []
                    for j in range(d + 1, d + 6):
                        k = idx[(idx + j < n)]
                        pc.append(P[k, j - 1] - e[k])
                        rc.append(e[k + j] - e[k])
                    row.append((np.nanmean(np.concatenate(pc)), np.nanmean(np.concatenate(rc))))
                st.append(row)
            m = np.nanmean(np.array(st), axis=0)
            cells = [f"{p:+.2f} vs {r:+.2f}" for p, r in m]
            print(f"| {tr} | {lab} | " + " | ".join(cells) + " |")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=["record", "report"])
    ap.add_argument("out", type=Path)
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--seed", type=int, default=31)
    ap.add_argument("--delay", default="lab")
    ap.add_argument("--controllers", default=",".join(CONTROLLERS))
    ap.add_argument("--scene", choices=["cluster", "single"], default="cluster")
    a = ap.parse_args(argv)
    labels = a.controllers.split(",")
    if a.what == "record":
        record(a.out, a.trials, a.seed, a.delay, labels, a.scene)
    else:
        warnings.simplefilter("ignore", RuntimeWarning)  # NaN means where nothing presses
        for table in (
            table_displacement,
            table_reference,
            table_phases,
            table_extremes,
            table_neighbours,
            table_reading,
        ):
            table(a.out, labels)
        table_prediction(a.out, labels, a.delay)


if __name__ == "__main__":
    main()
