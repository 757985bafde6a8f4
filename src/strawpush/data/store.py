"""Reading and writing strawpush datasets (HDF5 via h5py), atomically and resumably.

:class:`Dataset` owns a dataset folder (layout in :mod:`strawpush.data.schema`). Items (push
episodes or CLM shards) are numbered, one HDF5 file each, written atomically with checksums
(:mod:`strawpush.data.itemfile`). Re-running a generator with the same config finds the finished
items, checks them (:meth:`Dataset.set_aside_corrupt`: a damaged one is redone) and does only the
rest; a different config or schema (or a foreign folder) is refused, and nothing written is ever
overwritten. Every item read is checked first (:func:`~strawpush.data.item_checks.load_item`);
metadata files are read only when they are regular files of a bounded size, and
``meta/info.json`` only when it is valid (:func:`~strawpush.data.schema.info_problems`).
"""

from __future__ import annotations

import json
import os
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from strawpush import __version__
from strawpush.core.errors import DatasetError
from strawpush.core.files import config_diff, plain, read_text_file, remove_temp, write_json_atomic
from strawpush.data.item_checks import check_item, load_item
from strawpush.data.itemfile import canonical_json, name_index, write_h5_atomic
from strawpush.data.schema import (
    FORMAT_VERSION,
    ITEM_DIRS,
    ITEM_NAMES,
    ITEM_STEMS,
    MAX_FAILED_BYTES,
    MAX_META_BYTES,
    info_problems,
    keys_for,
    regenerate_hint,
)

__all__ = [
    "CORRUPT_SUFFIX",
    "MAX_ITEMS",
    "Dataset",
    "Pending",
    "as_dataset",
    "check_folder_path",
    "episode_run_summary",
    "worker_dataset",
]

#: The most items a dataset may be asked for (an episode count above it is refused, not planned).
MAX_ITEMS = 1_000_000
#: Suffix of a finished item found damaged by a resumed run and set aside (never deleted).
CORRUPT_SUFFIX = ".corrupt"


class Pending:
    """The indices ``0..n-1`` that are neither in ``skip`` nor ``>= n``, produced lazily: its
    length is known at once, its indices are generated only as they are iterated."""

    def __init__(self, n: int, skip: set[int]):
        self.n, self._skip = n, skip
        self._len = n - sum(1 for i in skip if 0 <= i < n)

    def __len__(self) -> int:
        return self._len

    def __iter__(self) -> Iterator[int]:
        return (i for i in range(self.n) if i not in self._skip)


def episode_run_summary(
    requested: int, todo: Pending, corrupt: list[Path] | None = None
) -> dict[str, Any]:
    """The counters a run writing episodes fills in (``strawpush generate push``, ``record``):
    ``requested`` episodes, of which all but ``todo`` (:meth:`Dataset.pending`) were done;
    ``corrupt``: the damaged files :meth:`Dataset.set_aside_corrupt` set aside, to be redone
    (``redone`` counts those written again)."""
    corrupt = corrupt or []
    return {
        "requested": requested,
        "already_done": requested - len(todo),
        "written": 0,
        "failed": [],
        "frames": 0,
        "bytes": 0,
        "untouched": 0,
        "corrupt_set_aside": [str(p) for p in corrupt],
        "corrupt_indices": sorted({name_index(p) for p in corrupt}),
        "redone": 0,
    }


