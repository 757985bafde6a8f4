"""Paired comparisons of controllers in a benchmark: trial ``i`` of a case draws the same scene
for every controller, so two controllers are compared trial by trial - the mean difference of
their max stem displacement with its Student-t interval and a verdict (ahead, behind, tie) - so
that a difference inside the trials' spread reads as a tie, not a win."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from strawpush.control.registry import PRIVILEGED, controller_entry

__all__ = ["compare_pairs", "comparison_table"]


def _pairs(names: Sequence[str]) -> list[tuple[str, str]]:
    """The comparisons reported per case: every controller against open loop, every other one
    against PD, d-FPC against each privileged controller."""
    out = [(c, "open_loop") for c in names if c != "open_loop"]
    out += [(c, "pd") for c in names if c not in ("open_loop", "pd")]
    out += [("dfpc", c) for c in names if c in PRIVILEGED and "dfpc" in names]
    return [(a, b) for a, b in out if b in names]


def compare_pairs(records: Sequence[dict], src: str = "gt", level: float = 0.95) -> list[dict]:
    """Paired comparisons of the max displacement per case (:func:`_pairs`).

    Trial ``i`` of a case draws the same scene for every controller, so controller A is compared
    with B on the trials both finished (status ``ok``), pair by pair: the mean of the
    differences A - B with its two-sided ``level`` Student-t interval, the ratio of the means
    A / B, and a verdict - ``ahead`` (the whole interval below 0: A holds the stem better),
    ``behind`` (above 0), ``tie`` (the interval holds 0), or ``too few trials`` (fewer than 2
    pairs: no interval)."""
    from scipy import stats  # only the report's intervals need it

    by: dict[str, dict[str, dict[int, float]]] = {}
    for r in records:
        if r.get("status") == "ok":
            v = r[src]["max_displacement_mm"]  # every trial file holds it (run.read_trial)
            by.setdefault(r["case"], {}).setdefault(r["controller"], {})[r["trial"]] = v
    out = []
    for case, d in by.items():
        names = sorted(d, key=lambda c: controller_entry(c).order)
        for a, b in _pairs(names):
            trials = sorted(set(d[a]) & set(d[b]))
            va = np.array([d[a][t] for t in trials], dtype=float)
            vb = np.array([d[b][t] for t in trials], dtype=float)
            keep = np.isfinite(va) & np.isfinite(vb)
            va, vb = va[keep], vb[keep]
            n = int(va.size)
            rec: dict[str, Any] = {"case": case, "a": a, "b": b, "n": n}
            diff = va - vb
            if n:
                rec.update(
                    mean_a=float(va.mean()), mean_b=float(vb.mean()), diff=float(diff.mean())
                )
                rec["ratio"] = float(va.mean() / vb.mean()) if vb.mean() else float("nan")
            if n < 2:
                rec["verdict"] = "too few trials"
            else:
                half = float(stats.t.ppf(0.5 + level / 2, n - 1) * diff.std(ddof=1) / np.sqrt(n))
                lo, hi = rec["diff"] - half, rec["diff"] + half
                rec.update(ci_lo=lo, ci_hi=hi, level=level)
                rec["verdict"] = "ahead" if hi < 0 else "behind" if lo > 0 else "tie"
            out.append(rec)
    return out


def comparison_table(comps: Sequence[dict]) -> str:
    """:func:`compare_pairs` as a Markdown table."""
    lines = [
        "| case | A vs B | pairs | A [mm] | B [mm] | A - B [mm] (95 % interval) | A / B | A is |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in comps:
        if "diff" not in c:
            lines.append(
                f"| {c['case']} | {c['a']} vs {c['b']} | 0 | - | - | - | - | {c['verdict']} |"
            )
            continue
        ci = f" ({c['ci_lo']:+.2f} .. {c['ci_hi']:+.2f})" if "ci_lo" in c else ""
        lines.append(
            f"| {c['case']} | {c['a']} vs {c['b']} | {c['n']} | {c['mean_a']:.2f} | "
            f"{c['mean_b']:.2f} | {c['diff']:+.2f}{ci} | {c['ratio']:.2f} | {c['verdict']} |"
        )
    return "\n".join(lines)
