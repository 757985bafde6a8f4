"""What weights were trained under: the loop delay and the finger of their training data.

The trainer (:func:`strawpush.models.train.train`) stores :func:`training_conditions` of the
run's dataset folders as ``config["trained_on"]``, so every checkpoint and slim export carries
it; weights without it are refused (:func:`~strawpush.models.checkpoints.read_checkpoint`). The
record (docs/delays.md, "Weights remember the loop they were trained under") holds ``version``,
``delay`` (the loop's ``DelayConfig.to_dict()``), ``delay_profile``, ``finger``, ``mixed`` (the
conditions the folders disagree in; those are then None, ``delay_profile`` ``"mixed"``) and each
folder's own values (:func:`folder_conditions`) under ``folders``.

Per folder, from its ``meta/info.json`` config: a push set made in simulation ran the loop of
its ``"delay"`` (absent: ``ideal``); a recording on the real robot ran the real loop, whose
delays are not modelled (``delay`` None, ``delay_profile`` ``"real"``, ``"replay"`` or
``"dry-run"``); a CLM calibration set has no loop. The finger is the config's ``membrane`` /
``dots`` / ``renderer`` (a simulated set without them is refused); real data has None.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from strawpush.core.delays import delay_from, profile_of
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data.store import Dataset
from strawpush.task.finger import Finger

__all__ = [
    "RECORD_VERSION",
    "folder_conditions",
    "training_conditions",
]

RECORD_VERSION = 1


def _source(cfg: dict) -> str:
    """What made a dataset's frames: "sim", "real", "replay" or "dry-run" (the simulated franky
    and camera of ``record --dry-run``, never real frames)."""
    robot = cfg.get("robot")
    if "dry-run" in (cfg.get("source"), (cfg.get("devices") or {}).get("source")):
        return "dry-run"
    if cfg.get("source") == "real" or robot == "franka" or cfg.get("sensor") == "camera":
        return "real"
    return "replay" if robot == "replay" else "sim"


def folder_conditions(folder: Path | str) -> dict[str, Any]:
    """The loop and finger one dataset folder was recorded under (see the module docstring);
    all None for a folder that is not a strawpush dataset (a task's own data: not known)."""
    out: dict[str, Any] = {"data": str(folder), "kind": None, "source": None}
    try:
        ds = Dataset.open(Path(folder))
    except DatasetError:  # the task's check_data says what is wrong with it, if anything
        return {**out, "delay": None, "delay_profile": None, "finger": None}
    cfg = ds.info.get("config") or {}
    source = _source(cfg)
    out.update(kind=ds.kind, source=source)
    delay: dict | None = None
    profile: str | None = None
    if ds.kind == "push" and source == "sim":
        try:
            d = delay_from(cfg.get("delay"))
        except ConfigError as e:
            raise DatasetError(f"{folder}: meta/info.json's delay is not a loop: {e}") from None
        delay, profile = d.to_dict(), profile_of(d) or "custom"
    elif ds.kind == "push":
        profile = source  # the real loop's own delays (not modelled)
    out.update(delay=delay, delay_profile=profile)
    if source == "sim":
        rec = cfg["finger"] if isinstance(cfg.get("finger"), dict) else cfg
        out["finger"] = Finger.recorded(rec, f"{folder}: meta/info.json's config").to_dict()
    else:
        out["finger"] = None
    return out


def _agreed(values: list[Any]) -> tuple[bool, Any]:
    """(whether the values agree, the common value or None)."""
    distinct = {repr(v) for v in values}
    return len(distinct) <= 1, values[0] if values else None


def training_conditions(data: Sequence[Path | str]) -> dict[str, Any]:
    """The ``trained_on`` record of a run on the dataset folders ``data`` (module docstring)."""
    folders = [folder_conditions(d) for d in data]
    loops = [(f["delay_profile"], f["delay"]) for f in folders if f["kind"] == "push"]
    same_delay, delay = _agreed(loops)
    same_finger, finger = _agreed([f["finger"] for f in folders])
    mixed = [name for name, same in (("delay", same_delay), ("finger", same_finger)) if not same]
    return {
        "version": RECORD_VERSION,
        "delay": delay[1] if same_delay and delay else None,
        "delay_profile": (delay[0] if delay else None) if same_delay else "mixed",
        "finger": finger if same_finger else None,
        "mixed": mixed,
        "folders": folders,
    }
