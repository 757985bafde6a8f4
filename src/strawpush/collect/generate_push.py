"""``strawpush generate push``: the pushing dataset (TFM training data), parallel and resumable.

Each episode is one push in a randomly drawn scene variant, recorded at 60 Hz: a ``linear``,
``circular`` or ``planner`` reference in either direction, single stems and clusters, all three
zones, plus a smooth random residual wrist rotation (so the data shows what the action does);
docs/dataset.md lists what is drawn.

Episode ``i`` depends only on ``--seed`` and ``i`` (``SeedSequence([seed, i])``), not on the
number of workers or on interruptions. Each episode is written atomically by the worker that ran
it; re-running the same command skips finished (and recorded-failed) episodes, after checking
every finished file's checksums: a damaged one is set aside (``<name>.corrupt``) and redone.
Episodes whose physics went unstable are dropped and listed in ``meta/failed.jsonl``.
"""

from __future__ import annotations

import dataclasses
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from tqdm import tqdm

from strawpush.collect.record import episode_arrays, episode_attrs
from strawpush.control.base import Controller, ControlObservation, run_push
from strawpush.core.config import Config, check_int, setting
from strawpush.core.constants import MAX_NOISE_STD, TACTILE_FPS
from strawpush.core.delays import delay_from
from strawpush.core.errors import ConfigError, DatasetError, PhysicsError
from strawpush.core.parallel import RunStats, check_backend, run_tasks
from strawpush.core.trajectories import TRAJECTORY_KINDS
from strawpush.data.alignment import LAG_KEY
from strawpush.data.item_checks import load_item
from strawpush.data.stats import compute_stats
from strawpush.data.store import MAX_ITEMS, Dataset, episode_run_summary, worker_dataset
from strawpush.scene.config import MembraneConfig, StemConfig
from strawpush.sim.camera import camera_from, camera_setting
from strawpush.task.finger import Finger
from strawpush.task.push import TaskOptions
from strawpush.task.rigs import sim_task

__all__ = [
    "DEFAULT_EPISODES",
    "GeneratorConfig",
    "RandomResidual",
    "generate",
    "make_episode",
]

DEFAULT_EPISODES = 430  # the paper's pushing set


