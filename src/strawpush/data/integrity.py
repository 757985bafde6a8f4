"""Checksums of item files, and the check that an item is of its dataset's kind.

Every item file :func:`strawpush.data.store.write_h5_atomic` writes carries three layers of
protection, so that a damaged file is never taken for a finished one:

* HDF5's own: every array is stored with the Fletcher-32 filter (``fletcher32=True``: a checksum
  per chunk, verified by HDF5 whenever the chunk is read), and the file uses the HDF5 1.10 format,
  whose superblock, object headers (the attributes live there) and chunk indices carry checksums
  too, verified when the file is opened;
* a SHA-256 of each array's content (name, dtype, shape and bytes) in the array's ``sha256``
  attribute (:data:`HASH_ATTR`), and of the ``meta`` attribute in the file's ``meta_sha256``;
* the item's kind (``push`` / ``clm``) in the file's ``kind`` attribute, and its index in its
  ``index`` attribute (:data:`INDEX_ATTR`): a file copied to another item's name is no item
  (:func:`index_problem`).

A file of a few kB may also claim millions of frames: HDF5 reads chunks that were never written
as zeros. :func:`storage_problem` compares every array's shape with what the file stores.
:func:`content_id` names an item's content by its arrays' checksums: two files with the same one
hold the same arrays (a copy).

:func:`read_and_hash` reads every array of an open file (images in blocks), which makes HDF5
verify every chunk, and compares the hashes; :func:`verify_item` does it for one file path (what
a resumed generator runs on every finished item). An array without a ``sha256`` attribute
(written by an older strawpush, or rewritten by another tool) cannot be verified beyond HDF5's
checks: that is a note, not a problem. Neither changes a stored value: the arrays read back are
bit-identical to those written.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from strawpush.core.files import not_regular
from strawpush.data.schema import CLM_KEYS, PUSH_KEYS, Key

__all__ = [
    "HASH_ATTR",
    "INDEX_ATTR",
    "KIND_ATTR",
    "META_HASH_ATTR",
    "array_hash",
    "content_id",
    "index_problem",
    "kind_problem",
    "name_index",
    "read_and_hash",
    "storage_problem",
    "text_hash",
    "verify_item",
]

HASH_ATTR = "sha256"
META_HASH_ATTR = "meta_sha256"
KIND_ATTR = "kind"
INDEX_ATTR = "index"
_KEYS = {"push": PUSH_KEYS, "clm": CLM_KEYS}
_BLOCK = 256  # frames read (and hashed) at a time from an image array


def _header(name: str, dtype: np.dtype, shape: tuple[int, ...]) -> bytes:
    return json.dumps([name, np.dtype(dtype).str, list(shape)]).encode()


def array_hash(name: str, dtype: Any, shape: tuple[int, ...], blocks: Iterable[Any]) -> str:
    """SHA-256 (hex) of array ``name``: its dtype, shape and C-order bytes, given as the whole
    array or as consecutive blocks along axis 0."""
    h = hashlib.sha256(_header(name, dtype, tuple(shape)))
    for b in blocks:
        h.update(np.ascontiguousarray(b).tobytes())
    return h.hexdigest()


def text_hash(s: str) -> str:
    return hashlib.sha256(s.encode()).hexdigest()


def _attr_str(v: Any) -> str | None:
    if v is None:
        return None
    return v.decode() if isinstance(v, bytes) else str(v)


def kind_problem(f: Any, kind: str) -> str | None:
    """Why the open item file ``f`` is not an item of a ``kind`` dataset (None: it is).

    The file's ``kind`` attribute decides; a file without one (an older strawpush) is judged by
    its keys: holding every key of the other kind and not all of this kind's."""
    stored = _attr_str(f.attrs.get(KIND_ATTR))
    if stored is not None:
        if stored != kind:
            return f"holds a {stored!r} item (attribute kind), but this is a {kind!r} dataset"
        return None
    names = set(f.keys())
    for other, keys in _KEYS.items():
        if other != kind and set(keys) <= names and not set(_KEYS[kind]) <= names:
            return f"holds a {other!r} item (its keys), but this is a {kind!r} dataset"
    return None


def name_index(path: Path | str) -> int:
    """The index in an item file's name ``<stem>_NNNNNN.h5`` (also ``<name>.corrupt``)."""
    return int(Path(path).name.split("_")[-1].split(".")[0])


