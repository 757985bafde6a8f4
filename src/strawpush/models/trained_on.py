"""What weights were trained under: the loop delay and the finger of their training data.

The trainer (:func:`strawpush.models.train.train`) stores :func:`training_conditions` of the
run's dataset folders in the run's config as ``config["trained_on"]``, so every checkpoint
(``last.pt``, ``best.pt``) and every slim export (:func:`~strawpush.models.checkpoints.
export_checkpoint`, :func:`~strawpush.models.clm_prune.export_pruned`) carries it::

    {
      "version": 1,
      "delay": {...} | None,        # DelayConfig.to_dict() of the training loop
      "delay_profile": "ideal" | "lab" | "custom" | "real" | "dry-run" | "mixed" | None,
      "finger": {"membrane": ..., "dots": ..., "renderer": ...} | None,
      "mixed": [],                  # "delay" and/or "finger" when the folders disagree
      "folders": [{"data", "kind", "source", "delay", "delay_profile", "finger"}, ...],
    }

Per folder, from its ``meta/info.json`` config: a push set made in simulation (``generate
push``, ``record`` on the sim rig) ran the loop of its ``"delay"`` (a profile name, a
``"lab,compute_frames=4"`` spec or a DelayConfig dict; absent: ``ideal``), ``delay_profile`` the
built-in profile that loop is (:func:`~strawpush.core.delays.profile_of`) or ``"custom"``; a
recording on the real robot (``robot`` not ``sim``, or ``source: real``) ran the real loop,
whose delays are not modelled (``delay`` None, ``delay_profile`` ``"real"``, ``"replay"`` for a
replayed one, ``"dry-run"`` for ``record --dry-run``'s simulated robot and camera); a CLM
calibration set has no control loop (``delay`` and ``delay_profile`` None).
The finger is the config's ``membrane`` / ``dots`` / ``renderer`` (or a ``finger`` dict of
them; a simulated set without them is refused: regenerate it); real data is None (the
real sensor).

Over the folders: the delay of the folders that have a loop (push sets) and the finger of all
of them when they agree; otherwise ``delay`` / ``finger`` None, ``delay_profile`` ``"mixed"``
and the condition named in ``mixed`` (each folder's own values stay in ``folders``).

Every checkpoint reader refuses weights without the record
(:func:`~strawpush.models.checkpoints.read_trained_on`): they were made before it existed and
are trained again on data made by this strawpush.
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


def _finger(cfg: dict, folder: Path | str) -> dict[str, str]:
    rec = cfg["finger"] if isinstance(cfg.get("finger"), dict) else cfg
    return Finger.recorded(rec, f"{folder}: meta/info.json's config").to_dict()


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
    out["finger"] = _finger(cfg, folder) if source == "sim" else None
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
