"""Normalisation statistics of a dataset (``meta/stats.json``)."""

from __future__ import annotations

import numpy as np

from .store import Dataset

__all__ = ["compute_stats"]


class _Running:
    """Streaming count / mean / M2 (Chan et al.) / min / max along axis 0, per component."""

    def __init__(self) -> None:
        self.n = 0
        self.mean: np.ndarray | None = None
        self.m2: np.ndarray | None = None
        self.lo: np.ndarray | None = None
        self.hi: np.ndarray | None = None

    def add(self, x: np.ndarray) -> None:
        x = np.asarray(x, dtype=np.float64)
        x = (
            x[np.all(np.isfinite(x.reshape(len(x), -1)), axis=1)]
            if x.ndim > 1
            else x[np.isfinite(x)]
        )
        if len(x) == 0:
            return
        n_b = len(x)
        mean_b = x.mean(axis=0)
        m2_b = ((x - mean_b) ** 2).sum(axis=0)
        if self.mean is None:
            self.n, self.mean, self.m2 = n_b, mean_b, m2_b
            self.lo, self.hi = x.min(axis=0), x.max(axis=0)
            return
        assert self.m2 is not None and self.lo is not None and self.hi is not None
        n = self.n + n_b
        delta = mean_b - self.mean
        self.mean = self.mean + delta * n_b / n
        self.m2 = self.m2 + m2_b + delta**2 * self.n * n_b / n
        self.n = n
        self.lo = np.minimum(self.lo, x.min(axis=0))
        self.hi = np.maximum(self.hi, x.max(axis=0))

    def result(self) -> dict:
        if self.mean is None:
            return {"count": 0}
        assert self.m2 is not None
        std = np.sqrt(self.m2 / max(self.n - 1, 1))
        return {
            "count": int(self.n),
            "mean": self.mean.tolist(),
            "std": std.tolist(),
            "min": np.asarray(self.lo).tolist(),
            "max": np.asarray(self.hi).tolist(),
        }


def compute_stats(ds: Dataset) -> dict:
    """Mean, std, min, max per numeric key over every item (images: per channel); NaN and
    non-contact frames are skipped where the schema allows NaN."""
    acc: dict[str, _Running] = {}
    for _, arrays, _ in ds.iter_items():
        for name, key in ds.keys.items():
            a = arrays[name]
            if key.dtype == "bool":
                a = a.astype(np.float64)
            if len(key.shape) == 3:  # images: per-channel statistics
                a = a.reshape(-1, a.shape[-1])
            acc.setdefault(name, _Running()).add(a)
    return {
        "kind": ds.kind,
        "items": len(ds.item_paths()),
        "keys": {k: r.result() for k, r in acc.items()},
    }