def index_problem(f: Any, path: Path) -> str | None:
    """Why the open item file ``f`` is not the item its name ``path`` says (None: it is): its
    ``index`` attribute is missing or another index (a copy of another item's file)."""
    stored = f.attrs.get(INDEX_ATTR)
    if stored is None:
        return (
            f"carries no item index (attribute {INDEX_ATTR!r}; written by an older strawpush or "
            "another tool): regenerate it"
        )
    want = name_index(path)
    if isinstance(stored, (int, np.integer)) and int(stored) == want:
        return None
    return (
        f"holds item {stored} (attribute {INDEX_ATTR!r}), but its name says item {want}: a copy "
        "of another item's file; delete it (a resumed run redoes the item)"
    )


def storage_problem(name: str, d: Any) -> str | None:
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


def content_id(f: Any, keys: dict[str, Key]) -> str | None:
    """The SHA-256 of the open item file's arrays' stored checksums: two files with the same one
    hold the same arrays. None when an array carries no checksum."""
    parts = []
    for name in keys:
        digest = _attr_str(f[name].attrs.get(HASH_ATTR)) if name in f else None
        if digest is None:
            return None
        parts.append(f"{name}:{digest}")
    return text_hash(";".join(parts))


def read_and_hash(
    f: Any, good: dict[str, Any], keys: dict[str, Key]
) -> tuple[dict[str, np.ndarray], list[str], list[str]]:
    """Read every array in ``good`` (name -> h5py dataset of ``f``) completely and check its
    hash: the non-image arrays read, and (problems, notes). Reading makes HDF5 verify each chunk's
    Fletcher-32 checksum; an array that cannot be read is a problem."""
    values: dict[str, np.ndarray] = {}
    problems: list[str] = []
    unhashed: list[str] = []
    for name, d in good.items():
        try:
            if len(keys[name].shape) == 3:  # images: block by block, never all at once
                n = d.shape[0]
                blocks = (d[s : s + _BLOCK] for s in range(0, n, _BLOCK))
                digest = array_hash(name, d.dtype, d.shape, blocks)
            else:
                values[name] = a = d[()]
                digest = array_hash(name, a.dtype, a.shape, [a])
            stored = _attr_str(d.attrs.get(HASH_ATTR))
        except Exception as e:  # a chunk whose checksum or compression fails, a bad header
            problems.append(f"key {name!r} cannot be read ({_err(e)}): corrupted data")
            continue
        if stored is None:
            unhashed.append(name)
        elif stored != digest:
            problems.append(
                f"key {name!r}: content checksum mismatch (sha256 {digest[:12]}..., written as "
                f"{stored[:12]}...): the data changed after writing (corrupted)"
            )
    try:
        meta = _attr_str(f.attrs.get("meta"))
        stored_meta = _attr_str(f.attrs.get(META_HASH_ATTR))
    except Exception as e:
        problems.append(f"the file's attributes cannot be read ({_err(e)}): corrupted")
    else:
        if meta is not None and stored_meta is not None and text_hash(meta) != stored_meta:
            problems.append("attribute 'meta': checksum mismatch: changed after writing")
    notes = []
    if unhashed:
        notes.append(
            f"keys {unhashed} carry no content checksum (written by an older strawpush or "
            "rewritten by another tool): only HDF5's own checks apply to them"
        )
    return values, problems, notes


def verify_item(path: Path, kind: str) -> list[str]:
    """Problems that make the item file ``path`` not a finished item of a ``kind`` dataset: no
    regular file, unreadable, of another kind or index, missing a key, claiming more than it
    stores, or failing a checksum (empty: intact)."""
    keys = _KEYS[kind]
    why = not_regular(path)
    if why:
        return [why]
    try:
        f = h5py.File(path, "r")
    except Exception as e:  # truncated, garbage, a header checksum that fails
        return [f"cannot be opened as HDF5 ({_err(e)}): truncated or corrupted"]
    with f:
        try:
            why = kind_problem(f, kind) or index_problem(f, path)
            if why:
                return [why]
            missing = sorted(set(keys) - set(f.keys()))
            if missing:
                return [f"missing keys {missing}"]
            good = {name: f[name] for name in keys}
            short = [m for m in (storage_problem(n, d) for n, d in good.items()) if m]
            if short:
                return short
        except Exception as e:
            return [f"cannot be read ({_err(e)}): corrupted"]
        _, problems, _ = read_and_hash(f, good, keys)
    return problems


def _err(e: BaseException) -> str:
    s = str(e).strip() or type(e).__name__
    return s if len(s) < 160 else s[:157] + "..."
