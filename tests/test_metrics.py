"""Benchmark metrics on hand-made signals (docs/reference.md definitions)."""

import math

import numpy as np
import pytest

from strawpush.bench.metrics import (
    CALIBRATION_RANGE_MM,
    METRIC_KEYS,
    action_integral,
    authors_location,
    displacement_integral,
    fill_missed_frames,
    max_displacement,
    slip_instances,
    slip_instances_authors,
    timing,
    trial_metrics,
)
from strawpush.core.errors import ConfigError

DT = 1 / 60


def test_max_displacement_is_range_over_contact_frames():
    s = np.array([np.nan, 30.0, 31.0, 35.0, 29.5, np.nan, 100.0])
    assert max_displacement(s) == pytest.approx(100.0 - 29.5)
    assert max_displacement(s[:5]) == pytest.approx(35.0 - 29.5)
    assert math.isnan(max_displacement([np.nan, np.nan]))


def test_slip_instances_counts_jumps_above_threshold_only_between_contact_frames():
    # a ramp of 0.5 mm/frame, one 2 mm jump, one jump across a contact gap (not counted)
    s = np.array([10.0, 10.5, 11.0, 13.0, 13.5, np.nan, 20.0, 20.5])
    assert slip_instances(s, 1.0) == 1
    assert slip_instances(s, 0.4) == 5
    assert slip_instances(s, 3.0) == 0
    with pytest.raises(ConfigError, match="> 0"):
        slip_instances(s, 0.0)


def test_displacement_integral_from_first_contact():
    s = np.array([np.nan, 20.0, 21.0, 23.0, 20.0])
    assert displacement_integral(s, DT) == pytest.approx((0 + 1 + 3 + 0) * DT)
    assert math.isnan(displacement_integral([np.nan]))


def test_action_integral_uses_magnitudes():
    a = np.array([0.3, -0.3, 0.6, 0.0])
    assert action_integral(a, DT) == pytest.approx(1.2 * DT)
    with pytest.raises(ConfigError, match="NaN"):
        action_integral([0.1, np.nan])


def test_timing_in_ms():
    mean, std, med = timing([0.001, 0.003, 0.002])
    assert (mean, med) == pytest.approx((2.0, 2.0))
    assert std == pytest.approx(np.std([1.0, 3.0, 2.0]))


def test_trial_metrics_normalises_by_finger_length_and_uses_authors_slip_threshold():
    # 0.02 of a 50 mm finger = 1 mm/frame: a 1.5 mm jump is a slip, a 0.9 mm step is not
    s = np.array([30.0, 30.9, 32.4, 32.4])
    m = trial_metrics(s, np.zeros(4), [0.001] * 4, finger_length_mm=50.0)
    assert m["max_displacement_mm"] == pytest.approx(2.4)
    assert m["max_displacement_norm"] == pytest.approx(2.4 / 50)
    assert m["slip_instances"] == 1
    assert m["displacement_integral_norm_s"] == pytest.approx(m["displacement_integral_mm_s"] / 50)
    # a 100 mm finger: the threshold is 2 mm/frame, no slip
    assert trial_metrics(s, np.zeros(4), [0.001] * 4, finger_length_mm=100.0)["slip_instances"] == 0
    assert tuple(m) == METRIC_KEYS  # what every trial file is checked to hold (bench.run)
    with pytest.raises(ConfigError, match="1-D"):
        trial_metrics(np.zeros((2, 2)), np.zeros(2), [0.0])


# --- the authors' normalisation (knazari/strawberry_pushing_conrtol, src/plot_results_tables.py)
CAL = (14.5, 59.5)  # 45 mm: u = (s - 14.5) / 45; the centre u = 0.45 is s = 34.75 mm


def _authors_reference(u: np.ndarray) -> int:
    """The authors' script on a CLM output u in [0, 1] (no missed frames), line by line."""
    x = u - 0.45
    x = np.where(x < 0.0, x, x / 0.2)
    x = np.where(x > 0.0, x, x / 0.4)
    return len(np.where(abs(np.diff(x)) > 0.02)[0])


def test_authors_location_maps_the_calibration_range_about_the_centre():
    s = np.array([34.75, 34.75 + 9.0, 34.75 - 18.0, 14.5, np.nan])
    n = authors_location(s)
    assert n[:4] == pytest.approx([0.0, 1.0, -1.0, -0.45 / 0.4])
    assert math.isnan(n[4])
    assert CALIBRATION_RANGE_MM == CAL


def test_authors_slips_count_steady_sliding_tipward_of_the_centre_at_0_18_mm_per_frame():
    tip = 40.0 + np.arange(20) * 0.2  # 0.2 mm/frame above the centre: 0.2 / 9 = 0.022 per frame
    assert slip_instances_authors(tip) == 19
    assert slip_instances_authors(40.0 + np.arange(20) * 0.15) == 0  # 0.017 per frame
    base = 30.0 - np.arange(20) * 0.3  # below the centre the unit is 18 mm: 0.3 / 18 = 0.017
    assert slip_instances_authors(base) == 0
    assert slip_instances_authors(30.0 - np.arange(20) * 0.4) == 19  # 0.022 per frame
    # the finger-length count (1 mm/frame) sees none of these
    assert slip_instances(tip, 1.0) == 0


def test_authors_slips_match_their_script_on_a_random_walk():
    rng = np.random.default_rng(3)
    u = np.clip(0.45 + np.cumsum(rng.normal(0.0, 0.006, 400)), 0.0, 1.0)
    s = CAL[0] + u * (CAL[1] - CAL[0])
    assert slip_instances_authors(s) == _authors_reference(u)
    assert 0 < _authors_reference(u) < 399


def test_missed_frames_take_the_nearest_recorded_value_so_a_gap_is_one_step():
    s = np.array([np.nan, 40.0, np.nan, np.nan, np.nan, 42.0, np.nan])
    assert fill_missed_frames(s) == pytest.approx([40.0, 40.0, 40.0, 40.0, 42.0, 42.0, 42.0])
    assert slip_instances_authors(s) == 1  # the 2 mm across the gap, once
    assert slip_instances(s, 0.1) == 0  # the finger-length count skips pairs across a gap
    assert np.isnan(fill_missed_frames([np.nan, np.nan])).all()
    assert slip_instances_authors([np.nan, np.nan]) == 0


def test_trial_metrics_reports_both_slip_counts():
    s = 40.0 + np.arange(10) * 0.2
    m = trial_metrics(s, np.zeros(10), [0.001] * 10)
    assert (m["slip_instances"], m["slip_instances_authors"]) == (0, 9)


def test_the_calibration_range_is_the_default_calibration_sets():
    from strawpush.collect.clm_plan import ClmConfig

    x = ClmConfig().locations_mm()
    assert (float(x[0]), float(x[-1])) == pytest.approx(CALIBRATION_RANGE_MM)
