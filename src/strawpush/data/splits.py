"""Deterministic train/val/test splits of a dataset: by item file, or per sample by a hash.

Push datasets are split by item file (episode), never by frame, so frames of one episode never
leak across splits (:func:`split_items`); independent calibration samples are split per sample
(:func:`sample_split`). Both depend only on file names, the fractions and the seed, so a split
is the same in every process, on every machine and after moving the folder.

A dataset's items are split only after :func:`checked_items` made sure that each file is the item
its name says; items holding the same content (an exact repeat) are kept in one split.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data.h5files import open_index
from strawpush.data.integrity import content_id, index_problem, kind_problem
from strawpush.data.store import Dataset, as_dataset

__all__ = ["SPLITS", "checked_items", "sample_split", "split_items", "split_of"]

SPLITS = ("train", "val", "test")


def _check_fractions(fractions: Sequence[float]) -> tuple[float, float, float]:
    f = tuple(float(x) for x in fractions)
    if len(f) != 3 or any(not np.isfinite(x) or x < 0 for x in f) or abs(sum(f) - 1.0) > 1e-6:
        raise ConfigError(
            f"fractions must be three non-negative numbers (train, val, test) summing to 1, "
            f"got {tuple(fractions)}",
            param="fractions",
        )
    return f  # type: ignore[return-value]


def _counts(n: int, f: tuple[float, float, float]) -> list[int]:
    """Items per split: largest remainder, then every split with a positive fraction gets one
    item if there are enough (taken from the largest split)."""
    raw = [n * x for x in f]
    c = [int(np.floor(r)) for r in raw]
    for i in sorted(range(3), key=lambda i: (c[i] - raw[i], i))[: n - sum(c)]:
        c[i] += 1
    if n >= sum(x > 0 for x in f):
        for i in range(3):
            if f[i] > 0 and c[i] == 0:
                j = int(np.argmax(c))
                c[j] -= 1
                c[i] += 1
    return c


def checked_items(ds: Dataset) -> dict[Path, Path]:
    """The item files of ``ds``, each mapped to the first file (in name order) holding the same
    content (:func:`~strawpush.data.integrity.content_id`): itself, or the item it repeats.
    DatasetError naming the file when it is no regular HDF5 file or holds an item of another
    kind or index (a copy of another item's file)."""
    first_with: dict[str, Path] = {}
    out: dict[Path, Path] = {}
    for p in ds.item_paths():
        with open_index(p) as f:
            try:
                why = kind_problem(f, ds.kind) or index_problem(f, p)
                cid = content_id(f, ds.keys)
            except Exception as e:  # a damaged header
                raise DatasetError(f"{p}: cannot be read ({e}); corrupted") from e
        if why:
            raise DatasetError(f"{p}: {why}")
        out[p] = p if cid is None else first_with.setdefault(cid, p)
    return out


def split_items(
    ds_or_paths: Dataset | str | os.PathLike | Iterable[str | os.PathLike],
    fractions: Sequence[float] = (0.8, 0.1, 0.1),
    seed: int = 0,
) -> dict[str, list[Path]]:
    """Split the item files of a dataset (or the given item paths) into train/val/test.

    Items are ranked by ``sha256(f"{seed}:{file name}")`` and dealt out in that order: train
    until it holds its count, then val, then test (counts: largest remainder of ``n * fraction``;
    a split with a positive fraction gets at least one item when there are enough). The result
    depends only on the file names, the fractions and the seed: it is the same in every process,
    on every machine and after moving the folder. Every item is in exactly one split; each list
    is sorted by path. A dataset's items are checked first (:func:`checked_items`), and items
    holding the same content go with the first of them, so no episode is in two splits; given
    paths, only their names count.
    """
    f = _check_fractions(fractions)
    if isinstance(ds_or_paths, (Dataset, str, os.PathLike)):
        first = checked_items(as_dataset(ds_or_paths))
    else:
        given = [Path(p) for p in ds_or_paths]
        first = {p: p for p in given}
        if len(first) != len(given):
            raise ConfigError(
                "split_items: the same item path was given twice", param="ds_or_paths"
            )

    def rank(p: Path) -> tuple[str, str]:
        return hashlib.sha256(f"{seed}:{p.name}".encode()).hexdigest(), str(p)

    groups: dict[Path, list[Path]] = {}  # the first file holding a content -> all holding it
    for p, head in first.items():
        groups.setdefault(head, []).append(p)
    c = _counts(len(first), f)
    out: dict[str, list[Path]] = {s: [] for s in SPLITS}
    i = 0
    for head in sorted(groups, key=rank):
        while i < len(SPLITS) - 1 and len(out[SPLITS[i]]) >= c[i]:
            i += 1
        out[SPLITS[i]] += groups[head]
    return {s: sorted(v) for s, v in out.items()}


def split_of(ds: Dataset, split: str, fractions: Sequence[float], seed: int) -> list[Path]:
    """The item files of ``split`` (one of :data:`SPLITS`, or ``"all"``: every item)."""
    if split == "all":
        return list(checked_items(ds))
    if split not in SPLITS:
        raise ConfigError(f"split must be one of {(*SPLITS, 'all')}, got {split!r}", param="split")
    return split_items(ds, fractions, seed)[split]


def sample_split(
    path: Path, idx: np.ndarray, split: str, fractions: Sequence[float], seed: int
) -> np.ndarray:
    """Boolean mask of the samples ``idx`` of ``path`` that fall in ``split`` (hash-based)."""
    names = ("train", "val", "test")
    if split not in names:
        raise ConfigError(f"split must be one of {(*names, 'all')}, got {split!r}", param="split")
    f = np.asarray(fractions, dtype=float)
    if f.shape != (3,) or np.any(f < 0) or f.sum() <= 0:
        raise ConfigError(
            f"fractions must be 3 non-negative numbers, got {fractions!r}", param="fractions"
        )
    edges = np.cumsum(f / f.sum())
    u = np.array(
        [
            int(hashlib.sha256(f"{seed}:{path.name}:{int(i)}".encode()).hexdigest()[:12], 16)
            for i in idx
        ],
        dtype=np.float64,
    ) / float(16**12)
    which = np.searchsorted(edges, u, side="right")
    return which == names.index(split)
