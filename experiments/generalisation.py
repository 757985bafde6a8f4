"""The generalisation table: Table I (single stem, linear push, zones 1-3) on scene variants
nobody tuned on - open loop, PD and d-FPC with the shipped gains and models.

    python experiments/generalisation.py OUT [--trials 2] [--workers 2] [--variants a,b,...]
        [--delay ideal|lab|KEY=VALUE,...]

Runs ``strawpush bench --tables I --variant V`` for the nominal scene and every variant of
:data:`strawpush.bench.variants.VARIANTS` (stem stiffness x0.5 / x2, 40 g berry, membrane
stiffness x0.67 / x1.5, the contact 3 mm toward the tip), each into ``OUT/<variant>`` (resumable:
a finished folder is read, not run again), then writes ``OUT/generalisation.md`` and
``OUT/generalisation.json``: per variant and zone the max displacement [mm, ground truth] of
each controller, d-FPC / PD, whether d-FPC beats PD (a lower mean max displacement) and the
paired verdict at 95 % (``strawpush.bench.compare``: ahead, behind, tie), the slips
(both counts, :mod:`strawpush.bench.metrics`), and the share of variant-zones where d-FPC beats
PD (the nominal rows are shown for reference and not counted).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from strawpush.bench.report import result_key
from strawpush.bench.run import bench_config, run_bench
from strawpush.bench.variants import VARIANTS

CONTROLLERS = ("open_loop", "pd", "dfpc")


def _args(argv: list[str]) -> tuple[Path, int, int, list[str], str | None]:
    if not argv or argv[0].startswith("-"):
        sys.exit(__doc__)
    out, trials, workers, variants = Path(argv[0]), 2, 2, ["nominal", *VARIANTS]
    delay = None
    it = iter(argv[1:])
    for flag in it:
        val = next(it, None)
        if val is None or flag not in ("--trials", "--workers", "--variants", "--delay"):
            sys.exit(f"unknown or incomplete option {flag!r}\n{__doc__}")
        if flag == "--delay":
            delay = val
        elif flag == "--trials":
            trials = int(val)
        elif flag == "--workers":
            workers = int(val)
        else:
            variants = val.split(",")
    return out, trials, workers, variants, delay


def run_variant(
    out: Path, variant: str, trials: int, workers: int, delay: str | None = None
) -> dict:
    cfg = bench_config(
        list(CONTROLLERS),
        trials=trials,
        variant=None if variant == "nominal" else variant,
        delay=delay,
    )
    return run_bench(
        out / variant, cfg, tables=["I"], workers=workers, progress=False, plots=False, quiet=True
    )


def rows_of(variant: str, res: dict) -> list[dict]:
    """One row per zone: the controllers' ground-truth metrics and d-FPC vs PD."""
    by: dict[int, dict[str, dict]] = {}
    for r in res["rows"]:
        by.setdefault(r["zone"], {})[r["controller"]] = r
    verdict = {
        int(c["case"].rsplit("zone", 1)[1]): c["verdict"]
        for c in res["comparisons_gt"]
        if (c["a"], c["b"]) == ("dfpc", "pd")
    }
    out = []
    for zone in sorted(by):
        d = by[zone]
        row: dict = {"variant": variant, "zone": zone}
        for c in CONTROLLERS:
            for src in ("gt", "clm"):
                row[f"{c}_{src}_disp"] = d[c][result_key(src, "max_displacement_mm")]
            row[f"{c}_slips"] = d[c][result_key("gt", "slip_instances")]
            row[f"{c}_slips_authors"] = d[c][result_key("gt", "slip_instances_authors")]
            row[f"{c}_ok"] = f"{d[c]['ok']}/{d[c]['trials']}"
        row["dfpc_over_pd"] = row["dfpc_gt_disp"] / row["pd_gt_disp"]
        row["dfpc_beats_pd"] = bool(row["dfpc_gt_disp"] < row["pd_gt_disp"])
        row["dfpc_beats_pd_clm"] = bool(row["dfpc_clm_disp"] < row["pd_clm_disp"])
        row["dfpc_vs_pd"] = verdict.get(zone, "-")
        out.append(row)
    return out


def table(rows: list[dict], trials: int, delay: str | None = None) -> str:
    lines = [
        f"Table I (single stem, linear push), loop {delay or 'ideal'}, {trials} trials per "
        "point; max displacement "
        "[mm, ground truth], slips (1 mm/frame | authors' normalisation).",
        "",
        "| variant | zone | open loop | PD | d-FPC | d-FPC / PD | d-FPC beats PD | "
        "paired, 95 % | beats (from CLM) | slips OL | slips PD | slips d-FPC |",
        "|---" * 12 + "|",
    ]
    for r in rows:
        sl = [f"{r[f'{c}_slips']:.1f} \\| {r[f'{c}_slips_authors']:.1f}" for c in CONTROLLERS]
        lines.append(
            f"| {r['variant']} | {r['zone']} | {r['open_loop_gt_disp']:.2f} | "
            f"{r['pd_gt_disp']:.2f} | {r['dfpc_gt_disp']:.2f} | {r['dfpc_over_pd']:.2f} | "
            f"{'yes' if r['dfpc_beats_pd'] else 'no'} | {r['dfpc_vs_pd']} | "
            f"{'yes' if r['dfpc_beats_pd_clm'] else 'no'} | {' | '.join(sl)} |"
        )
    counted = [r for r in rows if r["variant"] != "nominal"]
    if counted:
        k = sum(r["dfpc_beats_pd"] for r in counted)
        kc = sum(r["dfpc_beats_pd_clm"] for r in counted)
        ka = sum(r["dfpc_vs_pd"] == "ahead" for r in counted)
        lines += [
            "",
            f"d-FPC beats PD in {k} of {len(counted)} variant-zones "
            f"({100.0 * k / len(counted):.0f} %; from the CLM estimate: {kc} of {len(counted)}, "
            f"{100.0 * kc / len(counted):.0f} %); ahead at 95 % in {ka}; the nominal rows are "
            "not counted.",
        ]
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    out, trials, workers, variants, delay = _args(argv)
    rows: list[dict] = []
    for v in variants:
        rows += rows_of(v, run_variant(out, v, trials, workers, delay))
    md = table(rows, trials, delay)
    (out / "generalisation.md").write_text(md)
    rec = {"trials": trials, "delay": delay, "rows": rows}
    (out / "generalisation.json").write_text(json.dumps(rec, indent=1))
    print(md)
    print(f"wrote {out / 'generalisation.md'}, {out / 'generalisation.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
