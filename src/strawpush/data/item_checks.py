"""Reading one item file of a dataset, checked in one place: :func:`check_item` lists every
problem (``dataset validate``, a resumed generator) and :func:`load_item` refuses the file on
the first one (every reader: the store, the torch datasets, the statistics, replay).

Per item file (docs/dataset.md, "Guarantees"): a regular file that opens as HDF5; the
attributes this strawpush writes (:mod:`strawpush.data.itemfile`: its kind, the index its name
says, ``format_version``, a bounded JSON ``meta`` with its checksum; a file without one is
refused, with how to regenerate it); every schema key with the schema's shape and dtype, in the
file and storing every frame it claims, all of one length; every array read whole (HDF5 checks
each chunk's Fletcher-32) and its SHA-256 compared (``images=False``: the images are not read);
with ``values``, the values' ranges and rules (:mod:`strawpush.data.values`), the record of the
frame each image shows (:func:`~strawpush.data.alignment.lag_problem`) and a push's reward and
end flags. :func:`check_item` also gives the item's content id (the SHA-256 of its arrays'
checksums, but ``compute_ms``'s, which a clock measures). A damaged file gives a problem, never
another exception.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from typing import Any, NamedTuple

import h5py
import numpy as np

from strawpush.core.errors import DatasetError
from strawpush.core.files import not_regular
from strawpush.data.alignment import lag_problem
from strawpush.data.itemfile import array_hash, name_index, parse_meta, text_hash
from strawpush.data.schema import (
    FORMAT_VERSION,
    HASH_ATTR,
    INDEX_ATTR,
    ITEM_NAMES,
    KIND_ATTR,
    META_HASH_ATTR,
    Key,
    keys_for,
    regenerate_hint,
)
from strawpush.data.values import outcome_problems, value_problems

__all__ = ["ItemCheck", "check_item", "load_item"]

_BLOCK = 256  # frames read (and hashed) at a time from an image array that is not kept


class ItemCheck(NamedTuple):
    """What :func:`check_item` found in one item file."""

    problems: list[str]
    notes: list[str]
    frames: int  # 0 if unknown
    content: str | None  # the content id (None: unknown)
    arrays: dict[str, np.ndarray]  # the arrays read (images only when kept)
    meta: dict  # the ``meta`` attribute ({} if unreadable)


def _failed(why: str) -> ItemCheck:
    return ItemCheck([why], [], 0, None, {}, {})


def check_item(
    path: Path, kind: str, *, images: bool = True, values: bool = True, keep: bool = False
) -> ItemCheck:
    """The problems and notes of the item file ``path`` of a ``kind`` dataset (module
    docstring): ``images`` reads and hashes the image arrays too (``keep``: whole, returned in
    ``arrays``; else block by block), ``values`` checks the values read."""
    why = not_regular(path)
    if why:
        return _failed(why)
    try:
        f = h5py.File(path, "r")
    except Exception as e:  # truncated, garbage, not HDF5, unreadable
        size = path.stat().st_size if path.exists() else 0
        return _failed(
            f"cannot be opened as HDF5 ({_err(e)}; {size} bytes): corrupted or truncated"
        )
    with f:
        try:
            return _inspect(f, path, kind, images, values, keep)
        except Exception as e:  # HDF5 metadata whose checksum fails, a broken link table
            return _failed(f"cannot be read ({_err(e)}): corrupted")


def load_item(path: Path, kind: str, *, images: bool = True) -> ItemCheck:
    """:func:`check_item` with every value checked (the images read and kept, or, with
    ``images=False``, not read); DatasetError naming ``path`` and its first problem."""
    c = check_item(Path(path), kind, images=images, values=True, keep=images)
    if c.problems:
        more = len(c.problems) - 1
        also = f" (and {more} more: `strawpush dataset validate` lists them)" if more else ""
        raise DatasetError(f"{path}: {c.problems[0]}{also}")
    return c


def _inspect(f: Any, path: Path, kind: str, images: bool, values: bool, keep: bool) -> ItemCheck:
    """:func:`check_item` on the open file ``f``."""
    keys = keys_for(kind)
    stored = _attr_str(f.attrs.get(KIND_ATTR))
    if stored != kind:
        if stored is None:
            return _failed(
                f"carries no item kind (attribute {KIND_ATTR!r}): written by an older strawpush "
                f"or another tool; {regenerate_hint(kind)}"
            )
        return _failed(f"holds a {stored!r} item (attribute kind), but this is a {kind!r} dataset")
    problems: list[str] = []
    notes: list[str] = []
    meta = _check_attrs(f, path, kind, problems)
    good, lengths = _check_keys(f, keys, kind, problems)
    extra = sorted(set(f.keys()) - set(keys))
    if extra:
        notes.append(f"holds keys not in the schema: {extra}")
    n = max(lengths.values()) if lengths else 0
    if len(set(lengths.values())) > 1:
        common = Counter(lengths.values()).most_common(1)[0][0]
        odd = ", ".join(f"{k} {v}" for k, v in lengths.items() if v != common)
        problems.append(f"keys have different lengths: {common} frames, but {odd}")
        return ItemCheck(problems, notes, n, None, {}, meta)
    if lengths and n == 0:
        notes.append("holds 0 frames (an empty item)")
    arrays = _read_and_hash(good, keys, images, keep, problems)
    if values and kind == "push" and (why := lag_problem(meta, n)):
        problems.append(why)
    if values:
        problems += value_problems(
            {k: a for k, a in arrays.items() if len(keys[k].shape) < 3}, keys, kind
        )
        problems += outcome_problems(arrays, meta) if kind == "push" else []
    content = None
    if len(good) == len(keys):
        content = text_hash(
            ";".join(
                f"{k}:{_attr_str(d.attrs[HASH_ATTR])}" for k, d in good.items() if not keys[k].clock
            )
        )
    return ItemCheck(problems, notes, n, content, arrays, meta)


def _check_attrs(f: Any, path: Path, kind: str, problems: list[str]) -> dict:
    """The file's ``meta`` attribute (a bounded JSON object whose checksum holds), format
    version and index; returns the meta ({} when it is unreadable)."""
    meta: dict = {}
    raw = f.attrs.get("meta")
    if raw is None:
        problems.append(f"has no 'meta' attribute: {regenerate_hint(kind)}")
    else:
        try:
            meta = parse_meta(raw)
        except ValueError as e:
            problems.append(str(e))
        else:
            digest = _attr_str(f.attrs.get(META_HASH_ATTR))
            if digest is None:
                problems.append(f"attribute 'meta' carries no checksum: {regenerate_hint(kind)}")
            elif text_hash(_attr_str(raw) or "") != digest:
                problems.append("attribute 'meta': checksum mismatch: changed after writing")
    fv = f.attrs.get("format_version")
    if fv is None or int(fv) != FORMAT_VERSION:
        problems.append(
            f"format_version {fv}, this strawpush reads {FORMAT_VERSION}: {regenerate_hint(kind)}"
        )
    index = f.attrs.get(INDEX_ATTR)
    if index is None:
        problems.append(
            f"carries no item index (attribute {INDEX_ATTR!r}): written by an older strawpush "
            f"or another tool; {regenerate_hint(kind)}"
        )
    elif ITEM_NAMES[kind].fullmatch(path.name):
        want = name_index(path)
        if not (isinstance(index, (int, np.integer)) and int(index) == want):
            problems.append(
                f"holds item {index} (attribute {INDEX_ATTR!r}), but its name says item {want}: "
                "a copy of another item's file; delete it (a resumed run redoes the item)"
            )
    return meta


def _check_keys(
    f: Any, keys: dict[str, Key], kind: str, problems: list[str]
) -> tuple[dict[str, Any], dict[str, int]]:
    """The keys with the schema's shape and dtype that store what they claim and carry a
    checksum (name -> h5py dataset), and every present key's number of frames."""
    good: dict[str, Any] = {}
    lengths: dict[str, int] = {}
    for name, key in keys.items():
        try:
            d = f.get(name)
            if not isinstance(d, h5py.Dataset):
                problems.append(
                    f"missing key {name!r}" if d is None else f"key {name!r} is not an array"
                )
                continue
            shape, dtype = tuple(d.shape), d.dtype
        except Exception as e:
            problems.append(f"key {name!r} cannot be read ({_err(e)}): corrupted")
            continue
        if len(shape) == 0:
            problems.append(f"key {name!r} is a scalar, expected frames along axis 0")
            continue
        lengths[name] = shape[0]
        if shape[1:] != key.shape or dtype != np.dtype(key.dtype):
            problems.append(
                f"key {name!r} has per-frame shape {shape[1:]} dtype {dtype}, schema says "
                f"{key.shape} {key.dtype}"
            )
            continue
        why = _storage_problem(name, d)
        if why is None and d.attrs.get(HASH_ATTR) is None:
            why = (
                f"key {name!r} carries no content checksum ({HASH_ATTR!r}): {regenerate_hint(kind)}"
            )
        if why:
            problems.append(why)
            continue
        good[name] = d
    return good, lengths


