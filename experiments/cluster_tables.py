"""The tables of ``experiments/cluster_diagnosis.py report OUT`` (its docstring says what each
measures), from the per-trial ``.npz`` files its ``record`` writes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from strawpush.core.constants import TACTILE_FPS
from strawpush.core.delays import delay_from

NEIGHBOUR_N = 0.3  # a neighbour "presses" above this force [N] (docs/models.md)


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


def heading(title: str, columns: list[str]) -> None:
    print(f"\n## {title}\n")
    print("| " + " | ".join(columns) + " |")
    print("|" + "---|" * len(columns))


def table_displacement(out: Path, labels: list[str], delay: str = "lab") -> None:
    cs = cases(out)
    title = "1. max stem displacement [mm]; minus PD's, paired by trial (95 % interval, verdict)"
    heading(title, ["controller", *cs])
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


def table_reference(out: Path, labels: list[str], delay: str = "lab") -> None:
    cols = ["ref - true at the frame it is fixed", "ref - true first contact"]
    cols += ["frame fixed (after first contact)", "neighbour N then"]
    heading("2. the reference minus the truth [mm] (mean; min .. max)", ["case", "ctrl", *cols])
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


def thirds_table(out: Path, labels: list[str], title: str, stats, fmt: str, keep=None) -> None:
    """Per case and controller the mean over trials of ``stats(a)`` (one tuple per third of
    the push from first contact), each third's tuple written with ``fmt``."""
    heading(title, ["case", "controller", "first third", "second third", "last third"])
    for tr in cases(out):
        for lab in labels:
            runs = [a for a in load(out, tr, lab) if keep is None or keep(lab, a)]
            if runs:
                m = np.nanmean(np.array([stats(a) for a in runs], float), axis=0)
                print(f"| {tr} | {lab} | " + " | ".join(fmt.format(*p) for p in m) + " |")


def table_phases(out: Path, labels: list[str], delay: str = "lab") -> None:
    title = (
        "3. per third of the push from first contact: mean |s - s_0| [mm] / share at max_rate "
        "/ rate sign flips / mean rate [rad/s]"
    )
    thirds_table(out, labels, title, phase_stats, "{:.2f} / {:.0%} / {:.1f} / {:+.2f}")


def table_extremes(out: Path, labels: list[str], delay: str = "lab") -> None:
    title = (
        "3b. the stem's excursion from its first-contact location s_0 [mm]: most toward "
        "the base (min; mm grow toward the tip) and the tip (max), the frame of the larger "
        "(from first contact, of n), and the frame the paired PD trial is first passed by 0.5 mm"
    )
    cols = ["min s - s_0", "max s - s_0", "frame of the extreme", "behind PD from frame"]
    heading(title, ["case", "controller", *cols])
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


def table_neighbours(out: Path, labels: list[str], delay: str = "lab") -> None:
    title = f"4. neighbours on the finger, above {NEIGHBOUR_N} N"
    cols = ["frames", "peak N", "median location [mm]", "frames per third", "est - true [mm]"]
    heading(title, ["case", "controller", *cols])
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


def reading_stats(a: dict) -> list[tuple[float, float]]:
    """Per third: the reading minus the truth [mm] and the neighbours' mean force [N]."""
    k0 = first_contact(a)
    err, f = (a["estimate_mm"] - a["gt_mm"])[k0:], a["neighbour_n"][k0:]
    return [(np.nanmean(err[i]), np.mean(f[i])) for i in np.array_split(np.arange(len(err)), 3)]


def table_reading(out: Path, labels: list[str], delay: str = "lab") -> None:
    title = (
        "5. the controller's reading of the present frame minus the truth [mm] / the "
        "neighbours' mean force [N], per third of the push from first contact"
    )
    reads = lambda lab, a: np.isfinite(a["reference_mm"]).any()  # noqa: E731
    thirds_table(out, labels, title, reading_stats, "{:+.2f} / {:.2f}", reads)


def prediction_stats(a: dict, d: int) -> list[tuple[float, float]]:
    """Per third: the predicted change over frames t+d+1 .. t+d+5 and the reading's."""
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
    return row


def table_prediction(out: Path, labels: list[str], delay: str) -> None:
    d = delay_from(delay).total_frames
    title = (
        f"6. d-FPC's predicted change of the location over the frames its gains read "
        f"(t+{d + 1} .. t+{d + 5}: pred - reading at t) against the change its reading then "
        "shows (reading at t+j - reading at t) [mm], per third of the push; the oracles are "
        "left out (they roll out from the simulator's present, not from the image's frame)"
    )

    def predicts(lab: str, a: dict) -> bool:
        p = a.get("prediction_mm")
        return not lab.startswith("oracle") and p is not None and bool(np.isfinite(p).any())

    thirds_table(
        out, labels, title, lambda a: prediction_stats(a, d), "{:+.2f} vs {:+.2f}", predicts
    )


def table_angle(out: Path, labels: list[str], delay: str = "lab") -> None:
    dt = 1.0 / TACTILE_FPS
    title = (
        "7. the reading's error against the wrist's residual turn (the applied rate "
        "integrated; frames from 10 after first contact, all closed-loop controllers but the "
        "oracle pooled): least-squares slope, correlation, mean error per quartile of the turn"
    )
    cols = ["mm per degree", "r", "turn quartiles [deg]", "mean error per quartile [mm]"]
    heading(title, ["case", *cols])
    for tr in cases(out):
        xs, ys = [], []
        for lab in labels:
            if lab in ("open_loop", "oracle"):
                continue
            for a in load(out, tr, lab):
                k0 = first_contact(a)
                turn = np.degrees(np.cumsum(a["rate"]) * dt)[k0 + 10 :]
                err = (a["estimate_mm"] - a["gt_mm"])[k0 + 10 :]
                ok = np.isfinite(err)
                xs.append(turn[ok])
                ys.append(err[ok])
        if not xs:
            continue
        x, y = np.concatenate(xs), np.concatenate(ys)
        slope = np.polyfit(x, y, 1)[0]
        q = np.percentile(x, [0, 25, 50, 75, 100])
        means = [y[(x >= q[i]) & (x <= q[i + 1])].mean() for i in range(4)]
        print(
            f"| {tr} | {slope:.3f} | {np.corrcoef(x, y)[0, 1]:.2f} | "
            + " / ".join(f"{v:.0f}" for v in q)
            + " | "
            + " / ".join(f"{v:+.2f}" for v in means)
            + " |"
        )


#: in the order the report prints them
TABLES = (
    table_displacement,
    table_reference,
    table_phases,
    table_extremes,
    table_neighbours,
    table_reading,
    table_prediction,
    table_angle,
)
