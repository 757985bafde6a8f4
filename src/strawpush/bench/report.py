"""The report of a finished benchmark: aggregates (mean +- std per case and controller), the
ratios to open loop, and the files ``results.json``, ``trials.csv``, ``table.md`` (like the
paper's tables) and ``plots/<case>.png`` (stem location and residual rate over time for trial 0
of every controller, like the paper's Figs. 4 and 5).

The privileged controllers (the oracles, :data:`~strawpush.control.registry.PRIVILEGED`: they
read the simulator's future, and d-FPC with an oracle predictor: its trials say so) are marked
everywhere: ``privileged (sim only)`` beside their name
in the Markdown tables, ``privileged: true`` on their rows and trials in ``results.json`` and a
``privileged`` column in ``trials.csv``.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from strawpush.bench.compare import compare_pairs, comparison_table
from strawpush.control.registry import PRIVILEGED, controller_entry, is_privileged
from strawpush.core.delays import delay_from, profile_of
from strawpush.core.files import write_atomic, write_json_atomic
from strawpush.sim.camera import camera_from

__all__ = [
    "METRICS",
    "aggregate",
    "controller_label",
    "figure",
    "markdown_table",
    "md_table",
    "plot_case",
    "ratio_table",
    "ratios",
    "report_markdown",
    "result_key",
    "save_figure",
    "write_csv",
    "write_report",
]

#: what the tables write beside a privileged controller's name
PRIVILEGED_MARK = "privileged (sim only)"

METRICS = (
    ("max_displacement_mm", "max disp. [mm]", 2),
    ("max_displacement_norm", "max disp. / L", 3),
    ("slip_instances", "slips", 1),
    ("slip_instances_authors", "slips (authors' norm.)", 1),
    ("displacement_integral_mm_s", "disp. integral [mm s]", 2),
    ("action_integral_rad", "action integral [rad]", 3),
    ("compute_ms_mean", "compute [ms/step]", 2),
)


def result_key(src: str, metric: str, stat: str = "mean") -> str:
    """The key of an aggregate in a row of :func:`aggregate` (``gt_max_displacement_mm_mean``:
    ``src`` gt | clm, a :data:`METRICS` key, ``stat`` mean | std): built here, read through
    this function everywhere."""
    return f"{src}_{metric}_{stat}"


def controller_label(name: str) -> str:
    """A controller's legend text: its registry label (its name when it has none), marked
    when it is privileged."""
    e = controller_entry(name)
    return (e.label or name) + (f" - {PRIVILEGED_MARK}" if e.privileged else "")


def _privileged(record: dict) -> bool:
    """A trial of a privileged controller, or of one privileged by its settings (d-FPC with an
    oracle predictor: the trial says so)."""
    return is_privileged(record["controller"]) or bool(record.get("privileged"))


def aggregate(records: Sequence[dict]) -> list[dict]:
    """Mean and std per (case, controller) over the trials with status ``ok``."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        groups.setdefault((r["case"], r["controller"]), []).append(r)
    rows = []
    for (case, ctrl), rs in groups.items():
        ok = [r for r in rs if r.get("status") == "ok"]
        row: dict[str, Any] = {
            "case": case,
            "table": rs[0]["table"],
            "scene": rs[0]["scene"],
            "trajectory": rs[0]["trajectory"],
            "zone": rs[0]["zone"],
            "controller": ctrl,
            "trials": len(rs),
            "ok": len(ok),
            "untouched": sum(r.get("status") == "untouched" for r in rs),
            "failed": sum(r.get("status") == "failed" for r in rs),
        }
        if any(_privileged(r) for r in rs):
            row["privileged"] = True
        for src in ("gt", "clm"):
            for key, _, _ in (*METRICS, ("compute_ms_median", "", 2)):
                # every trial file holds every metric (refused on read otherwise: run.read_trial)
                vals = np.array([r[src][key] for r in ok], dtype=float)
                vals = vals[np.isfinite(vals)]
                row[result_key(src, key)] = float(vals.mean()) if vals.size else float("nan")
                row[result_key(src, key, "std")] = float(vals.std()) if vals.size else float("nan")
        rows.append(row)
    rows.sort(key=lambda r: (r["table"], r["case"], controller_entry(r["controller"]).order))
    return rows


