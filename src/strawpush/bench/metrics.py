"""Per-trial metrics from a stem-location signal, as defined by the authors' code
(docs/reference.md, "Metrics").

``s`` is the stem location along the cone axis per tactile frame [mm]; frames without contact
are NaN and are skipped (a loss of contact is reported separately, it is not a displacement).
Every metric is given in mm (or mm*s) and normalised by the finger length ``L`` (the membrane
from base to tip, 50 mm by default): ``x_norm = x_mm / L``.

* **max displacement** ``|max s - min s|`` over the in-contact frames.
* **slip instances** (``slip_instances``): the number of consecutive in-contact frame pairs with
  ``|s_t - s_t-1| > gamma``, ``gamma = 0.02 * L`` = 1 mm per frame for the 50 mm finger (the
  authors' 0.02 per frame, on the location normalised by the finger length).
* **slip instances, the authors' normalisation** (``slip_instances_authors``): the same 0.02 per
  frame on the location as the authors' evaluation script normalises it
  (github.com/knazari/strawberry_pushing_conrtol, ``src/plot_results_tables.py``): the CLM's
  output ``u`` in [0, 1] over the calibration range (its labels are min-max scaled over the
  calibration rod's locations, ``force_localisation/distance_scaler.pkl``), minus the centre 0.45,
  divided by 0.2 above the centre and by 0.4 below it (``[0.05, 0.65] -> [-1, 1]``), missed
  frames replaced by the nearest recorded one (their ``drop_missed_frames``). With our default
  calibration range (14.5 .. 59.5 mm from the lens, 45 mm) 0.02 is 0.18 mm/frame tipward of
  34.75 mm and 0.36 mm/frame baseward of it: steady sliding crosses it, not only jumps.
* **displacement integral** ``sum_t |s_t - s_ref| * dt`` over the in-contact frames, with
  ``s_ref`` the first in-contact location (the reference contact) and ``dt = 1/60`` s.
* **action integral** ``sum_t |a_t| * dt``: the residual wrist rotation rate [rad/s -> rad].
* **computation time** per control step: mean and std [ms].
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from strawpush.core import constants as C
from strawpush.core.errors import ConfigError

__all__ = [
    "AUTHORS_CENTRE",
    "AUTHORS_SCALE_ABOVE",
    "AUTHORS_SCALE_BELOW",
    "CALIBRATION_RANGE_MM",
    "METRIC_KEYS",
    "SLIP_THRESHOLD_NORM",
    "action_integral",
    "authors_location",
    "displacement_integral",
    "fill_missed_frames",
    "max_displacement",
    "slip_instances",
    "slip_instances_authors",
    "timing",
    "trial_metrics",
]

#: the metrics of a trial, the keys of :func:`trial_metrics` (every trial file holds them all)
METRIC_KEYS = (
    "max_displacement_mm",
    "max_displacement_norm",
    "slip_instances",
    "slip_instances_authors",
    "displacement_integral_mm_s",
    "displacement_integral_norm_s",
    "action_integral_rad",
    "compute_ms_mean",
    "compute_ms_std",
    "compute_ms_median",
    "contact_fraction",
)
#: the authors' slip threshold: 0.02 per frame on the location normalised by the finger length
SLIP_THRESHOLD_NORM = 0.02
#: the authors' normalisation of the CLM output u (in [0, 1] over the calibration range):
#: ``(u - 0.45) / 0.2`` at or above the centre, ``(u - 0.45) / 0.4`` below it
AUTHORS_CENTRE = 0.45
AUTHORS_SCALE_ABOVE = 0.2
AUTHORS_SCALE_BELOW = 0.4
#: the CLM's calibration range [mm from the lens]: the default calibration set's first and last
#: rod locations (strawpush.collect.clm_plan: 10 locations 5 mm apart on the pin rows)
CALIBRATION_RANGE_MM = (14.5, 59.5)


def _signal(s: Sequence[float] | np.ndarray, name: str = "s") -> np.ndarray:
    a = np.asarray(s, dtype=float)
    if a.ndim != 1:
        raise ConfigError(f"{name} must be a 1-D signal (one value per frame), got {a.shape}")
    if np.isinf(a).any():
        raise ConfigError(f"{name} contains infinite values (use NaN for frames out of contact)")
    return a


def max_displacement(s: Sequence[float] | np.ndarray) -> float:
    """``|max s - min s|`` over the frames in contact (NaN if never in contact)."""
    a = _signal(s)
    a = a[np.isfinite(a)]
    return float(a.max() - a.min()) if a.size else float("nan")


def slip_instances(s: Sequence[float] | np.ndarray, threshold: float) -> int:
    """Number of consecutive in-contact frame pairs with ``|s_t - s_{t-1}| > threshold``."""
    if not threshold > 0:
        raise ConfigError(f"slip threshold must be > 0, got {threshold!r}")
    a = _signal(s)
    d = np.abs(np.diff(a))
    return int(np.sum(d[np.isfinite(d)] > threshold))


def fill_missed_frames(s: Sequence[float] | np.ndarray) -> np.ndarray:
    """Every NaN frame replaced by the nearest in-contact one (the earlier on a tie), as the
    authors' ``drop_missed_frames`` does; all NaN stays all NaN."""
    a = _signal(s).copy()
    ok = np.flatnonzero(np.isfinite(a))
    miss = np.flatnonzero(~np.isfinite(a))
    if ok.size and miss.size:
        j = np.clip(np.searchsorted(ok, miss), 1, ok.size) - 1  # the last in-contact before
        k = np.minimum(j + 1, ok.size - 1)  # the first after
        nearer = np.where(np.abs(ok[k] - miss) < np.abs(miss - ok[j]), k, j)
        a[miss] = a[ok[nearer]]
    return a


