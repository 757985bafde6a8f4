"""``strawpush record``: run a controller on a robot + tactile sensor and record the pushes.

The same loop (:func:`strawpush.control.run_push`) runs on every rig
(:mod:`strawpush.task.rigs`), and every episode is written in the dataset schema
(:mod:`strawpush.data.schema`: one atomic HDF5 file per episode, ``meta/info.json``, resumable),
so real recordings can fine-tune the models trained on synthetic ones:

    SimRig        the MuJoCo testbed; ground-truth labels from the physics
    ReplayRig     a recorded episode played back in lockstep (the logged labels are kept)
    HardwareRig   the real robot and tactile camera; no ground truth

Real episodes have no ground truth: their label keys hold the schema's "no contact" values
(``stem_location_mm`` NaN, ``in_contact`` False, ``zone`` 0, ``contact_force`` 0, no
neighbour) and their attributes say ``"source": "real", "ground_truth": false``, so they
validate and every reader can tell them apart (the TFM needs only images, poses and actions;
the CLM's labels come from calibration sets).

Episode ``i`` is recorded as ``episode_i``; re-running the same command skips the finished
ones. A failure (a controller exception, a safety stop, Ctrl-C) stops the robot and the
recording, and every episode finished before it stays intact. Simulated episodes whose
physics blew up are dropped and listed in ``meta/failed.jsonl``, as ``generate push`` does.

Controllers come from the one registry (:func:`strawpush.control.registry.make_controller`);
CLM calibration sets on the real sensor are recorded by :mod:`strawpush.collect.calibration`.
:func:`episode_arrays` and :func:`episode_attrs` are the one conversion of a push's log to an
episode, for ``record`` and ``generate push``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from strawpush.control.base import Controller, PushLog, run_push
from strawpush.control.registry import make_controller
from strawpush.core.config import check_int
from strawpush.core.errors import ControllerError, PhysicsError
from strawpush.data.schema import PUSH_KEYS
from strawpush.data.stats import compute_stats, item_partials
from strawpush.data.store import MAX_ITEMS, Dataset, episode_run_summary
from strawpush.task.loop import PushSetup
from strawpush.task.outcome import episode_outcome
from strawpush.task.rigs import Rig

__all__ = ["RECORDER_VERSION", "episode_arrays", "episode_attrs", "record"]

RECORDER_VERSION = "record/v1"


# --- a push's log as a dataset episode (generate push and record) ----------------------------
def episode_arrays(log: PushLog, setup: PushSetup) -> dict[str, np.ndarray]:
    """The schema's arrays of a :class:`~strawpush.control.PushLog` of ``setup``'s push
    recorded with images: the labels from ``log.truth`` (the simulator's contact or a replay's
    logged labels; none: the schema's no-contact values), the controller's decisions (after the
    last frame none: 0, NaN) and the env's reward and end flags of those labels
    (:func:`~strawpush.task.outcome.episode_outcome`)."""
    n = len(log.timestamp)
    loc = np.full(n, np.nan)
    inc = np.zeros(n, bool)
    zone = np.zeros(n, np.int8)
    force = np.zeros(n, np.float32)
    other, other_loc = np.zeros(n, np.float32), np.full(n, np.nan, np.float32)
    for k, c in enumerate(log.truth):
        inc[k] = bool(c.in_contact)
        force[k] = float(c.force) if np.isfinite(c.force) else 0.0
        other[k], other_loc[k] = c.other_force, c.other_location_mm
        if inc[k]:
            loc[k] = c.location_mm
            zone[k] = c.zone
    return {
        "timestamp": np.asarray(log.timestamp, np.float64),
        "tactile": np.asarray(log.tactile, np.uint8),
        "ee_pose": np.asarray(log.ee_pose, np.float64),
        "planned_pose": np.asarray(log.planned_pose, np.float64),
        "twist": np.asarray(log.twist, np.float64),
        "stem_location_mm": loc.astype(np.float32),
        "in_contact": inc,
        "zone": zone,
        "contact_force": force,
        "neighbour_force": other,
        "neighbour_location_mm": other_loc,
        "action_residual_rate": np.append(np.asarray(log.decided_rate, np.float64), 0.0),
        "compute_ms": np.append(1000.0 * log.compute_s, 0.0).astype(np.float32),
        "controller_estimate_mm": np.append(log.estimate_mm, np.nan).astype(np.float32),
        **episode_outcome(
            inc, loc, setup.attrs.get("reference_location_mm"), setup.finger_length_mm
        ),
    }


def episode_attrs(arrays: dict[str, np.ndarray], setup: PushSetup) -> dict[str, Any]:
    """What every episode of ``setup``'s push records of it (``generate push`` and ``record``
    add their own): the setup's ``attrs``, the finger's length, ``touched`` (ever in contact),
    ``initial_zone`` (the zone of the first frame in contact; 0: never touched) and the
    arrays' partial statistics."""
    inc = arrays["in_contact"]
    return {
        **setup.attrs,
        "initial_zone": int(arrays["zone"][np.argmax(inc)]) if inc.any() else 0,
        "touched": bool(inc.any()),
        "finger_length_mm": setup.finger_length_mm,
        "partial_stats": item_partials(arrays, PUSH_KEYS),
    }


