"""One item file of a dataset (HDF5 via h5py), written atomically with checksums.

:func:`write_h5_atomic` builds the file in memory (a full disk is then a plain ``OSError`` of
ours, never an HDF5 error inside a half-written file), writes it to a temporary name in the same
folder, flushes it and renames it: a file with its final name is always complete. Every array is
stored with Fletcher-32 chunk checksums (HDF5 1.10 format, whose headers and chunk indices are
checksummed too) and its SHA-256 (:func:`array_hash`), the ``meta`` attribute with its SHA-256,
the file with its kind and index; the arrays read back are bit-identical to those written.
:mod:`strawpush.data.item_checks` checks all of it whenever an item file is read.
"""

from __future__ import annotations

import errno
import hashlib
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from strawpush import __version__
from strawpush.core.errors import DatasetError
from strawpush.core.files import not_regular, plain, remove_temp, write_atomic
from strawpush.data.schema import (
    FORMAT_VERSION,
    HASH_ATTR,
    INDEX_ATTR,
    KIND_ATTR,
    MAX_META_BYTES,
    META_HASH_ATTR,
    Key,
)

__all__ = [
    "array_hash",
    "canonical_json",
    "name_index",
    "parse_meta",
    "read_meta",
    "text_hash",
    "write_h5_atomic",
]

_CHUNK_FRAMES = 32
#: The HDF5 file format written: 1.10's, whose superblock, object headers and chunk indices carry
#: checksums (readable by HDF5 >= 1.10, h5py >= 2.10).
_LIBVER = ("v110", "v110")


def canonical_json(obj: Any) -> str:
    """JSON with sorted keys and plain floats: equal configs give equal strings."""
    return json.dumps(plain(obj), sort_keys=True, separators=(",", ":"))


def array_hash(name: str, dtype: Any, shape: tuple[int, ...], blocks: Iterable[Any]) -> str:
    """SHA-256 (hex) of array ``name``: its dtype, shape and C-order bytes, given as the whole
    array or as consecutive blocks along axis 0."""
    header = json.dumps([name, np.dtype(dtype).str, list(shape)]).encode()
    h = hashlib.sha256(header)
    for b in blocks:
        h.update(np.ascontiguousarray(b).tobytes())
    return h.hexdigest()


def text_hash(s: str) -> str:
    return hashlib.sha256(s.encode()).hexdigest()


def name_index(path: Path | str) -> int:
    """The index in an item file's name ``<stem>_NNNNNN.h5`` (also ``<name>.corrupt``)."""
    return int(Path(path).name.split("_")[-1].split(".")[0])


def _disk_full(e: BaseException) -> bool:
    """Whether an OSError (errno) or an h5py RuntimeError (its message) is a full disk."""
    if isinstance(e, OSError) and e.errno in (errno.ENOSPC, errno.EDQUOT):
        return True
    return "No space left on device" in str(e) or "errno = 28" in str(e)


def _check_arrays(path: Path, arrays: dict[str, np.ndarray], keys: dict[str, Key]) -> None:
    missing = sorted(set(keys) - set(arrays))
    extra = sorted(set(arrays) - set(keys))
    if missing or extra:
        raise DatasetError(f"{path.name}: missing keys {missing}, unexpected keys {extra}")
    n = None
    for name, key in keys.items():
        a = np.asarray(arrays[name])
        if a.shape[1:] != key.shape or a.dtype != np.dtype(key.dtype):
            raise DatasetError(
                f"{path.name}: key {name!r} has shape {a.shape[1:]} dtype {a.dtype}, schema "
                f"says {key.shape} {key.dtype}"
            )
        if n is None:
            n = a.shape[0]
        elif a.shape[0] != n:
            raise DatasetError(f"{path.name}: key {name!r} has {a.shape[0]} rows, expected {n}")