def ratios(rows: Sequence[dict], src: str = "gt") -> list[dict]:
    """Per case: every controller's max displacement and slips relative to open loop
    (``<name>_disp_ratio``, ...) and PD vs each oracle (ratios of the means; whether one
    controller is ahead of another is :func:`compare_pairs`' verdict)."""
    by: dict[str, dict[str, dict]] = {}
    for r in rows:
        by.setdefault(r["case"], {})[r["controller"]] = r
    out = []
    md = result_key(src, "max_displacement_mm")
    sl, sa = result_key(src, "slip_instances"), result_key(src, "slip_instances_authors")
    for case, d in by.items():
        if "open_loop" not in d:
            continue
        ol = d["open_loop"]
        rec: dict[str, Any] = {"case": case}
        for c, r in d.items():  # in the rows' order: the registry's
            if c != "open_loop":
                rec[f"{c}_disp_ratio"] = r[md] / ol[md] if ol[md] else float("nan")
                rec[f"{c}_slip_ratio"] = r[sl] / ol[sl] if ol[sl] else float("nan")
                rec[f"{c}_slip_ratio_authors"] = r[sa] / ol[sa] if ol[sa] else float("nan")
        for c in PRIVILEGED:
            if c in d and "pd" in d:
                rec[f"pd_over_{c}"] = d["pd"][md] / d[c][md] if d[c][md] else float("nan")
        out.append(rec)
    return out


def _pm(row: dict, src: str, key: str, nd: int) -> str:
    m, s = row[result_key(src, key)], row[result_key(src, key, "std")]
    if not np.isfinite(m):
        return "-"
    return f"{m:.{nd}f} ± {s:.{nd}f}"


