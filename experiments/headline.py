"""The headline comparison of docs/results.md and the README: the lab loop beside the ideal one.

    python experiments/headline.py LAB/results.json IDEAL/results.json [--pd-tuned PD/results.json]

Per case (Tables I-III; Table II's linear pushes are Table I's and are left out) and loop: the
mean max stem displacement [mm, ground truth] of open loop, PD, d-FPC and the privileged oracle
(``oracle_dfpc``, when the run has it), and the ratios the benchmark issue sets targets on -
d-FPC / open loop, PD / d-FPC, d-FPC / oracle - and the paired verdict of d-FPC against PD
(``strawpush.bench.compare``: ahead, behind or tie at 95 %, trial by trial over the same
scenes), then each target, met or missed, with its measured figure. ``--pd-tuned``: a run of PD
with other gains (e.g. tuned for the lab loop) on the lab loop, compared with d-FPC as a second
PD column; the verdict is then against that PD.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from strawpush.bench.compare import compare_pairs
from strawpush.bench.report import result_key


def _by_case(res: dict) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for r in res["rows"]:
        if r["case"].startswith("II/single/linear"):
            continue
        out.setdefault(r["case"], {})[r["controller"]] = r[result_key("gt", "max_displacement_mm")]
    return out


def _ratio(a: float | None, b: float | None) -> str:
    return "-" if a is None or b is None else f"{a / b:.2f}"


def _verdicts(res: dict, pd_run: dict) -> dict[str, dict]:
    """Per case: the paired comparison of ``res``'s d-FPC with ``pd_run``'s PD."""
    recs = [t for t in res["trials"] if t["controller"] == "dfpc"]
    recs += [t for t in pd_run["trials"] if t["controller"] == "pd"]
    return {c["case"]: c for c in compare_pairs(recs) if (c["a"], c["b"]) == ("dfpc", "pd")}


def _verdict_text(c: dict | None) -> str:
    if c is None or "ci_lo" not in c:
        return "-" if c is None else c["verdict"]
    return f"{c['verdict']} ({c['ci_lo']:+.2f} .. {c['ci_hi']:+.2f})"


def rows(res: dict, pd_tuned: dict | None = None) -> list[dict]:
    tuned = _by_case(pd_tuned) if pd_tuned else {}
    verdicts = _verdicts(res, pd_tuned or res)
    out = []
    for case, d in _by_case(res).items():
        r = {
            "case": case,
            "open_loop": d.get("open_loop"),
            "pd": d.get("pd"),
            "dfpc": d.get("dfpc"),
            "oracle": d.get("oracle_dfpc"),
            "pd_tuned": tuned.get(case, {}).get("pd"),
            "vs_pd": verdicts.get(case),
        }
        out.append(r)
    return out


def table(lab: list[dict], ideal: list[dict], tuned: bool) -> str:
    head = "| case | loop | open loop | PD | "
    head += "PD (lab-tuned) | " if tuned else ""
    head += "d-FPC | oracle | d-FPC / OL | PD / d-FPC | d-FPC / oracle | "
    head += "d-FPC vs PD" + (" (lab: the lab-tuned PD)" if tuned else "")
    head += ": d-FPC - PD [mm] (95 %) |"
    lines = [head, "|---" * (head.count("|") - 1) + "|"]
    for loop, rs in (("lab", lab), ("ideal", ideal)):
        for r in rs:
            cells = [r["case"], loop, f"{r['open_loop']:.2f}", f"{r['pd']:.2f}"]
            if tuned:
                cells.append("-" if r["pd_tuned"] is None else f"{r['pd_tuned']:.2f}")
            cells += [
                f"**{r['dfpc']:.2f}**",
                "-" if r["oracle"] is None else f"{r['oracle']:.2f}",
                _ratio(r["dfpc"], r["open_loop"]),
                _ratio(r["pd"], r["dfpc"]),
                _ratio(r["dfpc"], r["oracle"]),
                _verdict_text(r["vs_pd"]),
            ]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def targets(lab: list[dict]) -> str:
    t1 = [r for r in lab if r["case"].startswith("I/")]
    z = {r["case"].rsplit("zone", 1)[1]: r for r in t1}
    cc = next(r for r in lab if r["case"].startswith("III/cluster/circular"))

    def fmt(vals: list[float]) -> str:
        return " / ".join(f"{v:.2f}" for v in vals)

    ol = [r["dfpc"] / r["open_loop"] for r in t1]
    beats = [r["pd"] / r["dfpc"] for r in lab]
    ahead = sum(r["vs_pd"] is not None and r["vs_pd"]["verdict"] == "ahead" for r in lab)
    orc = [r["dfpc"] / r["oracle"] for r in t1 if r["oracle"]]
    out = [
        f"* d-FPC <= 0.3x open loop in every Table I zone: "
        f"{'met' if max(ol) <= 0.3 else 'missed'} ({fmt(ol)})",
        f"* d-FPC ahead of PD in every case of Tables I-III (paired, 95 %): "
        f"{'met' if ahead == len(lab) else 'missed'} ({ahead} of {len(lab)} ahead;"
        f" PD / d-FPC {min(beats):.2f}-{max(beats):.2f})",
        f"* >= 1.5x better than PD in Table I zones 1 and 3: "
        f"{'met' if min(z['1']['pd'] / z['1']['dfpc'], z['3']['pd'] / z['3']['dfpc']) >= 1.5 else 'missed'}"  # noqa: E501
        f" ({z['1']['pd'] / z['1']['dfpc']:.2f} / {z['3']['pd'] / z['3']['dfpc']:.2f})",
        f"* cluster circular <= 0.5x open loop: "
        f"{'met' if cc['dfpc'] / cc['open_loop'] <= 0.5 else 'missed'}"
        f" ({cc['dfpc'] / cc['open_loop']:.3f})",
    ]
    if orc:
        out.append(
            f"* d-FPC within 1.3x of the oracle in Table I: "
            f"{'met' if max(orc) <= 1.3 else 'missed'} ({fmt(orc)})"
        )
    return "\n".join(out)


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 4) or (len(argv) == 4 and argv[2] != "--pd-tuned"):
        raise SystemExit(__doc__)
    lab_res, ideal_res = (json.loads(Path(p).read_text()) for p in argv[:2])
    tuned = json.loads(Path(argv[3]).read_text()) if len(argv) == 4 else None
    lab, ideal = rows(lab_res, tuned), rows(ideal_res)
    print(table(lab, ideal, tuned is not None))
    print()
    print("Targets (lab loop):")
    print(targets(lab))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
