"""Small file helpers shared by the datasets, the trainer, the benchmark and the CLI: atomic
writes (:func:`write_atomic`), bounded reads of regular files only (:func:`read_text_file`), and
the checks of a command's outputs before anything runs (:func:`refuse_inside`,
:func:`check_out_file`, :func:`make_dir`), whose errors name the parameter
(:class:`~strawpush.core.errors.ConfigError` ``.param``), so the CLI prints the flag.
"""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from strawpush.core.errors import ConfigError, DatasetError

__all__ = [
    "check_out_file",
    "config_diff",
    "make_dir",
    "not_regular",
    "plain",
    "read_json",
    "read_text_file",
    "refuse_foreign",
    "refuse_inside",
    "remove_temp",
    "write_atomic",
    "write_json_atomic",
]


def plain(obj: Any) -> Any:
    """``obj`` with NumPy arrays/scalars, tuples and paths turned into plain JSON types."""
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    return obj


def config_diff(old: dict, new: dict, keys: Iterable[str]) -> list[str]:
    """``key: old -> new`` (as JSON) for each of ``keys`` whose :func:`plain` values differ
    (a key one side lacks is null there): how a stored config differs from a new one."""
    return [
        f"{k}: {json.dumps(plain(old.get(k)))} -> {json.dumps(plain(new.get(k)))}"
        for k in sorted(keys)
        if plain(old.get(k)) != plain(new.get(k))
    ]


def remove_temp(path: Path | str) -> bool:
    """Remove the temporary file ``path`` if it is there; never raises (the one place that
    cleans up a temporary file): on a read-only or failing filesystem the cleanup must not hide
    the error that caused it. True when it is gone (or was never there)."""
    try:
        Path(path).unlink(missing_ok=True)
    except OSError:
        return False
    return True


