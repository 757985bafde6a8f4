"""Normalisation statistics of a dataset (``meta/stats.json``).

Statistics are exact (Chan et al.'s parallel mean/variance merge, :class:`RunningStats`).
Generators attach each item's partial statistics to its attributes (``attrs["partial_stats"]``,
see :func:`item_partials`), so the dataset-wide figures of :func:`compute_stats` are merged from
the attributes without decompressing every image; items without them are read in full.
:func:`normalization` gives the figures a model of a user's may normalise with (strawpush's
trainer computes its own from the training split): from ``meta/stats.json`` when it is current,
else computed without the images.
"""

from __future__ import annotations

import os
import warnings
from typing import Any

import numpy as np

from strawpush.core.errors import DatasetError
from strawpush.data.item_checks import load_item
from strawpush.data.itemfile import read_meta
from strawpush.data.schema import Key
from strawpush.data.store import Dataset, as_dataset

__all__ = ["RunningStats", "compute_stats", "item_partials", "normalization"]


class RunningStats:
    """Streaming count / mean / M2 / min / max along axis 0, per component."""

    def __init__(self) -> None:
        self.n = 0
        self.mean: np.ndarray | None = None
        self.m2: np.ndarray | None = None
        self.lo: np.ndarray | None = None
        self.hi: np.ndarray | None = None

    def add(self, x: np.ndarray) -> None:
        x = np.asarray(x, dtype=np.float64)
        x = x[np.isfinite(x).all(axis=tuple(range(1, x.ndim)))]  # frames with a NaN/inf: skipped
        if len(x) == 0:
            return
        mean_b = x.mean(axis=0)
        self.merge(len(x), mean_b, ((x - mean_b) ** 2).sum(axis=0), x.min(axis=0), x.max(axis=0))

    def merge(self, n_b: int, mean_b, m2_b, lo_b, hi_b) -> None:
        if n_b == 0:
            return
        mean_b, m2_b = np.asarray(mean_b, float), np.asarray(m2_b, float)
        lo_b, hi_b = np.asarray(lo_b, float), np.asarray(hi_b, float)
        if self.mean is None:
            self.n, self.mean, self.m2, self.lo, self.hi = n_b, mean_b, m2_b, lo_b, hi_b
            return
        assert self.m2 is not None and self.lo is not None and self.hi is not None
        n = self.n + n_b
        delta = mean_b - self.mean
        self.mean = self.mean + delta * n_b / n
        self.m2 = self.m2 + m2_b + delta**2 * self.n * n_b / n
        self.n = n
        self.lo = np.minimum(self.lo, lo_b)
        self.hi = np.maximum(self.hi, hi_b)

    def partial(self) -> dict[str, Any]:
        """What :meth:`merge` takes (``n``, ``mean``, ``m2``, ``min``, ``max``), as JSON."""
        if self.mean is None:
            return {"n": 0}
        arrays = {"mean": self.mean, "m2": self.m2, "min": self.lo, "max": self.hi}
        return {"n": int(self.n), **{k: np.asarray(v).tolist() for k, v in arrays.items()}}

    def result(self) -> dict[str, Any]:
        """``count``, ``mean``, ``std`` (sample: ``ddof=1``), ``min`` and ``max``, as JSON."""
        p = self.partial()
        if not p["n"]:
            return {"count": 0}
        std = np.sqrt(np.asarray(p.pop("m2")) / max(self.n - 1, 1)).tolist()
        return {"count": p.pop("n"), "mean": p.pop("mean"), "std": std, **p}


def _prepare(a: np.ndarray, key: Key) -> np.ndarray:
    if key.dtype == "bool":
        a = a.astype(np.float64)
    if len(key.shape) == 3:  # images: per-channel statistics
        a = a.reshape(-1, a.shape[-1])
    return a


def item_partials(arrays: dict[str, np.ndarray], keys: dict[str, Key]) -> dict[str, Any]:
    """Partial statistics of one item, to store in its attributes (not of the keys a clock
    measures: a repeat of the item has the same attributes)."""
    out = {}
    for name, key in keys.items():
        if key.clock:
            continue
        r = RunningStats()
        r.add(_prepare(arrays[name], key))
        out[name] = r.partial()
    return out


def compute_stats(ds: Dataset, images: bool = True) -> dict[str, Any]:
    """Mean, std, min, max per key over every item (images: per channel, or, with
    ``images=False``, left out; not the keys a clock measures); NaN skipped. An item without
    partial statistics is read (:func:`~strawpush.data.item_checks.load_item`)."""
    keys = {k: v for k, v in ds.keys.items() if (images or len(v.shape) < 3) and not v.clock}
    acc: dict[str, RunningStats] = {name: RunningStats() for name in keys}
    for p in ds.item_paths():
        partials = read_meta(p).get("partial_stats")
        if partials is not None and set(partials) >= set(keys):
            for name in keys:
                q = partials[name]
                if q.get("n", 0):
                    acc[name].merge(q["n"], q["mean"], q["m2"], q["min"], q["max"])
            continue
        arrays = load_item(p, ds.kind, images=images).arrays
        for name, key in keys.items():
            acc[name].add(_prepare(arrays[name], key))
    return {
        "kind": ds.kind,
        "items": len(ds.item_paths()),
        "keys": {k: r.result() for k, r in acc.items()},
    }


def normalization(ds: Dataset | str | os.PathLike) -> dict[str, Any]:
    """Mean/std/min/max per numeric key, from ``meta/stats.json`` when it is there and covers
    every item, else computed here (:func:`compute_stats` without the images; a warning says
    so).

    Returns ``{"source": "meta/stats.json" | "computed", "keys": {name: {"count": int, "mean",
    "std", "min", "max": float64 arrays}}}``; for a push dataset also ``pose_mean`` and
    ``pose_std`` (6,), the ``ee_pose`` statistics with a std below 1e-6 (a constant component)
    replaced by 1, for standardising poses as ``(pose - pose_mean) / pose_std``.
    """
    ds = as_dataset(ds)
    stats = None
    try:
        stats = ds.stats()
    except (OSError, ValueError, DatasetError) as e:
        warnings.warn(f"{ds.root}/meta/stats.json cannot be read ({e}); computing", stacklevel=2)
    n_items = len(ds.item_paths())
    source = "meta/stats.json"
    if stats is not None and stats.get("items") != n_items:
        warnings.warn(
            f"{ds.root}/meta/stats.json covers {stats.get('items')} items, the dataset has "
            f"{n_items}; computing the statistics again",
            stacklevel=2,
        )
        stats = None
    if stats is None:
        stats = compute_stats(ds, images=False)
        source = "computed"
    keys: dict[str, dict[str, Any]] = {}
    for name, r in (stats.get("keys") or {}).items():
        if not r.get("count"):
            continue
        keys[name] = {
            "count": int(r["count"]),
            **{
                k: np.atleast_1d(np.asarray(r[k], dtype=np.float64))
                for k in ("mean", "std", "min", "max")
            },
        }
    out: dict[str, Any] = {"source": source, "keys": keys}
    if ds.kind == "push":
        if "ee_pose" not in keys:
            raise DatasetError(f"{ds.root}: no finite ee_pose values to normalise with")
        std = keys["ee_pose"]["std"].copy()
        std[~(std >= 1e-6)] = 1.0
        out["pose_mean"] = keys["ee_pose"]["mean"].copy()
        out["pose_std"] = std
    return out
