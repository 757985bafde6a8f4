"""The tables of docs/results.md from a benchmark folder's results.json.

    python experiments/results_tables.py out/bench/results.json > /tmp/tables.md

Per table (I, II, III) one row per case and controller: the ground-truth metrics (mean +- std
over the trials), the median compute time per step, and max displacement / slips from the
CLM's estimate; then the ratios to open loop.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from strawpush.bench.report import result_key

NAMES = {"open_loop": "open loop", "pd": "PD", "dfpc": "d-FPC"}
TABLES = {"I": ("single", "linear"), "II": ("single", "circular"), "III": ("cluster", None)}


def _pm(r: dict, key: str, fmt: str = ".2f") -> str:
    src, metric = key.split("_", 1)  # "gt_max_displacement_mm": source and metric
    return f"{r[result_key(src, metric)]:{fmt}} ± {r[result_key(src, metric, 'std')]:{fmt}}"


def tables(res: dict) -> str:
    out = []
    head = (
        "| push | zone | controller | max disp. [mm] | max disp. / L | slips | "
        "disp. integral [mm s] | action integral [rad] | compute [ms/step] | "
        "max disp. from CLM [mm] | slips from CLM |\n" + "|---" * 11 + "|"
    )
    for t, (scene, traj) in TABLES.items():
        rows = [
            r
            for r in res["rows"]
            if r["table"] == t and r["scene"] == scene and (traj is None or r["trajectory"] == traj)
        ]
        out += [f"#### Table {t}", "", head]
        for r in rows:
            out.append(
                f"| {r['scene']} {r['trajectory']} | {r['zone']} | {NAMES[r['controller']]} | "
                f"{_pm(r, 'gt_max_displacement_mm')} | "
                f"{_pm(r, 'gt_max_displacement_norm', '.3f')} | "
                f"{_pm(r, 'gt_slip_instances', '.1f')} | "
                f"{_pm(r, 'gt_displacement_integral_mm_s')} | "
                f"{_pm(r, 'gt_action_integral_rad', '.3f')} | "
                f"{r[result_key('gt', 'compute_ms_median')]:.2f} (median) | "
                f"{_pm(r, 'clm_max_displacement_mm')} | {_pm(r, 'clm_slip_instances', '.1f')} |"
            )
        out.append("")
    clm = {r["case"]: r for r in res["ratios_clm"]}
    vs_pd = {
        c["case"]: c["verdict"] for c in res["comparisons_gt"] if (c["a"], c["b"]) == ("dfpc", "pd")
    }
    out += [
        "#### Ratios to open loop (ground truth)",
        "",
        "| case | PD / OL max disp. | d-FPC / OL max disp. | d-FPC / OL slips | "
        "d-FPC vs PD (paired, 95 %) | d-FPC / OL (from CLM) |",
        "|---|---|---|---|---|---|",
    ]
    for r in res["ratios_gt"]:
        if r["case"].startswith("II/single/linear"):
            continue  # Table II's linear pushes are Table I's
        out.append(
            f"| {r['case']} | {r['pd_disp_ratio']:.2f} | {r['dfpc_disp_ratio']:.2f} | "
            f"{r['dfpc_slip_ratio']:.2f} | {vs_pd.get(r['case'], '-')} | "
            f"{clm[r['case']]['dfpc_disp_ratio']:.2f} |"
        )
    return "\n".join(out)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: python experiments/results_tables.py RESULTS_JSON")
    print(tables(json.loads(Path(sys.argv[1]).read_text())))
