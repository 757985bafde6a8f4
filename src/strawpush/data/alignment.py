"""Which moment each tactile image of a push episode shows.

Under a simulated sensing delay (``strawpush generate push --delay lab``, docs/delays.md) the
image stored for frame ``k`` is the one the controller received at ``k``: it shows the membrane
of frame ``k - lag[k]`` (2-3 frames back in the ``lab`` loop), while the poses and the
ground-truth labels (``stem_location_mm``, ``in_contact``, ...) are those of frame ``k``. The
episode's meta records ``tactile_lag`` (one integer per frame) when any lag is not zero.

:func:`image_frames` gives, for each frame, the frame its image shows; the datasets read a
label *of an image* at that frame (the CLM's push samples, the TFM's per-window location and
contact flags), so that an image and its label describe the same moment. Episodes without the
record (the ideal loop, which records no lag) are aligned as they are.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["LAG_KEY", "image_frames", "lag_problem"]

#: the meta key of the per-frame image lag [frames]
LAG_KEY = "tactile_lag"


def lag_problem(meta: Mapping[str, Any], n: int) -> str | None:
    """Why the ``tactile_lag`` record of an episode of ``n`` frames is not one integer >= 0
    per frame reaching no frame before the first (None: it is, or there is none). Checked
    whenever an episode file is read (:mod:`strawpush.data.item_checks`)."""
    lag = meta.get(LAG_KEY)
    if lag is None:
        return None
    a = np.asarray(lag)
    if a.shape != (n,) or a.dtype.kind not in "iu":
        return f"meta {LAG_KEY!r} must hold one integer per frame ({n}), got {a.dtype} {a.shape}"
    if (a < 0).any() or (np.arange(n) - a < 0).any():
        return f"meta {LAG_KEY!r} must be >= 0 and reach no frame before the first"
    return None


def image_frames(meta: Mapping[str, Any], n: int) -> np.ndarray:
    """(n,) int64: for each frame ``k`` of an episode read (its record checked:
    :func:`lag_problem`), the frame whose membrane its image shows, ``k - tactile_lag[k]``
    (``arange(n)`` without a record)."""
    k = np.arange(n, dtype=np.int64)
    lag = meta.get(LAG_KEY)
    return k if lag is None else k - np.asarray(lag, dtype=np.int64)
