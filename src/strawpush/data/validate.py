"""Check a dataset folder against its schema (:mod:`strawpush.data.schema`): :func:`validate`.

:func:`validate` returns a :class:`Report`: *problems* make the dataset invalid, *notes* do not
(a leftover ``.tmp`` file, items the generator dropped, a missing ``meta/stats.json``, two items
holding the same content). Every problem names its file relative to the dataset folder, e.g.
``episodes/episode_000007.h5: key 'ee_pose' has NaN at frame 12``; a damaged file is reported,
never raised. Each item file gets the check every read of it runs
(:func:`~strawpush.data.item_checks.check_item`; ``quick``: no value or range), ``meta/info.json``
the one :meth:`Dataset.open` refuses a folder by (:func:`~strawpush.data.schema.info_problems`).
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from strawpush.core.errors import DatasetError
from strawpush.core.files import read_text_file
from strawpush.data.item_checks import check_item
from strawpush.data.itemfile import name_index
from strawpush.data.schema import (
    ITEM_DIRS,
    ITEM_NAMES,
    ITEM_STEMS,
    MAX_FAILED_BYTES,
    MAX_META_BYTES,
    info_problems,
)
from strawpush.data.store import CORRUPT_SUFFIX, Dataset, check_folder_path

__all__ = ["Problem", "Report", "short_list", "validate"]


@dataclass
class Problem:
    """One finding: ``where`` is a path relative to the dataset folder."""

    where: str
    message: str

    def __str__(self) -> str:
        return f"{self.where}: {self.message}"


@dataclass
class Report:
    """Result of :func:`validate`. ``ok`` is True when there are no problems (notes allowed)."""

    root: Path
    kind: str | None = None
    items: int = 0
    frames: int = 0
    quick: bool = False
    problems: list[Problem] = field(default_factory=list)
    notes: list[Problem] = field(default_factory=list)
    bad_items: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    @property
    def first_bad_item(self) -> Problem | None:
        """The first problem of the first bad item file (in file-name order)."""
        if not self.bad_items:
            return None
        first = self.bad_items[0]
        return next(p for p in self.problems if p.where == first)

    def to_json(self) -> dict:
        fb = self.first_bad_item
        return {
            "root": str(self.root),
            "kind": self.kind,
            "valid": self.ok,
            "quick": self.quick,
            "items": self.items,
            "frames": self.frames,
            "bad_items": self.bad_items,
            "first_bad_item": None if fb is None else str(fb),
            "problems": [str(p) for p in self.problems],
            "notes": [str(p) for p in self.notes],
        }


def validate(root: Path | str, quick: bool = False) -> Report:
    """Check the dataset folder ``root``; see the module docstring for what is checked.

    Raises DatasetError only when ``root`` is not a dataset folder at all (missing, not a
    folder, or holding neither ``meta/info.json`` nor an ``episodes``/``shards`` folder).
    """
    root = Path(root)
    check_folder_path(root)
    if not root.exists():
        raise DatasetError(f"{root} does not exist")
    info_path = root / "meta" / "info.json"
    present = [k for k, d in ITEM_DIRS.items() if (root / d).is_dir()]
    if not info_path.exists() and not present:
        raise DatasetError(
            f"{root} is not a strawpush dataset: no meta/info.json, no episodes/ or shards/ folder"
        )
    rep = Report(root=root, quick=quick)
    rep.kind = _check_info(root, info_path, present, rep)
    if rep.kind is None:
        return rep
    ds = Dataset(root, {"kind": rep.kind})
    item_dir = ds.item_dir
    if not item_dir.is_dir():
        rep.problems.append(Problem(ITEM_DIRS[rep.kind] + "/", "item folder is missing"))
        return rep
    paths = ds.item_paths()
    rep.items = len(paths)
    if not paths:
        rep.problems.append(Problem(ITEM_DIRS[rep.kind] + "/", "holds no items"))
    first_with: dict[str, str] = {}  # content id -> the first item holding it
    for p in paths:
        rel = p.relative_to(root).as_posix()
        c = check_item(p, rep.kind, values=not quick)
        notes = c.notes
        if c.content is not None and first_with.setdefault(c.content, rel) != rel:
            notes = [
                *notes,
                f"holds the same content as {first_with[c.content]} (every array's checksum): "
                "a copy made under its index, or an exact repeat; the splits keep the two "
                "together",
            ]
        rep.frames += c.frames
        rep.problems += [Problem(rel, m) for m in c.problems]
        rep.notes += [Problem(rel, m) for m in notes]
        if c.problems:
            rep.bad_items.append(rel)
    _check_folder(root, ds, paths, rep)
    return rep


def _check_info(root: Path, info_path: Path, present: list[str], rep: Report) -> str | None:
    """Check meta/info.json (:func:`~strawpush.data.schema.info_problems`); returns the kind to
    check items against (None: cannot go on)."""
    where = "meta/info.json"
    guess = present[0] if len(present) == 1 else None
    if not info_path.exists():
        rep.problems.append(Problem(where, "missing (the schema of the dataset)"))
        if guess:
            rep.notes.append(Problem(where, f"checking items as kind {guess!r} (from the folders)"))
        return guess
    text = _read_meta(root, where, rep)
    if text is None:
        return guess
    try:
        info = json.loads(text)
    except (ValueError, RecursionError) as e:
        rep.problems.append(Problem(where, f"cannot be read as JSON ({e})"))
        return guess
    kind = info.get("kind") if isinstance(info, dict) else None
    rep.problems += [Problem(where, m) for m in info_problems(info, require_fps=kind == "push")]
    return kind if kind in ITEM_DIRS else guess


def _check_folder(root: Path, ds: Dataset, paths: list[Path], rep: Report) -> None:
    """Notes on leftovers, stray files, gaps, failures and stats; problems on unreadable meta."""
    _note_leftovers(root, ds, rep)
    failures: list[dict] = []
    lines = _read_meta(root, "meta/failed.jsonl", rep, MAX_FAILED_BYTES)
    if lines is not None:
        for i, line in enumerate(lines.splitlines(), 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                if not isinstance(rec, dict):
                    raise ValueError("not a JSON object")
                failures.append(rec)
            except ValueError as e:
                rep.problems.append(Problem("meta/failed.jsonl", f"line {i} is not JSON ({e})"))
        if failures:
            reasons = Counter(str(r.get("reason", "?")) for r in failures)
            idx = sorted(int(r["index"]) for r in failures if isinstance(r.get("index"), int))
            text = ", ".join(f"{k} x{v}" for k, v in reasons.most_common())
            what = "sample(s)" if ds.kind == "clm" else "item(s)"  # clm records samples
            rep.notes.append(
                Problem(
                    "meta/failed.jsonl",
                    f"{len(failures)} {what} dropped by the generator ({text}); indices "
                    f"{short_list(idx)}",
                )
            )
    done = {name_index(p) for p in paths}
    # items that may legitimately be absent: push episodes that failed; clm shards whose
    # samples all failed (a clm record's "index" is the sample, "shard" its shard)
    item_key = "shard" if ds.kind == "clm" else "index"
    failed_idx = {r.get(item_key) for r in failures}
    if done:
        gaps = sorted(set(range(max(done) + 1)) - done - failed_idx)
        if gaps:
            rep.notes.append(
                Problem(
                    ITEM_DIRS[ds.kind] + "/",
                    f"{len(gaps)} item index(es) missing and not in meta/failed.jsonl: "
                    f"{short_list(gaps)} (generation unfinished?)",
                )
            )
    if not (root / "meta" / "stats.json").exists():
        rep.notes.append(Problem("meta/stats.json", "missing (written when generation completes)"))
    elif (stats_text := _read_meta(root, "meta/stats.json", rep)) is not None:
        try:
            stats = json.loads(stats_text)
            if stats.get("items") != len(paths):
                rep.notes.append(
                    Problem(
                        "meta/stats.json",
                        f"computed over {stats.get('items')} items, the dataset has "
                        f"{len(paths)} (stale)",
                    )
                )
        except (ValueError, RecursionError, AttributeError) as e:
            rep.problems.append(Problem("meta/stats.json", f"cannot be read as JSON ({e})"))


def _read_meta(root: Path, rel: str, rep: Report, max_bytes: int = MAX_META_BYTES) -> str | None:
    """The text of the metadata file ``root/rel`` (None when it is missing); a problem on
    ``rel`` when it is no regular file of at most ``max_bytes`` or cannot be read."""
    path = root / rel
    if not path.exists():
        return None
    try:
        return read_text_file(path, max_bytes)
    except DatasetError as e:  # "<path> is a FIFO ...": the report names the file
        rep.problems.append(Problem(rel, str(e).removeprefix(f"{path} ")))
        return None


def _note_leftovers(root: Path, ds: Dataset, rep: Report) -> None:
    """Notes on ``.tmp`` files, damaged items set aside and stray files in the item folder."""
    for p in sorted(root.rglob("*.tmp")):
        rep.notes.append(
            Problem(
                p.relative_to(root).as_posix(),
                "leftover temporary file of an interrupted write (not part of the dataset; the "
                "next generator run removes it)",
            )
        )
    stem, pattern = ITEM_STEMS[ds.kind], ITEM_NAMES[ds.kind]
    for p in sorted(ds.item_dir.iterdir()):
        if CORRUPT_SUFFIX in p.name and pattern.fullmatch(p.name.split(CORRUPT_SUFFIX)[0]):
            rep.notes.append(
                Problem(
                    p.relative_to(root).as_posix(),
                    "a damaged item set aside by a resumed run (which redid the item); not part "
                    "of the dataset - delete it once it is of no more use",
                )
            )
        elif p.suffix != ".tmp" and not pattern.fullmatch(p.name):
            rep.notes.append(
                Problem(p.relative_to(root).as_posix(), f"stray file (items are {stem}_NNNNNN.h5)")
            )


def short_list(xs: list, n: int = 10) -> str:
    """The first ``n`` of ``xs``, comma separated, and how many more there are."""
    s = ", ".join(str(x) for x in xs[:n])
    return s + (f", ... ({len(xs) - n} more)" if len(xs) > n else "")
