"""CLM calibration sets recorded on the real tactile sensor (``strawpush record --calibration``).

The grid is ``strawpush generate clm``'s (:class:`~strawpush.collect.clm_plan.ClmConfig`): the
operator presses a rod at each planned location, face and depth when asked, and every sample is
the median of a few camera frames, with a reference image taken with the rod lifted at each
location (:func:`record_calibration`). Force and membrane stiffness are not measured on the real
rig: those keys are 0 and the shard attributes say ``"force_measured": false``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from strawpush.collect.clm_plan import ClmConfig
from strawpush.core.errors import ConfigError
from strawpush.data.schema import CLM_KEYS
from strawpush.data.stats import compute_stats, item_partials
from strawpush.data.store import Dataset
from strawpush.robots.config import CalibrationConfig

__all__ = ["calibration_plan", "record_calibration"]


def calibration_plan(cal: CalibrationConfig) -> ClmConfig:
    """The ``generate clm`` grid (a ``ClmConfig``) for this plan; checks that the locations lie
    on the membrane."""
    try:
        return ClmConfig(
            locations=cal.locations,
            spacing_mm=cal.spacing_mm,
            faces_deg=cal.faces_deg,
            penetrations_mm=cal.penetrations_mm,
            samples_per_shard=cal.samples_per_shard,
        )
    except ConfigError as e:
        raise ConfigError(f"[calibration] plan: {e}") from None


class _Session:
    """The prompts and captures of one recording: the reference image is re-taken whenever the
    rod moves to a new (face, location)."""

    def __init__(self, sensor: Any, plan: ClmConfig, frames: int, prompt: Callable[[str], Any]):
        self.sensor, self.plan, self.frames, self.prompt = sensor, plan, frames, prompt
        self.locs = plan.locations_mm()
        self.reference: np.ndarray | None = None
        self.ref_key: tuple[int, int] | None = None

    def sample(self, k: int, rows: dict[str, list]) -> None:
        """Ask for sample ``k`` and append its row."""
        plan = self.plan
        fi, li, pi = plan.grid_index(k)
        face, loc = plan.faces_deg[fi], float(self.locs[li])
        pen = plan.penetrations_mm[pi]
        if self.ref_key != (fi, li):
            self.prompt(f"sample {k}: lift the rod off the membrane (reference image); Enter ")
            self.reference = self.sensor.capture_reference()
            self.ref_key = (fi, li)
        self.prompt(
            f"sample {k}/{plan.n_samples}: press the rod at {loc:.1f} mm from the lens, "
            f"face {face:+.0f} deg, {pen:g} mm deep; Enter when it is still "
        )
        rows["tactile"].append(self.sensor.capture_median(self.frames))
        rows["reference"].append(self.reference)
        rows["location_mm"].append(loc)
        rows["penetration_mm"].append(pen)
        rows["force"].append(0.0)
        rows["face_deg"].append(face)
        rows["rod_angle_deg"].append(0.0)
        rows["membrane_stiffness"].append(0.0)


def record_calibration(
    out: Path | str,
    sensor: Any,
    cal: CalibrationConfig,
    camera: dict[str, Any] | None = None,
    prompt: Callable[[str], Any] = input,
    progress: bool = True,
    source: str = "real",
) -> dict[str, Any]:
    """Record (or resume) a CLM calibration set with a connected camera sensor.

    Samples follow ``generate clm``'s order (face, then location, then penetration). Before the
    first depth at each location ``prompt`` asks to lift the rod and a reference image is taken;
    before each sample it asks to press the rod at the location, face and depth; the sample is
    the median of ``cal.frames`` new frames. A shard is written (atomically) when all its
    samples are taken; re-running resumes at the first unfinished shard. ``source`` is what the
    set says it is (``"dry-run"``: the simulated camera of ``record --calibration --dry-run``).
    """
    plan = calibration_plan(cal)
    config = {
        "recorder": "record-clm/v1",
        "source": source,
        "plan": cal.to_dict(),
        "camera": camera or {},
    }
    ds = Dataset.create(out, "clm", config)
    corrupt = ds.set_aside_corrupt()  # damaged shards are recorded again
    todo = [sh for sh in range(plan.n_shards) if sh not in ds.done()]
    n_todo = sum(len(plan.shard_samples(sh)) for sh in todo)
    summary: dict[str, Any] = {
        "requested": plan.n_samples,
        "written": 0,
        "shards": 0,
        "corrupt_set_aside": [str(p) for p in corrupt],
    }
    session = _Session(sensor, plan, cal.frames, prompt)
    with tqdm(total=n_todo, desc="samples", unit="sample", disable=not progress) as bar:
        for sh in todo:
            rows: dict[str, list] = {k: [] for k in CLM_KEYS}
            samples = list(plan.shard_samples(sh))
            for k in samples:
                session.sample(k, rows)
                bar.update(1)
            arrays = {k: np.asarray(v, dtype=np.dtype(CLM_KEYS[k].dtype)) for k, v in rows.items()}
            attrs = {
                "shard": sh,
                "samples": samples,
                "source": source,
                "force_measured": False,
                "stiffness_known": False,
                "frames_per_sample": cal.frames,
                "partial_stats": item_partials(arrays, CLM_KEYS),
            }
            ds.write_item(sh, arrays, attrs)
            summary["written"] += len(samples)
            summary["shards"] += 1
    ds.write_stats(compute_stats(ds))
    summary["total_done"] = sum(len(plan.shard_samples(sh)) for sh in ds.done())
    summary["root"] = str(ds.root)
    return summary
