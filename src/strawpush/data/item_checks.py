"""The checks of one item file of a dataset (:func:`check_item`), for
:func:`strawpush.data.validate.validate`.

Per item file (``quick``: only the first four, which read every array but check no value):

* the file is a regular file and opens as HDF5 (its header checksums hold); its ``meta``
  attribute is a JSON object of at most :data:`~strawpush.data.schema.MAX_META_BYTES`;
* the item is of the dataset's kind (its ``kind`` attribute, or its keys: a CLM shard is no push
  episode) and the item its name says (its ``index`` attribute: no copy of another item);
* every schema key is present with the schema's per-frame shape and dtype (images uint8
  64x64x3) and stores every frame it claims (no chunk left unwritten), all keys have the same
  number of frames (> 0);
* every array can be read (decompressed) completely, every chunk's Fletcher-32 checksum and
  every array's SHA-256 (:mod:`strawpush.data.integrity`) hold;
* every value lies in its physical range (:mod:`strawpush.data.ranges`: contact locations on the
  membrane, forces 0..50 N, poses within reach, ...);
* no NaN/inf, except NaN in keys marked ``nan_ok`` (the stem location of a push) and there only
  where ``in_contact`` is False; an in-contact frame must have a finite location, and a frame
  without contact a NaN one (the schema's "NaN without contact");
* push: timestamps strictly increasing; zone in {0, 1, 2, 3}, 0 exactly when not in contact,
  and in contact the zone of the location (:func:`~strawpush.scene.finger.zone_of` of the
  default finger, either zone within :data:`ZONE_TOLERANCE_MM` of a boundary).

:func:`check_item` also gives the item's :func:`~strawpush.data.integrity.content_id`, by which
:func:`~strawpush.data.validate.validate` finds two files holding the same content.

A damaged file (truncated, garbage bytes, a corrupted compressed chunk) gives a problem, never an
exception.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any, NamedTuple

import h5py
import numpy as np

from strawpush.core.files import not_regular
from strawpush.data.integrity import (
    content_id,
    index_problem,
    kind_problem,
    read_and_hash,
    storage_problem,
)
from strawpush.data.itemfile import parse_meta
from strawpush.data.ranges import check_ranges
from strawpush.data.schema import FORMAT_VERSION, Key
from strawpush.scene.finger import FingerGeometry, zone_of

__all__ = ["ZONE_TOLERANCE_MM", "ItemCheck", "check_item", "check_values"]

#: A zone label may be that of any location within this distance of the stored one [mm]: a
#: contact on a zone boundary (rounded to float32) is either zone.
ZONE_TOLERANCE_MM = 0.1


class ItemCheck(NamedTuple):
    """What :func:`check_item` found in one item file."""

    problems: list[str]
    notes: list[str]
    frames: int  # 0 if unknown
    content: str | None  # its content_id (None: unknown)


def check_item(path: Path, keys: dict[str, Key], kind: str, quick: bool) -> ItemCheck:
    """Problems and notes of one item file, its number of frames and its content id."""
    problems: list[str] = []
    notes: list[str] = []
    why = not_regular(path)
    if why:
        return ItemCheck([why], [], 0, None)
    try:
        f = h5py.File(path, "r")
    except Exception as e:  # truncated, garbage, not HDF5, unreadable
        size = path.stat().st_size if path.exists() else 0
        why = f"cannot be opened as HDF5 ({_err(e)}; {size} bytes): truncated or corrupted"
        return ItemCheck([why], [], 0, None)
    content = None
    with f:
        try:
            n = _check_open(f, path, keys, kind, quick, problems, notes)
            content = content_id(f, keys)
        except Exception as e:  # HDF5 metadata whose checksum fails, a broken link table
            problems.append(f"cannot be read ({_err(e)}): corrupted")
            n = 0
    return ItemCheck(problems, notes, n, content)


def _check_open(
    f: Any,
    path: Path,
    keys: dict[str, Key],
    kind: str,
    quick: bool,
    problems: list[str],
    notes: list[str],
) -> int:
    """:func:`check_item` on the open file ``f``: appends to problems and notes, returns the
    number of frames."""
    _check_attrs(f, problems, notes)
    foreign = kind_problem(f, kind)
    if foreign:
        problems.append(foreign)
        return 0
    copied = index_problem(f, path)
    if copied:
        problems.append(copied)
    good, lengths = _check_keys(f, keys, problems)
    extra = sorted(set(f.keys()) - set(keys))
    if extra:
        notes.append(f"holds keys not in the schema: {extra}")
    n = max(lengths.values()) if lengths else 0
    if len(set(lengths.values())) > 1:
        common = Counter(lengths.values()).most_common(1)[0][0]
        odd = ", ".join(f"{k} {v}" for k, v in lengths.items() if v != common)
        problems.append(f"keys have different lengths: {common} frames, but {odd}")
        return n
    if lengths and n == 0:
        notes.append("holds 0 frames (an empty item)")
        return 0
    values, damaged, unverified = read_and_hash(f, good, keys)
    problems += damaged
    notes += unverified
    if not quick:
        problems += check_values(values, keys, kind)
        problems += check_ranges(values, kind)
    return n


def _check_attrs(f: Any, problems: list[str], notes: list[str]) -> None:
    """The file's ``meta`` attribute is a JSON object of a bounded size
    (:func:`~strawpush.data.itemfile.parse_meta`); its format version is this strawpush's."""
    try:
        meta = f.attrs.get("meta")
        if meta is None:
            notes.append("has no 'meta' attribute")
        else:
            parse_meta(meta)
    except ValueError as e:
        problems.append(str(e))
    except Exception as e:
        problems.append(f"attribute 'meta' is not readable ({_err(e)})")
    try:
        fv = f.attrs.get("format_version")
        if fv is not None and int(fv) != FORMAT_VERSION:
            problems.append(f"format_version {fv}, this strawpush reads {FORMAT_VERSION}")
    except Exception as e:
        problems.append(f"attribute 'format_version' is not readable ({_err(e)})")