class Dataset:
    """A dataset folder of kind ``push`` or ``clm``. Use :meth:`create` or :meth:`open`."""

    def __init__(self, root: Path, info: dict):
        self.root = Path(root)
        self.info = info
        self.kind: str = info["kind"]
        self.keys = keys_for(self.kind)

    # --- construction ------------------------------------------------------------------------
    @classmethod
    def create(
        cls,
        root: Path | str,
        kind: str,
        config: dict,
        fps: float | None = None,
    ) -> Dataset:
        """Create a dataset folder, or resume one made with exactly the same ``config`` and
        schema. A path that cannot hold a dataset (a file, a symlink loop, a folder that cannot
        be created) is a DatasetError naming it; nothing there is touched."""
        root = Path(root)
        info = {
            "format": "strawpush-dataset",
            "format_version": FORMAT_VERSION,
            "kind": kind,
            "fps": fps,
            "keys": {k: v.to_json() for k, v in keys_for(kind).items()},
            "config": plain(config),
            "strawpush_version": __version__,
        }
        check_folder_path(root)
        info_path = root / "meta" / "info.json"
        if info_path.exists():
            ds = cls(root, _read_info(info_path, "does not match what this generator writes"))
            if ds.kind != kind:
                raise DatasetError(
                    f"{root} holds a {ds.kind!r} dataset; refusing to add {kind!r} items to it"
                )
            _check_same_config(root, ds.info.get("config"), config, kind)
            ds.cleanup_partial()
            return ds
        try:
            if root.exists() and any(root.iterdir()):
                raise DatasetError(
                    f"{root} exists and is not a strawpush dataset (no meta/info.json); refusing "
                    "to write into it"
                )
            (root / "meta").mkdir(parents=True, exist_ok=True)
            (root / ITEM_DIRS[kind]).mkdir(parents=True, exist_ok=True)
            write_json_atomic(info_path, info)
        except OSError as e:
            raise DatasetError(
                f"cannot create the dataset folder {root}: {e.strerror or e}"
                + (f" ({e.filename})" if e.filename and str(e.filename) != str(root) else "")
            ) from e
        return cls(root, info)

    @classmethod
    def open(cls, root: Path | str) -> Dataset:
        root = Path(root)
        check_folder_path(root)
        info_path = root / "meta" / "info.json"
        if not info_path.exists():
            raise DatasetError(f"{root} is not a strawpush dataset: {info_path} is missing")
        return cls(root, _read_info(info_path, "is not one this strawpush reads"))

    # --- items --------------------------------------------------------------------------------
    @property
    def item_dir(self) -> Path:
        return self.root / ITEM_DIRS[self.kind]

    def item_path(self, index: int) -> Path:
        return self.item_dir / f"{ITEM_STEMS[self.kind]}_{index:06d}.h5"

    def item_paths(self) -> list[Path]:
        """Finished item files (``<stem>_NNNNNN.h5``; anything else in the folder is ignored)."""
        names = ITEM_NAMES[self.kind]
        return sorted(p for p in self.item_dir.glob("*.h5") if names.fullmatch(p.name))

    def done(self) -> set[int]:
        """Indices of items whose final file exists (complete by construction)."""
        return {name_index(p) for p in self.item_paths()}

    def pending(self, n: int) -> Pending:
        """Indices ``0..n-1`` still to do: neither finished nor recorded as failed (lazily:
        nothing of size ``n`` is built)."""
        skip = self.done() | {
            f["index"] for f in self.failures() if isinstance(f.get("index"), int)
        }
        return Pending(n, skip)

    def set_aside_corrupt(self) -> list[Path]:
        """Check every finished item (:func:`~strawpush.data.item_checks.check_item` without the
        values: readable, of this kind and index, every frame stored, checksums hold) and rename
        each damaged one to ``<name>.corrupt`` (kept, never deleted), so that a resumed run redoes
        it. Returns the new paths."""
        moved = []
        for p in self.item_paths():
            if check_item(p, self.kind, values=False).problems:
                dest = p.with_name(p.name + CORRUPT_SUFFIX)
                k = 1
                while dest.exists():
                    dest = p.with_name(f"{p.name}{CORRUPT_SUFFIX}{k}")
                    k += 1
                os.replace(p, dest)
                moved.append(dest)
        return moved

    def cleanup_partial(self) -> list[Path]:
        """Remove ``.tmp`` files left by an interrupted run; returns what was removed (one that
        cannot be removed, on a read-only disk, is left: it is never read as an item)."""
        removed = []
        for folder in (self.item_dir, self.root / "meta"):
            for p in folder.glob("*.tmp"):
                if remove_temp(p):
                    removed.append(p)
        return removed

    def write_item(self, index: int, arrays: dict[str, np.ndarray], attrs: dict) -> int:
        """Write item ``index`` atomically (its index stored in it); refuses to overwrite a
        finished item."""
        path = self.item_path(index)
        if path.exists():
            raise DatasetError(f"{path} already exists; finished items are never overwritten")
        return write_h5_atomic(path, arrays, attrs, self.keys, self.kind, index)

    def read_item(self, index_or_path: int | Path) -> tuple[dict[str, np.ndarray], dict]:
        """Every array and the meta of one item, checked
        (:func:`~strawpush.data.item_checks.load_item`: DatasetError naming the file)."""
        path = self.item_path(index_or_path) if isinstance(index_or_path, int) else index_or_path
        item = load_item(Path(path), self.kind)
        return item.arrays, item.meta

    def iter_items(self) -> Iterator[tuple[Path, dict[str, np.ndarray], dict]]:
        for p in self.item_paths():
            arrays, meta = self.read_item(p)
            yield p, arrays, meta

    # --- failures and statistics --------------------------------------------------------------
    def record_failure(self, index: int, reason: str, detail: dict | None = None) -> None:
        """Append a dropped item to ``meta/failed.jsonl`` (``index`` is the episode number for
        push sets and the sample number for clm sets, whose shard is in ``detail``)."""
        line = canonical_json({"index": index, "reason": reason, **(detail or {})})
        with open(self.root / "meta" / "failed.jsonl", "a") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())

    def failures(self) -> list[dict]:
        """Recorded failures; a line cut short by a crash is skipped."""
        p = self.root / "meta" / "failed.jsonl"
        if not p.exists():
            return []
        out = []
        for line in read_text_file(p, MAX_FAILED_BYTES).splitlines():
            try:
                out.append(json.loads(line))
            except ValueError:
                continue
        return out

    def write_stats(self, stats: dict) -> None:
        write_json_atomic(self.root / "meta" / "stats.json", stats)

    def stats(self) -> dict | None:
        p = self.root / "meta" / "stats.json"
        return json.loads(read_text_file(p, MAX_META_BYTES)) if p.exists() else None


