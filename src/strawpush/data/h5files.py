"""Lazily opened HDF5 item files for the torch datasets: a small per-process LRU cache.

Samples are read as slices from files kept open in :class:`H5Files` (``cache_files`` handles,
reopened after a fork, dropped when pickled to a worker), so memory does not grow with the
dataset; :class:`OpenItem` keeps an item's small (non-image) arrays once read (and reads a
preloaded item's arrays the same way). The files are
those the datasets' index read and checked (:func:`~strawpush.data.item_checks.load_item`).
"""

from __future__ import annotations

import os
from collections import OrderedDict
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from strawpush.core.errors import ConfigError, DatasetError
from strawpush.core.files import not_regular

__all__ = ["H5Files", "OpenItem"]


class OpenItem:
    """One open item file ``f`` (or its arrays held in memory: ``f`` a dict of them) and the
    small (non-image) arrays read from it so far, in full."""

    def __init__(self, path: Path, f: Any):
        self.path, self.file = path, f
        self._small: dict[str, np.ndarray] = {}
        self._datasets: dict[str, Any] = {}

    def small(self, name: str) -> np.ndarray:
        """The whole array ``name`` (a few kB per episode), read once."""
        a = self._small.get(name)
        if a is None:
            a = self._small[name] = self.rows(name, slice(None))
        return a

    def rows(self, name: str, sl: slice | int) -> np.ndarray:
        """Frames ``sl`` of key ``name``. The h5py dataset stays open: its chunk cache
        (decompressed chunks of 32 frames of an image key) would be dropped with it."""
        try:
            d = self._datasets.get(name)
            if d is None:
                d = self._datasets[name] = self.file[name]
            return d[sl]
        except (OSError, KeyError, ValueError) as e:
            raise DatasetError(f"{self.path}: key {name!r} cannot be read ({e})") from e


class H5Files:
    """LRU cache of read-only h5py files, private to the process that opened them."""

    def __init__(self, size: int):
        if size < 1:
            raise ConfigError(f"cache_files must be >= 1, got {size}", param="cache_files")
        self.size = size
        self._pid = os.getpid()
        self._items: OrderedDict[Path, OpenItem] = OrderedDict()

    def get(self, path: Path) -> OpenItem:
        if self._pid != os.getpid():  # forked: never share HDF5 handles across processes
            self._items = OrderedDict()
            self._pid = os.getpid()
        it = self._items.get(path)
        if it is not None:
            self._items.move_to_end(path)
            return it
        it = self._items[path] = OpenItem(path, _open(path))
        while len(self._items) > self.size:
            _, old = self._items.popitem(last=False)
            old.file.close()
        return it

    def close(self) -> None:
        if self._pid == os.getpid():
            for it in self._items.values():
                it.file.close()
        self._items = OrderedDict()

    def __getstate__(self) -> dict:
        return {"size": self.size}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["size"])  # type: ignore[misc]


def _open(path: Path) -> Any:
    """``path`` opened read-only with h5py; DatasetError naming it when it is no regular file
    (:func:`~strawpush.core.files.not_regular`: a FIFO put there since would block the open) or
    cannot be opened."""
    why = not_regular(path)
    if why:
        raise DatasetError(f"{path}: {why}")
    try:
        return h5py.File(path, "r")
    except OSError as e:
        raise DatasetError(f"{path}: cannot be opened ({e}); corrupted or truncated") from e