@dataclass(frozen=True)
class GeneratorConfig(Config):
    """Everything that decides an episode's content (saved in meta/info.json)."""

    SECTION: ClassVar[str] = "generate"

    seed: int = setting(0, lo=0, doc="episode i's draws come from SeedSequence([seed, i])")
    mix: tuple[tuple[str, float], ...] = (("linear", 0.35), ("circular", 0.35), ("planner", 0.3))
    cluster_fraction: float = setting(
        0.5, lo=0.0, hi=1.0, doc="fraction of episodes on the five-berry cluster"
    )
    minus_y_fraction: float = setting(
        0.5, lo=0.0, hi=1.0, doc="fraction of pushes along -y (mirrored finger mount)"
    )
    residual_max: float = setting(
        0.6, lo=0.0, hi=1.0, unit="rad/s", doc="peak of the random residual wrist rotation rate"
    )
    residual_fraction: float = setting(
        0.7, lo=0.0, hi=1.0, doc="fraction of episodes with a random residual (others open loop)"
    )
    randomize_scene: bool = setting(
        True, doc="draw the scene parameters and push profile per episode (docs/dataset.md)"
    )
    noise_std: float = setting(
        0.0, lo=0.0, hi=MAX_NOISE_STD, unit="grey levels", doc="tactile pixel noise std"
    )
    #: recorded in meta/info.json and each episode's attrs only when not ideal
    delay: str = setting(
        "ideal",
        doc="the simulated loop's delays while recording: a profile (ideal, lab) or fields, "
        "e.g. lab,compute_frames=4 (docs/delays.md)",
        check=delay_from,
    )
    #: recorded in meta/info.json and each episode's attrs only when not ideal
    camera: str = camera_setting()
    #: always recorded, in meta/info.json at the top level (as ``membrane``, ``dots``,
    #: ``renderer``) and in each episode's attrs
    finger: Finger = field(default_factory=Finger)

    def _check(self) -> None:
        kinds = dict(self.mix)
        bad = sorted(set(kinds) - set(TRAJECTORY_KINDS))
        if bad or not kinds:
            raise ConfigError(
                f"mix kinds must be among {TRAJECTORY_KINDS}, got {sorted(kinds)}", param="mix"
            )
        if any(v < 0 for v in kinds.values()) or sum(kinds.values()) <= 0:
            raise ConfigError(
                f"mix weights must be >= 0 and not all zero, got {kinds}", param="mix"
            )

    def to_json(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d.pop("finger")
        d.update(self.finger.to_dict())  # the unit only when not nominal
        d["mix"] = {k: v for k, v in self.mix}
        d["generator"] = "push/v1"
        if delay_from(self.delay).is_ideal:
            del d["delay"]
        if camera_from(self.camera).is_ideal:
            del d["camera"]
        return d


def _draw_options(cfg: GeneratorConfig, index: int, rng: np.random.Generator):
    """TaskOptions and residual profile of episode ``index``."""
    kinds = [k for k, _ in cfg.mix]
    w = np.array([v for _, v in cfg.mix], dtype=float)
    kind = str(rng.choice(kinds, p=w / w.sum()))
    direction = -1 if rng.random() < cfg.minus_y_fraction else 1
    scene = "cluster" if rng.random() < cfg.cluster_fraction else "single"
    zone = int(rng.integers(1, 4))
    opts: dict[str, Any] = {
        "trajectory": kind,
        "scene": scene,
        "zone": zone,
        "direction": direction,
        "seed": int(rng.integers(0, 2**31 - 1)),
        "finger": cfg.finger,
    }
    if cfg.randomize_scene:
        opts.update(
            distance=float(rng.uniform(0.04, 0.07)),
            angle=float(np.deg2rad(rng.uniform(30.0, 50.0))),
            duration=float(rng.uniform(1.6, 2.6)),
            stem_stiffness=float(StemConfig.stiffness * rng.uniform(0.6, 1.6)),
            stem_damping=float(StemConfig.damping * rng.uniform(0.7, 1.5)),
            berry_mass=float(rng.uniform(0.020, 0.030)),
            membrane_stiffness=float(MembraneConfig.stiffness * rng.uniform(0.8, 1.25)),
            contact_offset=float(rng.uniform(-0.0015, 0.0015)),
            jitter=float(rng.uniform(0.0, 0.005)) if scene == "cluster" else 0.0,
        )
    residual: dict[str, Any] = {"amplitudes": [], "freqs": [], "phases": []}
    if rng.random() < cfg.residual_fraction and cfg.residual_max > 0:
        n = 3
        amp = rng.dirichlet(np.ones(n)) * cfg.residual_max * rng.uniform(0.3, 1.0)
        residual = {
            "amplitudes": amp.tolist(),
            "freqs": rng.uniform(0.2, 1.5, n).tolist(),
            "phases": rng.uniform(0, 2 * np.pi, n).tolist(),
        }
    return TaskOptions(**opts), residual


class RandomResidual(Controller):
    """The episode's drawn residual rate (a sum of sinusoids of the step's time, or zero), sent
    open loop: it never looks at the images."""

    name = "random_residual"

    def __init__(self, residual: dict[str, Any]):
        self.residual = residual

    def act(self, obs: ControlObservation) -> float:
        a, f, p = self.residual["amplitudes"], self.residual["freqs"], self.residual["phases"]
        if not a:
            return 0.0
        t = obs.k * (1.0 / TACTILE_FPS)
        return float(
            sum(ai * np.sin(2 * np.pi * fi * t + pi) for ai, fi, pi in zip(a, f, p, strict=True))
        )


def make_episode(cfg: GeneratorConfig, index: int) -> tuple[dict[str, np.ndarray], dict]:
    """Simulate episode ``index``; returns (arrays per PUSH_KEYS, attrs). Raises PhysicsError."""
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, index]))
    options, residual = _draw_options(cfg, index, rng)
    task = sim_task(options, rng, cfg.noise_std, camera_from(cfg.camera))
    log = run_push(task.setup, RandomResidual(residual), keep_images=True, delay=cfg.delay)
    arrays = episode_arrays(log, task.setup)
    attrs = {
        "index": index,
        "seed": cfg.seed,
        "source": "sim",
        **episode_attrs(arrays, task.setup),
        "residual": residual,
        "fps": TACTILE_FPS,
    }
    if not log.delay.is_ideal:
        attrs["delay"] = log.delay.to_dict()
    if not task.camera.is_ideal:
        attrs["camera"] = task.camera.to_dict()
    if log.image_lag is not None and log.image_lag.any():  # which frame each image shows
        attrs[LAG_KEY] = [int(v) for v in log.image_lag]
    return arrays, attrs


# --- parallel driver ------------------------------------------------------------------------
_WORKER: dict[str, Any] = {}


def _init_worker(root: str, cfg: GeneratorConfig) -> None:
    _WORKER["ds"], _WORKER["cfg"] = worker_dataset(root), cfg


def _finished_result(ds: Any, index: int) -> dict[str, Any]:
    """Result of an episode whose file exists (written by an earlier attempt of the same task)."""
    path = ds.item_path(index)
    item = load_item(path, "push", images=False)
    return {
        "index": index,
        "status": "ok",
        "frames": item.frames,
        "bytes": path.stat().st_size,
        "wall": 0.0,
        "touched": bool(item.meta.get("touched", True)),
        "reused": True,
    }


def _run_one(index: int) -> dict[str, Any]:
    ds, cfg = _WORKER["ds"], _WORKER["cfg"]
    if ds.item_path(index).exists():  # a retried task (its worker died after writing): keep it
        return _finished_result(ds, index)
    t0 = time.perf_counter()
    try:
        arrays, attrs = make_episode(cfg, index)
    except PhysicsError as e:
        return {"index": index, "status": "failed", "reason": f"physics unstable: {e}"}
    try:
        nbytes = ds.write_item(index, arrays, attrs)
    except DatasetError:
        if ds.item_path(index).exists():  # another attempt finished it meanwhile: never twice
            return _finished_result(ds, index)
        raise
    return {
        "index": index,
        "status": "ok",
        "frames": len(arrays["timestamp"]),
        "bytes": nbytes,
        "wall": time.perf_counter() - t0,
        "touched": attrs["touched"],
    }


