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
from pathlib import Path
from typing import Any

import numpy as np

from strawpush.core.errors import DatasetError

__all__ = ["LAG_KEY", "image_frames"]

#: the meta key of the per-frame image lag [frames]
LAG_KEY = "tactile_lag"


def image_frames(meta: Mapping[str, Any] | None, n: int, path: Path | str = "") -> np.ndarray:
    """(n,) int64: for each frame ``k`` the frame whose membrane its image shows,
    ``k - tactile_lag[k]`` (``arange(n)`` without a record). A record of the wrong length, a
    negative or non-integer lag, or one reaching before the first frame is a DatasetError
    naming the file."""
    lag = None if meta is None else meta.get(LAG_KEY)
    k = np.arange(n, dtype=np.int64)
    if lag is None:
        return k
    a = np.asarray(lag)
    if a.shape != (n,) or a.dtype.kind not in "iu":
        raise DatasetError(
            f"{path}: meta {LAG_KEY!r} must hold one integer per frame ({n}), got "
            f"{a.dtype} {a.shape}"
        )
    src = k - a.astype(np.int64)
    if (a < 0).any() or (src < 0).any():
        raise DatasetError(
            f"{path}: meta {LAG_KEY!r} must be >= 0 and reach no frame before the first"
        )
    return src