def _check_keys(
    f: Any, keys: dict[str, Key], problems: list[str]
) -> tuple[dict[str, Any], dict[str, int]]:
    """The keys with the schema's shape and dtype (name -> h5py dataset), and every present
    key's number of frames."""
    good: dict[str, Any] = {}  # name -> h5py dataset with the schema's shape and dtype
    lengths: dict[str, int] = {}
    for name, key in keys.items():
        try:
            if name not in f:
                problems.append(f"missing key {name!r}")
                continue
            d = f[name]
            if not isinstance(d, h5py.Dataset):
                problems.append(f"key {name!r} is not an array")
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
        short = storage_problem(name, d)
        if short:
            problems.append(short)
            continue
        good[name] = d
    return good, lengths


def check_values(values: dict[str, np.ndarray], keys: dict[str, Key], kind: str) -> list[str]:
    """Problems of the values of one item: NaN/inf, NaN exactly without contact, and (push)
    timestamps and zones."""
    out: list[str] = []
    contact = values.get("in_contact")
    for name, a in values.items():
        key = keys[name]
        if a.dtype.kind not in "fc":
            continue
        per_frame = a.reshape(len(a), -1)
        nan = np.isnan(per_frame).any(axis=1)
        inf = np.isinf(per_frame).any(axis=1)
        if inf.any():
            out.append(f"key {name!r} has inf at {_frames_text(inf)}")
        if not key.nan_ok:
            if nan.any():
                out.append(f"key {name!r} has NaN at {_frames_text(nan)}")
        elif contact is not None:
            bad = nan & contact
            if bad.any():
                out.append(
                    f"key {name!r} is NaN at {_frames_text(bad)} while in_contact is True "
                    "(in-contact frames need a finite value)"
                )
            stray = ~nan & ~inf & ~contact
            if stray.any():
                out.append(
                    f"key {name!r} is finite at {_frames_text(stray)} while in_contact is False "
                    "(schema: NaN without contact)"
                )
    if kind == "push":
        t = values.get("timestamp")
        if t is not None and len(t) > 1:
            with np.errstate(invalid="ignore"):
                back = np.concatenate([[False], ~(np.diff(t) > 0)])
            back &= np.isfinite(t) & np.isfinite(np.roll(t, 1))
            if back.any():
                i = int(np.flatnonzero(back)[0])
                out.append(
                    f"timestamps not strictly increasing at {_frames_text(back)} "
                    f"(t[{i - 1}]={t[i - 1]:.6g} s, t[{i}]={t[i]:.6g} s)"
                )
        z = values.get("zone")
        if z is not None:
            out += _check_zones(z, contact, values.get("stem_location_mm"))
    return out