def _storage_problem(name: str, d: Any) -> str | None:
    """Why the h5py dataset ``d`` (key ``name``) does not hold the frames its shape claims
    (None: it does): stored outside the file, or chunks never written (read as zeros)."""
    if d.is_virtual or d.external:
        return f"key {name!r} is stored outside the file (virtual or external): refused"
    if d.size == 0:
        return None
    if d.chunks is None:
        stored, want = d.id.get_storage_size(), d.size * d.dtype.itemsize
        what = f"{stored} of its {want} bytes"
    else:
        stored = d.id.get_num_chunks()
        want = math.prod(-(-s // c) for s, c in zip(d.shape, d.chunks, strict=True))
        what = f"{stored} of its {want} chunks"
    if stored >= want:
        return None
    return (
        f"key {name!r} claims {d.shape[0]} frames but stores only {what} (HDF5 would read the "
        "rest as zeros): a truncated or crafted file"
    )


def _read_and_hash(
    good: dict[str, Any], keys: dict[str, Key], images: bool, keep: bool, problems: list[str]
) -> dict[str, np.ndarray]:
    """Read every array in ``good`` (images: only with ``images``; kept whole with ``keep``,
    else block by block) and compare its hash; returns the arrays kept. Reading makes HDF5
    verify each chunk's Fletcher-32 checksum; an array that cannot be read is a problem."""
    out: dict[str, np.ndarray] = {}
    for name, d in good.items():
        image = len(keys[name].shape) == 3
        if image and not images:
            continue
        try:
            if image and not keep:  # block by block, never all at once
                blocks = (d[s : s + _BLOCK] for s in range(0, d.shape[0], _BLOCK))
                digest = array_hash(name, d.dtype, d.shape, blocks)
            else:
                a = d[()]
                digest = array_hash(name, a.dtype, a.shape, [a])
            stored = _attr_str(d.attrs.get(HASH_ATTR)) or ""
        except Exception as e:  # a chunk whose checksum or compression fails, a bad header
            problems.append(f"key {name!r} cannot be read ({_err(e)}): corrupted data")
            continue
        if stored != digest:
            problems.append(
                f"key {name!r}: content checksum mismatch (sha256 {digest[:12]}..., written as "
                f"{stored[:12]}...): the data changed after writing (corrupted)"
            )
            continue
        if not image or keep:
            out[name] = a
    return out


def _attr_str(v: Any) -> str | None:
    if v is None:
        return None
    return v.decode() if isinstance(v, bytes) else str(v)


def _err(e: BaseException) -> str:
    s = str(e).strip() or type(e).__name__
    return s if len(s) < 160 else s[:157] + "..."
