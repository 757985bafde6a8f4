"""Paired controller comparisons in the benchmark report: intervals and verdicts."""

import numpy as np
import pytest

from strawpush.bench.compare import compare_pairs, comparison_table


def _rec(ctrl: str, trial: int, disp: float, status: str = "ok", case: str = "I/c") -> dict:
    return {"case": case, "controller": ctrl, "trial": trial, "status": status,
            "gt": {"max_displacement_mm": disp}}  # fmt: skip


def _find(comps: list[dict], a: str, b: str) -> dict:
    (c,) = [c for c in comps if (c["a"], c["b"]) == (a, b)]
    return c


def test_consistent_difference_is_ahead_and_interval_is_student_t():
    ol = [15.0, 16.0, 14.0, 15.5, 16.5]
    pd = [7.0, 6.0, 7.5, 6.5, 7.2]
    dfpc = [p - d for p, d in zip(pd, [1.0, 1.2, 0.8, 1.1, 0.9], strict=True)]
    recs = [_rec("open_loop", i, v) for i, v in enumerate(ol)]
    recs += [_rec("pd", i, v) for i, v in enumerate(pd)]
    recs += [_rec("dfpc", i, v) for i, v in enumerate(dfpc)]
    c = _find(compare_pairs(recs), "dfpc", "pd")
    diff = np.array(dfpc) - np.array(pd)
    half = 2.7764451 * diff.std(ddof=1) / np.sqrt(5)  # t(0.975, 4)
    assert c["n"] == 5 and c["verdict"] == "ahead"
    assert c["diff"] == pytest.approx(diff.mean())
    assert (c["ci_lo"], c["ci_hi"]) == pytest.approx((diff.mean() - half, diff.mean() + half))
    assert c["ratio"] == pytest.approx(np.mean(dfpc) / np.mean(pd))
    assert _find(compare_pairs(recs), "pd", "open_loop")["verdict"] == "ahead"
    # the reverse direction reads as behind
    swapped = [{**r, "controller": {"pd": "dfpc", "dfpc": "pd"}.get(r["controller"],
               r["controller"])} for r in recs]  # fmt: skip
    assert _find(compare_pairs(swapped), "dfpc", "pd")["verdict"] == "behind"


def test_small_win_inside_the_spread_is_a_tie():
    pd = [7.0, 5.0, 8.0, 6.0]
    dfpc = [6.9, 5.2, 7.8, 6.0]  # 0.03 mm better on average, differences of both signs
    recs = [_rec("pd", i, v) for i, v in enumerate(pd)]
    recs += [_rec("dfpc", i, v) for i, v in enumerate(dfpc)]
    c = _find(compare_pairs(recs), "dfpc", "pd")
    assert c["diff"] < 0 and c["verdict"] == "tie" and c["ci_lo"] < 0 < c["ci_hi"]


def test_pairs_only_trials_both_finished_and_one_pair_gives_no_interval():
    recs = [_rec("pd", 0, 7.0), _rec("pd", 1, 6.0), _rec("dfpc", 0, 5.0),
            _rec("dfpc", 1, 1.0, status="failed")]  # fmt: skip
    c = _find(compare_pairs(recs), "dfpc", "pd")
    assert c["n"] == 1 and c["verdict"] == "too few trials" and "ci_lo" not in c
    assert c["mean_b"] == 7.0  # trial 1 of PD has no partner and is left out
    assert "too few trials" in comparison_table([c])
