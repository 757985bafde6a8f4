"""One documented schema for strawpush datasets, simulated and real alike (docs/dataset.md).

A dataset is a folder: ``meta/info.json`` (kind, format version, fps, keys, the generator's
config), ``meta/stats.json``, ``meta/failed.jsonl`` and one HDF5 file per item, in
``episodes/`` (kind ``push``) or ``shards/`` (kind ``clm``), one dataset per key with frames (or
samples) along axis 0. This module defines the keys, the attributes every item file carries and
what a valid ``meta/info.json`` holds (:func:`info_problems`: the one check of it, for
:meth:`~strawpush.data.store.Dataset.open`, a resumed generator and ``dataset validate``);
:mod:`strawpush.data.store` reads and writes the folder.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass

__all__ = [
    "CLM_KEYS",
    "FORMAT_VERSION",
    "FPS_RANGE",
    "HASH_ATTR",
    "IMAGE_SHAPE",
    "INDEX_ATTR",
    "ITEM_DIRS",
    "ITEM_NAMES",
    "ITEM_STEMS",
    "KIND_ATTR",
    "MAX_FAILED_BYTES",
    "MAX_META_BYTES",
    "META_HASH_ATTR",
    "PUSH_KEYS",
    "Key",
    "info_problems",
    "keys_for",
    "regenerate_hint",
]

FORMAT_VERSION = 3  # 2: a push episode's action, reward, end flags, compute time, estimate;
#: 3: the neighbours' contact (neighbour_force, neighbour_location_mm)
IMAGE_SHAPE = (64, 64, 3)
#: The largest ``meta/info.json``, ``meta/stats.json`` and item ``meta`` attribute read [bytes]:
#: they are kilobytes; an hour-long episode (the timestamps' limit) at 60 Hz with a per-frame
#: list of ~30 bytes a frame would be 6.5 MB.
MAX_META_BYTES = 8 * 2**20
#: The largest ``meta/failed.jsonl`` read [bytes]: a line of 256 bytes for each of a million
#: dropped items or samples.
MAX_FAILED_BYTES = 256 * 2**20
#: The frame rates [Hz] a dataset may declare (``fps`` in ``meta/info.json``; the testbed's
#: tactile sensor runs at 60 Hz).
FPS_RANGE = (1.0, 10_000.0)
#: Item folder and file-name stem per dataset kind; an item file is named ``<stem>_NNNNNN.h5``
#: (:data:`ITEM_NAMES`).
ITEM_DIRS = {"push": "episodes", "clm": "shards"}
ITEM_STEMS = {"push": "episode", "clm": "shard"}
ITEM_NAMES = {kind: re.compile(rf"{stem}_\d{{6}}\.h5") for kind, stem in ITEM_STEMS.items()}
#: The attributes of an item file: every array's SHA-256 (name, dtype, shape, bytes), the
#: SHA-256 of the file's ``meta`` attribute, the item's kind and its index.
HASH_ATTR = "sha256"
META_HASH_ATTR = "meta_sha256"
KIND_ATTR = "kind"
INDEX_ATTR = "index"


@dataclass(frozen=True)
class Key:
    """One array of a dataset item: per-frame (or per-sample) ``shape`` and ``dtype``.

    nan: where NaN is allowed: ``""`` nowhere, ``"without contact"`` exactly where
    ``in_contact`` is False (the stem location), ``"anywhere"``. clock: a clock measures it, so
    a repeat of the push differs in it; an item's content id leaves it out.
    """

    shape: tuple[int, ...]
    dtype: str
    unit: str
    description: str
    nan: str = ""
    clock: bool = False

    def to_json(self) -> dict:
        d = asdict(self)
        d["shape"] = list(self.shape)
        return d


#: Keys of a pushing episode, per 60 Hz tactile frame.
PUSH_KEYS: dict[str, Key] = {
    "timestamp": Key((), "float64", "s", "time of the frame since the episode start"),
    "tactile": Key(IMAGE_SHAPE, "uint8", "BGR", "tactile image of the frame"),
    "ee_pose": Key(
        (6,), "float64", "m, rad", "finger-frame pose [x y z roll pitch yaw], base frame"
    ),
    "planned_pose": Key(
        (6,),
        "float64",
        "m, rad",
        "planned finger-frame pose for this frame (reference + planned residual): the TFM action",
    ),
    "twist": Key((6,), "float64", "m/s, rad/s", "twist sent to the robot to reach this frame"),
    "stem_location_mm": Key(
        (),
        "float32",
        "mm",
        "ground-truth stem contact along the cone axis from the lens; NaN without contact",
        nan="without contact",
    ),
    "in_contact": Key((), "bool", "", "ground truth: the main stem touches the finger"),
    "zone": Key((), "int8", "", "ground-truth contact zone 1/2/3, 0 without contact"),
    "contact_force": Key((), "float32", "N", "ground-truth normal force of the main stem"),
    # a cluster's other stems and berries pressing on the finger (what the CLM must not mistake
    # for the main stem): their total normal force and where along the axis it acts
    "neighbour_force": Key(
        (), "float32", "N", "ground-truth normal force of every other plant on the finger"
    ),
    "neighbour_location_mm": Key(
        (),
        "float32",
        "mm",
        "ground truth: the other plants' force-weighted contact along the cone axis from the "
        "lens; NaN while they do not touch the finger",
        nan="anywhere",
    ),
    # what a learner needs: the action at each frame, the env's reward and end of episode
    # (strawpush.task.outcome), what the controller measured; after the last frame no action
    "action_residual_rate": Key(
        (),
        "float64",
        "rad/s",
        "residual wrist rotation rate the controller decided at this frame (the env's action; "
        "under a compute delay applied later); 0 at the last frame",
    ),
    "reward": Key(
        (),
        "float64",
        "",
        "the env's reward of this frame: -|s - s_ref| / L, 0 without contact (or ground truth)",
    ),
    "terminated": Key(
        (), "bool", "", "the env's episode has ended by this frame (push done, stem lost)"
    ),
    "truncated": Key((), "bool", "", "the env's time limit has passed by this frame"),
    "compute_ms": Key(
        (), "float32", "ms", "the controller's time to decide this frame's action", clock=True
    ),
    "controller_estimate_mm": Key(
        (),
        "float32",
        "mm",
        "the controller's stem-location estimate when deciding at this frame; NaN: none",
        nan="anywhere",
    ),
}

#: Keys of a CLM calibration sample (a rod pressed on the fixed finger).
CLM_KEYS: dict[str, Key] = {
    "tactile": Key(IMAGE_SHAPE, "uint8", "BGR", "tactile image with the rod pressed"),
    "reference": Key(IMAGE_SHAPE, "uint8", "BGR", "untouched image, same lighting/membrane"),
    "location_mm": Key(
        (), "float32", "mm", "ground-truth contact along the cone axis from the lens"
    ),
    "penetration_mm": Key((), "float32", "mm", "commanded rod penetration into the membrane"),
    "force": Key((), "float32", "N", "ground-truth normal force"),
    "face_deg": Key((), "float32", "deg", "angle around the cone axis of the pressed face"),
    "rod_angle_deg": Key((), "float32", "deg", "rod tilt from the vertical, in the tangent plane"),
    "membrane_stiffness": Key((), "float32", "N/m", "pin stiffness of the sample's membrane"),
}


def keys_for(kind: str) -> dict[str, Key]:
    """The keys of a dataset of ``kind`` (one of :data:`ITEM_DIRS`)."""
    return {"push": PUSH_KEYS, "clm": CLM_KEYS}[kind]


def regenerate_hint(kind: str) -> str:
    """How to make a dataset of ``kind`` again with this strawpush (for what it refuses)."""
    command = "generate push" if kind == "push" else "generate clm"
    return f"regenerate it with this strawpush (`strawpush {command} --out DIR ...`)"


def info_problems(info: object, require_fps: bool = False) -> list[str]:
    """What is wrong with ``meta/info.json`` (parsed): its format, version and kind; ``fps``
    (when given, or ``require_fps``: a push dataset's) a number in :data:`FPS_RANGE`; ``config``
    (the generator's settings) a JSON object; every key declared as this strawpush's schema has
    it (shape and dtype). Empty: valid."""
    if not isinstance(info, dict):
        return ["is not a JSON object"]
    out = []
    if info.get("format") != "strawpush-dataset":
        out.append(f"format is {info.get('format')!r}, expected 'strawpush-dataset'")
    kind = info.get("kind")
    if info.get("format_version") != FORMAT_VERSION:
        out.append(
            f"format_version is {info.get('format_version')!r}; this strawpush reads version "
            f"{FORMAT_VERSION}: {regenerate_hint(kind if kind == 'clm' else 'push')}"
        )
    if kind not in ITEM_DIRS:
        return [*out, f"kind is {kind!r}, expected one of {sorted(ITEM_DIRS)}"]
    fps, (lo, hi) = info.get("fps"), FPS_RANGE
    if fps is not None or require_fps:
        if not (isinstance(fps, (int, float)) and not isinstance(fps, bool) and lo <= fps <= hi):
            out.append(f"fps is {fps!r}; a dataset's fps must be a number of {lo:g}..{hi:g} Hz")
    config = info.get("config")
    if not isinstance(config, dict):
        out.append(f"config is {config!r:.60}, not a JSON object (the generator's settings)")
    declared = info.get("keys")
    if not isinstance(declared, dict):
        return [*out, "has no 'keys' table"]
    for name, key in keys_for(kind).items():
        d = declared.get(name)
        if not isinstance(d, dict):
            out.append(f"key {name!r} is not declared (this strawpush writes {list(key.shape)})")
        elif list(d.get("shape") or []) != list(key.shape) or d.get("dtype") != key.dtype:
            out.append(
                f"key {name!r} is declared as shape {d.get('shape')} {d.get('dtype')}, this "
                f"strawpush writes shape {list(key.shape)} {key.dtype}"
            )
    return out