def write_atomic(path: Path | str, data: bytes | str) -> None:
    """Write ``data`` to ``path`` via a flushed temporary file and a rename, so the file is
    either the old one or the whole new one. DatasetError (naming ``path``) when it cannot be
    written."""
    path = Path(path)
    if path.is_dir() or not path.name:
        raise DatasetError(f"could not write {path}: it is a folder, not a file")
    tmp = path.with_name(path.name + ".tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        remove_temp(tmp)
        raise DatasetError(f"could not write {path}: {e.strerror or e}") from e


def write_json_atomic(path: Path | str, obj: Any, indent: int = 2) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically (:func:`write_atomic`)."""
    write_atomic(path, json.dumps(plain(obj), indent=indent, allow_nan=True) + "\n")


def read_json(path: Path | str, remedy: str = "delete it") -> Any:
    """The JSON document in ``path``; DatasetError naming the file and what to do about it
    (``remedy``) when it cannot be read or is not JSON (a truncated or foreign file)."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as e:
        why = e.strerror if isinstance(e, OSError) and e.strerror else str(e).splitlines()[0]
        raise DatasetError(f"{path} is unreadable or not JSON ({why}); {remedy}") from e


_NOT_REGULAR = {
    stat.S_IFIFO: "a FIFO (named pipe)",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFSOCK: "a socket",
    stat.S_IFDIR: "a folder",
}


def not_regular(path: Path | str | int) -> str | None:
    """Why ``path`` (or an open file descriptor) is no regular file (``"is a FIFO (named pipe),
    not a regular file"``), or None when it is one (a symbolic link to one is) or cannot be looked
    at (its reader then says why). A FIFO would block its reader, a device such as ``/dev/zero``
    feed it without end."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    if stat.S_ISREG(mode):
        return None
    return f"is {_NOT_REGULAR.get(stat.S_IFMT(mode), 'not a file')}, not a regular file"


def read_text_file(path: Path | str, max_bytes: int) -> str:
    """The UTF-8 text of the regular file ``path``, at most ``max_bytes`` long; DatasetError
    naming it when it is no regular file (:func:`not_regular`: checked before it is opened, and
    again on the open file), is longer, or cannot be read or decoded."""
    path = Path(path)
    why = not_regular(path)
    try:
        if why is None:  # non-blocking: a FIFO swapped in meanwhile cannot block the open
            with os.fdopen(os.open(path, os.O_RDONLY | os.O_NONBLOCK), "rb") as f:
                why = not_regular(f.fileno())
                data = b"" if why else f.read(max_bytes + 1)
    except OSError as e:
        raise DatasetError(f"{path} cannot be read: {e.strerror or e}") from e
    if why:
        raise DatasetError(f"{path} {why}; it must be a regular file")
    if len(data) > max_bytes:
        raise DatasetError(
            f"{path} is {path.stat().st_size} bytes, more than the {max_bytes} allowed for it"
        )
    try:
        return data.decode()
    except UnicodeDecodeError as e:
        raise DatasetError(f"{path} is not UTF-8 text ({e})") from e


def _resolved(p: Path | str) -> Path:
    return Path(p).expanduser().resolve()


def refuse_inside(out: Path | str | None, *inputs: Path | str | None, param: str) -> None:
    """ConfigError naming ``param`` when the output path ``out`` is one of ``inputs`` or lies
    inside one of them (the folders and files a command reads), symlinks resolved: a command
    must not overwrite what it reads. ``None`` entries are skipped. Call it before writing."""
    if out is None:
        return
    o = _resolved(out)
    for inp in inputs:
        if inp is None:
            continue
        i = _resolved(inp)
        if o == i or i in o.parents:
            raise ConfigError(
                f"{param} {out} points inside {inp}, which this command reads; refusing to "
                "overwrite the input: write it outside (nothing was written)",
                param=param,
            )


#: the most bytes one file or folder name may have (NAME_MAX of Linux, macOS and Windows)
NAME_MAX = 255
#: files that mark a folder as a strawpush run (besides a dataset's meta/info.json)
_RUN_MARKS = {
    "best.pt": "training run",
    "last.pt": "training run",
    "bench_config.json": "benchmark",
}


def _kind_of(folder: Path) -> str | None:
    """``"dataset"``, ``"training run"`` or ``"benchmark"`` when ``folder`` is a strawpush one."""
    info = folder / "meta" / "info.json"
    try:
        if info.is_file() and json.loads(read_text_file(info, 1 << 20))["format"] == (
            "strawpush-dataset"
        ):
            return "dataset"
    except (DatasetError, ValueError, TypeError, KeyError, RecursionError):
        pass  # a foreign or damaged info.json: not a dataset
    return next((k for name, k in _RUN_MARKS.items() if (folder / name).is_file()), None)


def refuse_foreign(out: Path | str, param: str) -> None:
    """ConfigError naming ``param`` when a name in ``out`` is longer than :data:`NAME_MAX`
    bytes, or when a folder above ``out`` (its parent and up, symlinks resolved) is a strawpush
    dataset (``meta/info.json`` of format ``strawpush-dataset``), training run (``best.pt`` or
    ``last.pt``) or benchmark folder (``bench_config.json``): an output written there would
    overwrite what another command made. ``out`` itself may be one (a run resumed)."""
    for part in Path(out).parts:
        if len(os.fsencode(part)) > NAME_MAX:
            raise ConfigError(
                f"{param} {out}: the name {part[:16]}... is {len(os.fsencode(part))} bytes long, "
                f"too long (a file or folder name has at most {NAME_MAX})",
                param=param,
            )
    for folder in _resolved(out).parents:
        kind = _kind_of(folder)
        if kind:
            raise ConfigError(
                f"{param} {out} points inside {folder}, a strawpush {kind} folder; refusing to "
                "overwrite it: write it outside (nothing was written)",
                param=param,
            )


def check_out_file(path: Path | str | None, param: str) -> None:
    """ConfigError naming ``param`` when the output file ``path`` is an existing folder, has a
    file where one of its folders should be, or may not be written (:func:`refuse_foreign`;
    ``None``: nothing to check)."""
    if path is None:
        return
    p = Path(path)
    refuse_foreign(p, param)
    if p.is_dir():
        raise ConfigError(f"{param} {p} is a folder; give a file path", param=param)
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(f"{param} {p}: {parent} is a file, not a folder", param=param)
            break


def make_dir(path: Path | str, param: str = "out") -> Path:
    """Create the output folder ``path`` (and its parents) if needed; ConfigError naming
    ``param`` and the path when it is a file, cannot be created (read-only parent, ...) or may
    not be written (:func:`refuse_foreign`)."""
    p = Path(path)
    refuse_foreign(p, param)
    if p.exists() and not p.is_dir():
        raise ConfigError(f"{param} {p} is a file, not a folder", param=param)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ConfigError(f"{param} {p} is a file, not a folder", param=param) from None
    except NotADirectoryError:
        raise ConfigError(f"{param} {p}: one of its parents is a file", param=param) from None
    except OSError as e:
        raise ConfigError(
            f"cannot create the {param} folder {p}: {e.strerror or e}", param=param
        ) from None
    return p