def _record_episode(
    ds: Dataset, rig: Rig, ctrl: Controller, controller: str, i: int, summary: dict[str, Any]
) -> None:
    """Run and write episode ``i`` (or, on the simulator, note it as failed); counts it."""
    try:
        with rig.episode(i) as ep:
            log = run_push(ep, ctrl, keep_images=True)
    except ControllerError as e:  # the robot is stopped on the way out of the episode
        raise ControllerError(f"episode {i}: {e}") from e
    except PhysicsError as e:
        if rig.robot_kind != "sim":
            raise
        ds.record_failure(i, f"physics unstable: {e}")
        summary["failed"].append({"index": i, "reason": str(e)})
        return
    arrays = episode_arrays(log, ep)
    has_truth = ep.truth is not None
    # ep.attrs is complete once the episode's context has closed (the robot's stops, the camera)
    attrs = {
        "index": i,
        "source": rig.source,
        "ground_truth": has_truth,
        "robot": rig.robot_kind,
        "sensor": rig.sensor_kind,
        "controller": controller,
        "fps": rig.fps,
        **episode_attrs(arrays, ep),
        "pivot_finger": np.asarray(ep.pivot_finger).tolist(),
    }
    summary["bytes"] += ds.write_item(i, arrays, attrs)
    summary["written"] += 1
    summary["redone"] += 1 if i in summary["corrupt_indices"] else 0
    summary["frames"] += len(arrays["timestamp"])
    summary["untouched"] += 0 if (attrs["touched"] or not has_truth) else 1


def record(
    out: Path | str,
    episodes: int,
    rig: Rig,
    controller: str = "open_loop",
    progress: bool = True,
    clm: str | None = None,
    tfm: str | None = None,
) -> dict[str, Any]:
    """Record (or resume) ``episodes`` episodes with ``controller`` on ``rig`` into ``out``
    (``clm`` / ``tfm``: weights for the controllers that use them).

    Returns a summary. Exceptions other than unstable sim physics stop the recording (the rig
    stops the robot); the episodes written before stay intact.
    """
    episodes = check_int("episodes", episodes, 1, MAX_ITEMS)
    ctrl = make_controller(controller, clm=clm, tfm=tfm)
    config = {  # a simulated finger's three choices at the top level, as generate push has them
        "recorder": RECORDER_VERSION,
        "robot": rig.robot_kind,
        "sensor": rig.sensor_kind,
        "controller": controller,
        **({"clm": str(clm)} if clm is not None else {}),
        **({"tfm": str(tfm)} if tfm is not None else {}),
        "devices": rig.config(),
        **(rig.finger.to_dict() if rig.finger is not None else {}),
    }
    ds = Dataset.create(out, "push", config, fps=rig.fps)
    corrupt = ds.set_aside_corrupt()  # a damaged episode is recorded again
    todo = ds.pending(episodes)
    summary = episode_run_summary(episodes, todo, corrupt)
    t0 = time.perf_counter()
    try:
        if todo:
            with (
                rig,
                tqdm(total=len(todo), desc="episodes", unit="ep", disable=not progress) as bar,
            ):
                for i in todo:
                    _record_episode(ds, rig, ctrl, controller, i, summary)
                    bar.update(1)
    finally:
        summary["wall_s"] = wall = time.perf_counter() - t0
        summary["episodes_per_s"] = summary["written"] / wall if wall > 0 else 0.0
        summary["frames_per_s"] = summary["frames"] / wall if wall > 0 else 0.0
        summary["total_done"] = len(ds.done())
        summary["root"] = str(ds.root)
        if ds.done():
            ds.write_stats(compute_stats(ds))
    return summary