#: disk estimate of one episode, with a margin: docs/dataset.md measured 969 and 1,029 bytes per
#: 64x64x3 frame (gzip) and 650 frames/s at 4.6 episodes/s, i.e. about 141 frames per episode
EST_BYTES_PER_FRAME = 1100
EST_FRAMES_PER_EPISODE = 141


def _check_disk(out: Path, episodes: int) -> None:
    """ConfigError (``episodes``) when the episodes still to do in ``out`` (all of them in a new
    folder) would not fit in the free space of its disk (that of its nearest existing folder),
    estimated at :data:`EST_BYTES_PER_FRAME` x :data:`EST_FRAMES_PER_EPISODE` each. Checked
    before anything is written."""
    todo = episodes
    if (out / "meta" / "info.json").is_file():  # resumed: only what is left
        try:
            todo = len(Dataset.open(out).pending(episodes))
        except DatasetError:
            return  # Dataset.create says what is wrong with the folder
    need = todo * EST_FRAMES_PER_EPISODE * EST_BYTES_PER_FRAME
    where = next((p for p in (out.absolute(), *out.absolute().parents) if p.is_dir()), None)
    if where is None or need == 0:
        return  # Dataset.create says what is wrong with the path
    free = shutil.disk_usage(where).free
    if need > free:
        raise ConfigError(
            f"episodes: {todo} episodes to do need about {need / 1e9:.1f} GB "
            f"({EST_FRAMES_PER_EPISODE} frames x {EST_BYTES_PER_FRAME} bytes each), more than the "
            f"{free / 1e9:.1f} GB free on the disk of {where}; ask for at most "
            f"{episodes - todo + free // (EST_FRAMES_PER_EPISODE * EST_BYTES_PER_FRAME)} episodes "
            "or write to a disk with more space (nothing was written)",
            param="episodes",
        )


def generate(
    out: Path | str,
    episodes: int,
    cfg: GeneratorConfig,
    workers: int | None = None,
    progress: bool = True,
    backend: str = "local",
    address: str | None = None,
) -> dict[str, Any]:
    """Generate (or resume) ``episodes`` episodes into ``out``; returns a summary dict.

    ``backend``/``workers``/``address`` choose where episodes run (:func:`strawpush.core.parallel.
    run_tasks`): ``workers`` local processes (default 1), or Ray tasks on the cluster at
    ``address`` (``workers`` then caps the tasks running at once; None: the cluster's CPUs).
    """
    episodes = check_int("episodes", episodes, 1, MAX_ITEMS)
    if backend == "local" and workers is None:
        workers = 1
    check_backend(backend, workers)
    _check_disk(Path(out), episodes)
    ds = Dataset.create(out, "push", cfg.to_json(), fps=TACTILE_FPS)
    corrupt = ds.set_aside_corrupt()  # damaged episode files are redone
    todo = ds.pending(episodes)  # lazy: nothing of size `episodes` is built here
    summary = episode_run_summary(episodes, todo, corrupt)
    run = RunStats()
    t0 = time.perf_counter()
    if todo:
        bar = tqdm(total=len(todo), desc="episodes", unit="ep", disable=not progress)
        results = run_tasks(
            _run_one,
            todo,
            backend=backend,
            workers=workers,
            address=address,
            initializer=_init_worker,
            initargs=(str(ds.root.resolve()), cfg),
            stats=run,
        )
        try:
            for r in results:
                if r["status"] == "ok":
                    summary["written"] += 1
                    summary["redone"] += 1 if r["index"] in summary["corrupt_indices"] else 0
                    summary["frames"] += r["frames"]
                    summary["bytes"] += r["bytes"]
                    summary["untouched"] += 0 if r["touched"] else 1
                else:
                    ds.record_failure(r["index"], r["reason"])
                    summary["failed"].append(r)
                bar.update(1)
        finally:
            results.close()  # on an error or Ctrl-C: stops the workers
            ds.cleanup_partial()  # a worker stopped mid-write leaves its .tmp file behind
            bar.close()
    wall = time.perf_counter() - t0
    summary["wall_s"] = wall
    summary["episodes_per_s"] = summary["written"] / wall if wall > 0 else 0.0
    summary["frames_per_s"] = summary["frames"] / wall if wall > 0 else 0.0
    summary["bytes_per_frame"] = summary["bytes"] / summary["frames"] if summary["frames"] else 0.0
    summary["total_done"] = len(ds.done())
    summary["backend"] = backend
    summary["workers"] = run.slots  # the pool's real size (0: nothing was left to run)
    summary["startup_s"] = run.startup_s
    summary["overhead_ms"] = run.overhead_ms
    steady = wall - run.startup_s
    summary["steady_episodes_per_s"] = summary["written"] / steady if steady > 0 else 0.0
    ds.write_stats(compute_stats(ds))
    return summary