def as_dataset(ds: Dataset | str | os.PathLike) -> Dataset:
    """``ds`` itself, or the dataset folder at that path opened (:meth:`Dataset.open`)."""
    return ds if isinstance(ds, Dataset) else Dataset.open(Path(ds))


def worker_dataset(root: Path | str) -> Dataset:
    """:meth:`Dataset.open` in a generator's worker: its error says which host and process could
    not see the folder (every node must reach it at the same path)."""
    try:
        return Dataset.open(root)
    except DatasetError as e:
        raise DatasetError(
            f"{e} (seen from host {socket.gethostname()}, pid {os.getpid()}: the output folder "
            "must be reachable at the same path on every node, e.g. on a shared filesystem)"
        ) from None


def check_folder_path(root: Path) -> None:
    """DatasetError naming ``root`` if it is a symlink loop (or dangling) or not a folder."""
    if root.is_symlink():
        try:
            root.resolve(strict=True)
        except (OSError, RuntimeError) as e:
            raise DatasetError(
                f"{root} is a symbolic link that leads nowhere (a loop or a missing target: "
                f"{e}); point it at a folder or use another path"
            ) from e
    if root.exists() and not root.is_dir():
        raise DatasetError(f"{root} exists and is a file, not a dataset folder")


def _read_info(info_path: Path, refusal: str) -> dict:
    """``meta/info.json``, parsed; DatasetError naming it and saying its first problem
    (:func:`~strawpush.data.schema.info_problems`) when it is no valid schema, and, for a key
    declared otherwise, that the schema ``refusal``."""
    try:
        info = json.loads(read_text_file(info_path, MAX_META_BYTES))
    except (ValueError, RecursionError) as e:
        raise DatasetError(f"{info_path} cannot be read: {e}") from e
    bad = info_problems(info)
    if bad:
        what = f"the declared schema {refusal}" if bad[0].startswith("key ") else "invalid"
        raise DatasetError(f"{info_path}: {what}: {bad[0]}")
    return info


def _check_same_config(root: Path, stored: Any, config: dict, kind: str) -> None:
    """A DatasetError unless the ``stored`` config is ``config``; the message lists what
    differs, and says when the stored one lacks keys this strawpush records (made before they
    were recorded, such as the finger: regenerate it)."""
    if canonical_json(stored) != canonical_json(config):
        old = stored if isinstance(stored, dict) else {}
        new = plain(config)
        diffs = config_diff(old, new, set(old) | set(new))
        diff = "; ".join(diffs[:5]) + (" ..." if len(diffs) > 5 else "") or "config differs"
        lacks = sorted(set(new) - set(old))
        if lacks:
            diff += (
                f"; it does not record {', '.join(lacks)}: it was made before strawpush "
                f"recorded them, {regenerate_hint(kind)}"
            )
        raise DatasetError(
            f"{root} was generated with a different config ({diff}); use another output "
            "folder or the same options to resume"
        )