def _check_zones(z: np.ndarray, contact: np.ndarray | None, loc: np.ndarray | None) -> list[str]:
    """Problems of a push item's zone labels: in {0, 1, 2, 3}, 0 exactly without contact, and in
    contact the zone of the location (within :data:`ZONE_TOLERANCE_MM`)."""
    out = []
    bad = ~np.isin(z, (0, 1, 2, 3))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        out.append(f"key 'zone' is {int(z[i])} at {_frames_text(bad)} (allowed: 0, 1, 2, 3)")
    if contact is None:
        return out
    zero_in = (z == 0) & contact
    if zero_in.any():
        out.append(
            f"key 'zone' is 0 at {_frames_text(zero_in)} while in contact"
            + _off_membrane_hint(loc, zero_in)
        )
    nz_out = (z != 0) & ~contact & ~bad
    if nz_out.any():
        out.append(f"key 'zone' is nonzero at {_frames_text(nz_out)} without contact (must be 0)")
    if loc is not None:
        out += _zone_contradiction(z, contact & ~zero_in & ~bad, loc)
    return out


def _zone_contradiction(z: np.ndarray, labelled: np.ndarray, loc: np.ndarray) -> list[str]:
    """A problem where a ``labelled`` frame's zone is none of the zones
    (:func:`~strawpush.scene.finger.zone_of`, default finger) within :data:`ZONE_TOLERANCE_MM`
    of its location."""
    g = FingerGeometry()
    tol = ZONE_TOLERANCE_MM
    bad = np.zeros(len(z), dtype=bool)
    for i in np.flatnonzero(labelled & np.isfinite(loc)):
        x = float(loc[i])
        bad[i] = int(z[i]) not in {zone_of(g, (x + d) / 1000.0) for d in (-tol, 0.0, tol)}
    if not bad.any():
        return []
    k = int(np.flatnonzero(bad)[0])
    x = float(loc[k])
    return [
        f"key 'zone' is {int(z[k])} at {_frames_text(bad)} where stem_location_mm {x:.2f} mm "
        f"lies in zone {zone_of(g, x / 1000.0)} (the finger's zones; {tol:g} mm tolerance at "
        "their boundaries)"
    ]


def _off_membrane_hint(loc: np.ndarray | None, bad: np.ndarray) -> str:
    """' (stem_location_mm 62.05 at frame 77: beyond the membrane, 12.0..62.0 mm)' or ''."""
    if loc is None:
        return ""
    g = FingerGeometry()
    lo, hi = g.x_base * 1000.0, g.x_tip * 1000.0
    i = int(np.flatnonzero(bad)[0])
    x = float(loc[i])
    if np.isfinite(x) and not lo <= x <= hi:
        return (
            f" (stem_location_mm {x:.2f} at frame {i}: off the membrane, {lo:.1f}..{hi:.1f} mm;"
            " the schema has no zone for in-contact frames there)"
        )
    return ""


def _err(e: BaseException) -> str:
    s = str(e).strip() or type(e).__name__
    return s if len(s) < 160 else s[:157] + "..."


def _frames_text(bad: np.ndarray) -> str:
    """'frame 12' or 'frame 12 (and 3 more frames)' for a boolean per-frame mask."""
    idx = np.flatnonzero(bad)
    more = f" (and {len(idx) - 1} more frame{'s' if len(idx) > 2 else ''})" if len(idx) > 1 else ""
    return f"frame {int(idx[0])}{more}"