def _file_image(
    tmp: Path,
    arrays: dict[str, np.ndarray],
    attrs: dict[str, Any],
    keys: dict[str, Key],
    kind: str,
    index: int,
) -> bytes:
    """The bytes of the item's HDF5 file, built in memory (HDF5 never writes to the disk, so a
    full disk is a plain OSError of ours, never an HDF5 error in a half-written file)."""
    meta = canonical_json(attrs)
    with h5py.File(tmp, "w", driver="core", backing_store=False, libver=_LIBVER) as f:
        for name in keys:
            a = np.asarray(arrays[name])
            opts: dict[str, Any] = {"fletcher32": True}
            if a.ndim >= 3 and a.shape[0] > 0:  # images: lossless, chunked along time
                chunks = (min(_CHUNK_FRAMES, max(1, a.shape[0])), *a.shape[1:])
                opts.update(chunks=chunks, compression="gzip", compression_opts=4, shuffle=True)
            d = f.create_dataset(name, data=a, **opts)
            d.attrs[HASH_ATTR] = array_hash(name, a.dtype, a.shape, [a])
        f.attrs["meta"] = meta
        f.attrs["strawpush_version"] = __version__
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs[KIND_ATTR] = kind
        f.attrs[INDEX_ATTR] = int(index)
        f.attrs[META_HASH_ATTR] = text_hash(meta)
        f.flush()
        return bytes(f.id.get_file_image())


def write_h5_atomic(
    path: Path,
    arrays: dict[str, np.ndarray],
    attrs: dict[str, Any],
    keys: dict[str, Key],
    kind: str,
    index: int,
) -> int:
    """Write ``arrays`` (checked against ``keys``) and JSON ``attrs`` to ``path`` atomically,
    with checksums and the item's ``kind`` and ``index`` (module docstring).

    Returns the file size in bytes. A full disk raises DatasetError and leaves no partial file.
    """
    _check_arrays(path, arrays, keys)
    tmp = path.with_name(path.name + ".tmp")
    try:
        write_atomic(path, _file_image(tmp, arrays, attrs, keys, kind, index))
    except (DatasetError, OSError, ValueError, RuntimeError) as e:  # h5py: RuntimeError on ENOSPC
        remove_temp(tmp)
        if _disk_full(e.__cause__ or e):  # write_atomic's DatasetError: the OSError beneath
            raise DatasetError(
                f"disk full while writing {path}; the items already written are intact - free "
                "space and re-run the same command to resume"
            ) from e
        if isinstance(e, DatasetError):
            raise
        raise DatasetError(f"could not write {path}: {e}") from e
    return path.stat().st_size


def parse_meta(raw: Any) -> dict:
    """An item's ``meta`` attribute ``raw`` as a dict; ValueError saying why when it is longer
    than :data:`~strawpush.data.schema.MAX_META_BYTES`, not JSON or not a JSON object."""
    text = raw.decode() if isinstance(raw, bytes) else str(raw)
    if len(text) > MAX_META_BYTES:
        raise ValueError(
            f"attribute 'meta' is {len(text)} bytes, more than the {MAX_META_BYTES} allowed"
        )
    try:
        meta = json.loads(text)
    except (ValueError, RecursionError) as e:
        raise ValueError(f"attribute 'meta' is not JSON ({str(e)[:100]})") from None
    if not isinstance(meta, dict):
        raise ValueError("attribute 'meta' is not a JSON object")
    return meta


def read_meta(path: Path) -> dict:
    """The meta of the item file ``path`` alone (:func:`parse_meta` of its ``meta`` attribute;
    the arrays are not read or checked: for the generators' statistics of what they wrote);
    DatasetError naming it when it cannot be read or has no meta that is a JSON object."""
    why = not_regular(path)
    if why:
        raise DatasetError(f"{path}: {why}")
    try:
        with h5py.File(path, "r") as f:
            raw = f.attrs.get("meta")
            if raw is None:
                raise DatasetError(f"{path}: has no 'meta' attribute")
            return parse_meta(raw)
    except ValueError as e:
        raise DatasetError(f"{path}: {e}") from None
    except OSError as e:
        raise DatasetError(f"{path}: cannot be read ({e}); run `strawpush dataset validate`") from e