def md_table(head: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """A Markdown table of the ``head`` cells and the ``rows`` of cells: every table of the
    benchmark, the sweeps and the comparisons."""
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return "\n".join(lines + ["| " + " | ".join(cells) + " |" for cells in rows])


def markdown_table(rows: Sequence[dict], src: str = "gt") -> str:
    """The tables like the paper's: one row per case and controller, mean ± std."""
    head = ["table", "scene", "push", "zone", "controller", "n"] + [h for _, h, _ in METRICS]
    return md_table(
        head,
        (
            [r["table"], r["scene"], r["trajectory"], str(r["zone"])]
            + [r["controller"] + (f" - {PRIVILEGED_MARK}" if r.get("privileged") else "")]
            + [f"{r['ok']}/{r['trials']}"]
            + [_pm(r, src, k, nd) for k, _, nd in METRICS]
            for r in rows
        ),
    )


def ratio_table(rat: Sequence[dict], comps: Sequence[dict] = ()) -> str:
    """Ratios of the means to open loop and to the oracles; the d-FPC vs PD column is the
    paired verdict of ``comps`` (:func:`compare_pairs`)."""
    verdict = {c["case"]: c["verdict"] for c in comps if (c["a"], c["b"]) == ("dfpc", "pd")}
    oracles = [c for c in PRIVILEGED if any(f"{c}_disp_ratio" in r for r in rat)]
    head = ["case", "PD / open loop (disp.)", "d-FPC / open loop (disp.)"]
    head += ["d-FPC / open loop (slips)", "d-FPC / open loop (slips, authors' norm.)"]
    head += ["d-FPC vs PD (paired)"]
    for c in oracles:
        head += [f"{c} / open loop (disp.), {PRIVILEGED_MARK}", f"PD / {c} (disp.)"]
    keys = ["pd_disp_ratio", "dfpc_disp_ratio", "dfpc_slip_ratio", "dfpc_slip_ratio_authors"]

    def f(x: Any) -> str:
        return "-" if x is None or not np.isfinite(x) else f"{x:.2f}"

    return md_table(
        head,
        (
            [r["case"], *(f(r.get(k)) for k in keys), verdict.get(r["case"], "-")]
            + [f(r.get(k)) for c in oracles for k in (f"{c}_disp_ratio", f"pd_over_{c}")]
            for r in rat
        ),
    )


def write_csv(path: Path, records: Sequence[dict]) -> None:
    """``trials.csv``: one row per trial and metric source (gt, clm), written atomically."""
    keys = [k for k, _, _ in METRICS] + ["compute_ms_median", "contact_fraction"]
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(["table", "case", "controller", "privileged", "trial", "status", "source", *keys])
    for r in records:
        priv = int(_privileged(r))
        for src in ("gt", "clm"):
            m = r.get(src, {})
            w.writerow(
                [r["table"], r["case"], r["controller"], priv, r["trial"], r["status"], src]
                + [m.get(k, "") for k in keys]
            )
    write_atomic(path, buf.getvalue())


def _loop_words(records: Sequence[dict]) -> str:
    """The loop and the camera the trials ran under, for a plot's title."""
    r = records[0] if records else {}
    d = delay_from(r.get("delay"))
    cam = camera_from(r["camera"]).name if r.get("camera") else "ideal"
    loop = profile_of(d) or f"custom ({d.describe()})"  # a profile by its name (docs/delays.md)
    return f"loop {loop}; camera {cam}"


def figure(*args: Any, **kwargs: Any) -> Any:
    """``plt.subplots(*args, **kwargs)`` on the Agg backend (no display): every figure of the
    benchmark, the sweeps and the demo."""
    import matplotlib  # optional plots: only the figures need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # after choosing the Agg backend

    return plt.subplots(*args, **kwargs)


def save_figure(fig: Any, path: Path, dpi: int = 110) -> None:
    """Write ``fig`` to ``path`` (its folder made, the format from its suffix) atomically
    (:func:`~strawpush.core.files.write_atomic`: a failed write leaves no temporary file) and
    close it."""
    import matplotlib.pyplot as plt  # loaded by figure() already

    buf = io.BytesIO()
    try:
        fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=dpi)
    finally:
        plt.close(fig)
    write_atomic(path, buf.getvalue())


def plot_case(path: Path, case: str, records: Sequence[dict]) -> None:
    """Stem location (ground truth, solid; CLM, dotted) and residual rate over time, trial 0;
    the title names the case, the trial, the loop and the camera."""
    fig, (a1, a2) = figure(2, 1, figsize=(7, 5.5), sharex=True)
    ref = None
    for r in records:
        if r.get("status") != "ok" or "series" not in r:
            continue
        s = r["series"]
        t = np.asarray(s["t"])
        col = controller_entry(r["controller"]).color
        gt = np.array([np.nan if v is None else v for v in s["gt_mm"]])
        cl = np.array([np.nan if v is None else v for v in s["clm_mm"]])
        label = controller_label(r["controller"])
        a1.plot(t, gt, color=col, label=f"{label} (ground truth)")
        a1.plot(t, cl, color=col, ls=":", lw=1)
        a2.plot(t, s["rate"], color=col, label=label)
        ref = r.get("reference_mm", ref)
    if ref is not None:
        a1.axhline(ref, color="k", lw=0.8, ls="--", label="reference contact")
    a1.set_ylabel("stem location [mm from lens]")
    trial = records[0]["trial"] if records else 0
    a1.set_title(
        f"{case}, trial {trial}: stem location (solid: simulator, dotted: CLM)\n"
        f"{_loop_words(records)}",
        fontsize=9,
    )
    a1.legend(fontsize=8, loc="best")
    a1.grid(alpha=0.3)
    a2.set_ylabel("residual rate a_res [rad/s]")
    a2.set_xlabel("time [s]")
    a2.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


def _add_table_two_linear(records: list[dict], tables: Sequence[str]) -> list[dict]:
    """Table I's linear pushes reported in Table II too; sorted by table, case, controller."""
    if "II" in tables:
        for r in list(records):
            if r["table"] == "I" and r["trajectory"] == "linear":
                records.append({**r, "table": "II", "case": r["case"].replace("I/", "II/", 1)})
    records.sort(key=lambda r: (r["table"], r["case"], r["controller"], r["trial"]))
    return records


