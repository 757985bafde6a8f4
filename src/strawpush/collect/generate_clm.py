"""``strawpush generate clm``: the contact-localisation (CLM) calibration set.

As in the paper, a rod standing in for the stem is pressed on the **fixed** finger at ``locations``
points ``spacing`` mm apart along the cone axis (centred on the membrane; by default 10 locations
14.5 .. 59.5 mm from the lens, which are the pin rows), in 1 mm penetration steps, on every face the
stem can touch (angles around the cone axis). Default: 10 locations x 5 faces (-60, -30, 0, 30,
60 deg) x 3 penetrations (1, 2, 3 mm) = 150 samples, the paper's size.

The rod's press is :meth:`~strawpush.collect.clm_rig.CalibrationRig.press`; the plan of the grid and
of each sample's draws is :mod:`strawpush.collect.clm_plan`. A sample records the tactile image, the
untouched reference image (same style), the ground-truth contact location and force and the sample's
parameters (the shard's attributes: each sample's index, commanded location, settling time and
membrane friction, and its printing when the set draws it). Samples whose physics blew up or did not
settle, and samples without contact (0 mm penetration), are dropped and listed in
``meta/failed.jsonl``.

Randomness (rod tilt, membrane stiffness, lighting, pixel noise) of sample ``k`` is drawn from
``np.random.default_rng(np.random.SeedSequence([seed, k]))`` (its friction scale, its camera and
its finger's printing and mounting - :mod:`strawpush.collect.clm_print` - from streams of their
own, :mod:`strawpush.collect.clm_plan`) and the physics of every sample starts
from the same reset state, so the data do not depend on the number of workers or the order of work.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from tqdm import tqdm

from strawpush.collect.clm_plan import GEOMETRY, ClmConfig, plan_print, plan_sample
from strawpush.collect.clm_rig import CalibrationRig
from strawpush.core.config import check_int
from strawpush.core.errors import DatasetError, PhysicsError
from strawpush.core.parallel import RunStats, check_backend, run_tasks
from strawpush.data.itemfile import name_index, read_meta
from strawpush.data.schema import CLM_KEYS
from strawpush.data.stats import compute_stats
from strawpush.data.store import Dataset, worker_dataset
from strawpush.scene.config import MembraneConfig
from strawpush.sim.camera import TactileCamera

__all__ = [
    "NoContact",
    "ShardResult",
    "generate",
    "make_sample",
    "run_shard",
]


class NoContact(Exception):
    """The rod did not touch the membrane (e.g. 0 mm penetration): nothing to label."""


def make_sample(rig: CalibrationRig, cfg: ClmConfig, k: int) -> tuple[dict[str, Any], dict]:
    """Simulate and render sample ``k``: (one row per CLM key, per-sample extras).

    Raises PhysicsError (unstable / not settled) or NoContact.
    """
    plan, rng = plan_sample(cfg, k)
    stiffness = plan.stiffness * cfg.finger.spec.stiffness_scale  # the unit's membrane
    rig.set_stiffness(stiffness)
    friction = cfg.finger.membrane_config().friction * plan.friction_scale  # the unit's, drawn
    rig.set_friction(friction)
    res = rig.press(
        plan.location_mm / 1000.0,
        math.radians(plan.face_deg),
        plan.penetration_mm / 1000.0,
        math.radians(plan.rod_angle_deg),
        cfg.approach_s,
        cfg.settle_s,
    )
    if not res.in_contact:
        raise NoContact(f"the rod did not touch the membrane (force {res.force:.2e} N)")
    base, g = cfg.finger.style(), plan.light_gain  # the sample's lighting and noise
    printed = plan_print(cfg, k)  # the sample's dots, LEDs and mounting (None: the finger's)
    if printed is not None:
        base = printed.apply(base)
    style = replace(
        base,
        noise_std=float(cfg.noise_std),
        led_gain=base.led_gain * g,
        vignette=(base.vignette[0] * g, base.vignette[1] * g, base.vignette[2] * g),
    )
    rend = cfg.finger.make_renderer(rig.geometry, style)
    if cfg.noise_std > 0:
        tactile = rend.render(res.travel, rng)
        reference = rend.render(np.zeros(rig.n_pins), rng)
    else:
        tactile = rend.render(res.travel)
        reference = rend.reference
    camera = cfg.finger.camera(cfg.camera)
    if not camera.is_ideal:  # the sample's own camera (its draws seeded by the sample)
        cam = TactileCamera(
            camera, int(np.random.SeedSequence([cfg.seed, k, 0xCA3]).generate_state(1)[0])
        )
        tactile, reference = cam.capture(tactile), cam.reference(reference)
    row = {
        "tactile": tactile,
        "reference": reference,
        "location_mm": res.location_mm,
        "penetration_mm": plan.penetration_mm,
        "force": res.force,
        "face_deg": plan.face_deg,
        "rod_angle_deg": plan.rod_angle_deg,
        "membrane_stiffness": stiffness,
    }
    extra: dict[str, Any] = {
        "index": k,
        "commanded_location_mm": plan.location_mm,
        "settle_s": res.settle_time,
        "membrane_friction": rig.friction,
    }
    if printed is not None:
        extra["print"] = printed.record()
    return row, extra


# ------------------------------------------------------------------------------------------------
# Shards and workers
# ------------------------------------------------------------------------------------------------
class ShardResult(NamedTuple):
    shard: int
    written: int
    failed: int
    bytes: int


@functools.lru_cache(maxsize=1)  # a worker builds the rig once for all its shards
def _rig(radius_mm: float, length_mm: float, membrane: MembraneConfig) -> CalibrationRig:
    return CalibrationRig(radius_mm / 1000.0, length_mm / 1000.0, GEOMETRY, membrane=membrane)


def run_shard(cfg: ClmConfig, root: Path | str, shard: int) -> ShardResult:
    """Generate shard ``shard`` of ``cfg`` into the dataset at ``root`` (written atomically)."""
    ds = Dataset.open(root)
    rig = _rig(cfg.rod_radius_mm, cfg.rod_length_mm, cfg.finger.membrane_config())
    done: list[tuple[dict, dict]] = []  # (row, extra) of each sample made
    failures: list[tuple[int, str, dict]] = []
    for k in cfg.shard_samples(shard):
        try:
            done.append(make_sample(rig, cfg, k))
        except (PhysicsError, NoContact) as e:
            plan, _ = plan_sample(cfg, k)
            reason = "no_contact" if isinstance(e, NoContact) else "physics"
            detail = {"shard": shard, "message": str(e), **plan._asdict()}
            detail.pop("sample")
            failures.append((k, reason, detail))
    # Record the drops first (once per sample, also across resumed runs), then the shard.
    known = {(f.get("index"), f.get("reason")) for f in ds.failures()}
    for k, reason, detail in failures:
        if (k, reason) not in known:
            ds.record_failure(k, reason, detail)
    if not done:  # nothing to store (an HDF5 file with 0 rows cannot be chunked)
        return ShardResult(shard, 0, len(failures), 0)
    rows, extras = zip(*done, strict=True)
    arrays = {
        n: np.asarray([r[n] for r in rows], np.dtype(key.dtype)) for n, key in CLM_KEYS.items()
    }
    attrs = {
        "shard": shard,
        "sample_index": [e["index"] for e in extras],
        "commanded_location_mm": [e["commanded_location_mm"] for e in extras],
        "settle_s": [e["settle_s"] for e in extras],
        "membrane_friction": [e["membrane_friction"] for e in extras],
        "failed": [f[0] for f in failures],
        # each sample's printing and mounting (plan_print), only when the set draws them
        **({"print": [e["print"] for e in extras]} if "print" in extras[0] else {}),
        "finger": cfg.finger.to_dict(),
    }
    return ShardResult(shard, len(rows), len(failures), ds.write_item(shard, arrays, attrs))


def _finished_shard(root: Path | str, shard: int) -> ShardResult | None:
    """The result of shard ``shard`` if its file exists (a retried task: never written twice)."""
    path = worker_dataset(root).item_path(shard)
    if not path.exists():
        return None
    meta = read_meta(path)
    return ShardResult(
        shard, len(meta.get("sample_index", [])), len(meta.get("failed", [])), path.stat().st_size
    )


def _worker(job: tuple[dict, str, int]) -> ShardResult:
    cfg_json, root, shard = job
    done = _finished_shard(root, shard)
    if done is not None:
        return done
    try:
        return run_shard(ClmConfig.from_json(cfg_json), root, shard)
    except DatasetError:
        done = _finished_shard(root, shard)  # another attempt finished it meanwhile
        if done is None:
            raise
        return done


def generate(
    cfg: ClmConfig,
    out: Path | str,
    workers: int | None = None,
    progress_bar: bool = True,
    backend: str = "local",
    address: str | None = None,
) -> dict[str, Any]:
    """Generate (or resume) the calibration set of ``cfg`` in ``out``; returns a summary.

    ``backend``/``workers``/``address`` choose where shards run (:func:`strawpush.core.parallel.
    run_tasks`): ``workers`` local processes (default 1), or Ray tasks on the cluster at
    ``address`` (``workers`` then caps the tasks running at once; None: the cluster's CPUs).
    """

    if workers is not None or backend == "local":
        workers = check_int("workers", 1 if workers is None else workers, 1, 256)
    check_backend(backend, workers)
    ds = Dataset.create(out, "clm", cfg.to_json())
    corrupt = ds.set_aside_corrupt()  # damaged shard files are redone
    done = ds.done()
    todo = [s for s in range(cfg.n_shards) if s not in done]
    n_todo = sum(len(cfg.shard_samples(s)) for s in todo)
    t0 = time.perf_counter()
    results: list[ShardResult] = []
    bar = tqdm(
        total=n_todo,
        unit="sample",
        desc="clm",
        disable=not progress_bar or n_todo == 0,
        mininterval=0.5,
    )
    run = RunStats()
    n_proc = max(1, min(workers, len(todo))) if workers is not None else None
    jobs = [(cfg.to_json(), str(ds.root.resolve()), s) for s in todo]
    # one worker runs the shards in this process (run_tasks), more a pool or Ray tasks
    tasks = run_tasks(_worker, jobs, backend=backend, workers=n_proc, address=address, stats=run)
    try:
        for res in tasks:
            results.append(res)
            bar.update(len(cfg.shard_samples(res.shard)))
    finally:
        tasks.close()  # on an error or Ctrl-C: stops the workers
        bar.close()
    seconds = time.perf_counter() - t0
    stats = compute_stats(ds)
    ds.write_stats(stats)
    paths = ds.item_paths()
    total_bytes = sum(p.stat().st_size for p in paths)
    total_samples = int(stats["keys"].get("force", {}).get("count", 0)) if paths else 0
    new = sum(r.written for r in results)
    bad = {name_index(p) for p in corrupt}
    return {
        "out": str(ds.root),
        "samples_new": new,
        "dropped_new": sum(r.failed for r in results),
        "shards_new": sum(1 for r in results if r.written),
        "shards_skipped": len(done & set(range(cfg.n_shards))),
        "samples_total": total_samples,
        "shards_total": len(paths),
        "dropped_total": len({f.get("index") for f in ds.failures()}),
        "seconds": seconds,
        "samples_per_s": new / seconds if seconds > 0 else float("nan"),
        "bytes_total": total_bytes,
        "bytes_per_sample": total_bytes / total_samples if total_samples else float("nan"),
        "corrupt_set_aside": [str(p) for p in corrupt],
        "shards_redone": sum(1 for r in results if r.shard in bad and r.written),
        "workers": run.slots,  # the workers that ran (0: nothing was left to run)
        "backend": backend,
        "startup_s": run.startup_s,
        "overhead_ms": run.overhead_ms,
    }