def authors_location(s_mm: Sequence[float] | np.ndarray) -> np.ndarray:
    """The stem location [mm from the lens] as the authors' evaluation normalises it: ``u =
    (s - first) / (last - first)`` over :data:`CALIBRATION_RANGE_MM` (the CLM's [0, 1] label),
    then ``(u - 0.45) / 0.2`` at or above the centre and ``(u - 0.45) / 0.4`` below it. NaN
    stays NaN."""
    lo, hi = CALIBRATION_RANGE_MM
    u = (_signal(s_mm, "s_mm") - lo) / (hi - lo) - AUTHORS_CENTRE
    with np.errstate(invalid="ignore"):
        return np.where(u < 0.0, u / AUTHORS_SCALE_BELOW, u / AUTHORS_SCALE_ABOVE)


def slip_instances_authors(s_mm: Sequence[float] | np.ndarray) -> int:
    """Slip instances as the authors' evaluation counts them: frames with ``|n_t - n_t-1| >``
    :data:`SLIP_THRESHOLD_NORM` (0.02) on :func:`authors_location`, missed frames filled by the
    nearest one (:func:`fill_missed_frames`; a contact gap is one step, at its middle)."""
    return slip_instances(authors_location(fill_missed_frames(s_mm)), SLIP_THRESHOLD_NORM)


def displacement_integral(
    s: Sequence[float] | np.ndarray, dt: float = 1.0 / C.TACTILE_FPS
) -> float:
    """``sum |s_t - s_ref| dt`` over the in-contact frames, ``s_ref`` the first in-contact value
    (NaN if never in contact)."""
    a = _signal(s)
    a = a[np.isfinite(a)]
    return float(np.sum(np.abs(a - a[0])) * dt) if a.size else float("nan")


def action_integral(a: Sequence[float] | np.ndarray, dt: float = 1.0 / C.TACTILE_FPS) -> float:
    """``sum |a_t| dt`` of the residual rotation rate [rad/s] -> [rad]."""
    x = _signal(a, "a")
    if not np.isfinite(x).all():
        raise ConfigError("the action signal contains NaN")
    return float(np.sum(np.abs(x)) * dt)


def timing(compute_s: Sequence[float] | np.ndarray) -> tuple[float, float, float]:
    """(mean, std, median) of the per-step computation time [ms]."""
    c = np.asarray(compute_s, dtype=float) * 1000.0
    if c.size == 0:
        return float("nan"), float("nan"), float("nan")
    return float(c.mean()), float(c.std()), float(np.median(c))


def trial_metrics(
    s_mm: Sequence[float] | np.ndarray,
    action: Sequence[float] | np.ndarray,
    compute_s: Sequence[float] | np.ndarray,
    finger_length_mm: float = 50.0,
    dt: float = 1.0 / C.TACTILE_FPS,
) -> dict[str, float]:
    """All metrics of one trial from the location signal ``s_mm`` [mm from the lens] (NaN out
    of contact), the residual action [rad/s] and the per-step computation times [s]."""
    L = float(finger_length_mm)
    md = max_displacement(s_mm)
    di = displacement_integral(s_mm, dt)
    mean, std, med = timing(compute_s)
    return {
        "max_displacement_mm": md,
        "max_displacement_norm": md / L,
        "slip_instances": slip_instances(s_mm, SLIP_THRESHOLD_NORM * L),
        "slip_instances_authors": slip_instances_authors(s_mm),
        "displacement_integral_mm_s": di,
        "displacement_integral_norm_s": di / L,
        "action_integral_rad": action_integral(action, dt),
        "compute_ms_mean": mean,
        "compute_ms_std": std,
        "compute_ms_median": med,
        "contact_fraction": float(np.mean(np.isfinite(_signal(s_mm)))) if len(s_mm) else 0.0,
    }