def report_markdown(res: dict, config: dict) -> str:
    """``table.md`` of a finished run: notes on the oracles, the loop and the scene variant, the
    tables from the ground truth and from the CLM, the ratios and the paired comparisons."""
    rows, priv = res["rows"], res.get("privileged", [])
    note = ""
    if priv:
        note = (
            f"Rows marked *{PRIVILEGED_MARK}* ({', '.join(priv)}) read the simulator's future "
            "state: an upper bound, not a controller a real robot can run.\n\n"
        )
    if config.get("delay") is not None:
        d = config["delay"]
        note += (
            f"Loop delay: {d.get('name')} (sensing {d.get('sensing_frames')}, compute "
            f"{d.get('compute_frames')} frames, actuation tau {d.get('actuation_tau')}, jitter "
            f"{d.get('jitter_frames')}).\n\n"
        )
    if config.get("variant") is not None:
        vals = ", ".join(f"{k} = {v:g}" for k, v in (config.get("variant_settings") or {}).items())
        note += f"Scene variant: {config['variant']} ({vals}).\n\n"
    md = (
        note
        + "## Ground truth (simulator)\n\n"
        + markdown_table(rows, "gt")
        + "\n\n## From the CLM estimate\n\n"
        + markdown_table(rows, "clm")
        + "\n"
    )
    if res["ratios_gt"]:  # (a run without open loop has no ratios)
        md += "\n## Ratios (ground truth)\n\n"
        md += ratio_table(res["ratios_gt"], res["comparisons_gt"]) + "\n"
    if res["comparisons_gt"]:  # (nor a run of one controller comparisons)
        md += (
            "\n## Paired comparisons (ground truth, max displacement; lower is better)\n\n"
            "Each trial draws the same scene for every controller. *ahead*: the 95 % Student-t "
            "interval of the mean difference A - B lies below 0; *behind*: above 0; *tie*: it "
            "holds 0.\n\n" + comparison_table(res["comparisons_gt"]) + "\n"
        )
    return md


def write_report(
    out: Path,
    records: list[dict],
    config: dict,
    tables: Sequence[str],
    plots: bool = True,
    quiet: bool = False,
) -> dict:
    """Aggregate the trial records of a finished run and write its files into ``out``; returns
    the results dict (as written to ``results.json``)."""
    records = _add_table_two_linear(records, tables)
    rows = aggregate(records)
    res: dict[str, Any] = {
        "config": config,
        "tables": list(tables),
        "rows": rows,
        "ratios_gt": ratios(rows, "gt"),
        "ratios_clm": ratios(rows, "clm"),
        "comparisons_gt": compare_pairs(records, "gt"),
        "trials": [{k: v for k, v in r.items() if k != "series"} for r in records],
    }
    priv = sorted({r["controller"] for r in records if _privileged(r)})
    if priv:  # (absent when none: the results of a benchmark without oracles are as before)
        res["privileged"] = priv
    if config.get("delay") is not None:
        res["delay"] = config["delay"]
    if config.get("variant") is not None:
        res["variant"] = {"spec": config["variant"], "settings": config.get("variant_settings")}
    write_json_atomic(out / "results.json", res)
    write_csv(out / "trials.csv", records)
    md = report_markdown(res, config)
    write_atomic(out / "table.md", md)
    if plots:
        by: dict[str, list[dict]] = {}
        for r in records:
            if r["trial"] == 0:
                by.setdefault(r["case"], []).append(r)
        for case, rs in by.items():
            plot_case(out / "plots" / (case.replace("/", "_") + ".png"), case, rs)
    if not quiet:
        print(md)
        print(
            f"wrote {out / 'table.md'}, {out / 'results.json'}, {out / 'trials.csv'}"
            + (f", {out / 'plots'}/" if plots else "")
        )
    return res
