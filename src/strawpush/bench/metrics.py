"""Per-trial metrics from a stem-location signal (DESIGN.md definitions).

``s`` is the stem location along the cone axis per tactile frame; frames without contact are NaN
and are skipped (a loss of contact is reported separately, it is not a displacement).
"""

from __future__ import annotations

import numpy as np

__all__ = ["max_displacement", "slip_instances"]


def max_displacement(s: np.ndarray) -> float:
    """``|max s - min s|`` over the frames in contact (NaN if never in contact)."""
    a = np.asarray(s, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.max() - a.min()) if a.size else float("nan")


def slip_instances(s: np.ndarray, threshold: float) -> int:
    """Number of consecutive in-contact frame pairs with ``|s_t - s_{t-1}| > threshold``."""
    a = np.asarray(s, dtype=float)
    d = np.abs(np.diff(a))
    return int(np.sum(d[np.isfinite(d)] > threshold))
