"""Deterministic train/val/test splits of a dataset: by item file (:func:`split_items`), or per
sample by a hash (:func:`sample_split`, independent calibration samples). Both depend only on
file names, the fractions and the seed. A dataset is split only after :func:`load_items` read
and checked each file; items holding the same content go together (:func:`same_content`).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from strawpush.core.errors import ConfigError
from strawpush.data.item_checks import ItemCheck, load_item
from strawpush.data.store import Dataset, as_dataset

__all__ = ["SPLITS", "load_items", "same_content", "sample_split", "split_items", "split_of"]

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


def load_items(ds: Dataset) -> dict[Path, ItemCheck]:
    """Every item file of ``ds`` read without its images and checked
    (:func:`~strawpush.data.item_checks.load_item`): DatasetError naming the first bad one."""
    return {p: load_item(p, ds.kind, images=False) for p in ds.item_paths()}


def same_content(items: dict[Path, ItemCheck]) -> dict[Path, Path]:
    """Each item file mapped to the first (in name order) holding the same content: itself, or
    the item it repeats."""
    first_with: dict[str | None, Path] = {}
    return {p: first_with.setdefault(it.content, p) for p, it in sorted(items.items())}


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
    is sorted by path. A dataset's items are checked first (:func:`load_items`), and items
    holding the same content go with the first of them (:func:`same_content`), so no episode is
    in two splits; given paths, only their names count.
    """
    if isinstance(ds_or_paths, (Dataset, str, os.PathLike)):
        first = same_content(load_items(as_dataset(ds_or_paths)))
    else:
        given = [Path(p) for p in ds_or_paths]
        first = {p: p for p in given}
        if len(first) != len(given):
            raise ConfigError(
                "split_items: the same item path was given twice", param="ds_or_paths"
            )
    return _deal(first, _check_fractions(fractions), seed)


def _deal(
    first: dict[Path, Path], f: tuple[float, float, float], seed: int
) -> dict[str, list[Path]]:
    """:func:`split_items` of the item files ``first`` (each mapped to the first holding its
    content)."""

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


def split_of(
    first: dict[Path, Path], split: str, fractions: Sequence[float], seed: int
) -> list[Path]:
    """The item files of ``split`` (one of :data:`SPLITS`, or ``"all"``: every item) among
    ``first`` (:func:`same_content` of a dataset's items)."""
    if split == "all":
        return sorted(first)
    if split not in SPLITS:
        raise ConfigError(f"split must be one of {(*SPLITS, 'all')}, got {split!r}", param="split")
    return _deal(first, _check_fractions(fractions), seed)[split]


def sample_split(
    path: Path, idx: np.ndarray, split: str, fractions: Sequence[float], seed: int
) -> np.ndarray:
    """Boolean mask of the samples ``idx`` of ``path`` that fall in ``split`` (one of
    :data:`SPLITS`, and ``fractions``, as :func:`split_of` checked them; hash-based)."""
    f = np.asarray(fractions, dtype=float)
    edges = np.cumsum(f / f.sum())
    u = np.array(
        [
            int(hashlib.sha256(f"{seed}:{path.name}:{int(i)}".encode()).hexdigest()[:12], 16)
            for i in idx
        ],
        dtype=np.float64,
    ) / float(16**12)
    which = np.searchsorted(edges, u, side="right")
    return which == SPLITS.index(split)
