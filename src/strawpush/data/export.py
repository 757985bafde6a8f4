"""Export a push dataset to the formats robot-learning tools load: LeRobotDataset v3.0 and Minari.

``strawpush dataset export DIR --format lerobot|minari --out OUT`` (docs/dataset.md, "Exporting",
has the layouts and features): :func:`export_lerobot` writes the LeRobotDataset v3.0 layout
(:mod:`strawpush.data.lerobot`), :func:`export_minari` a Minari dataset of
``strawpush/StemPush-v0``'s episodes (:func:`env_episode`). Both read every episode checked
(:meth:`~strawpush.data.store.Dataset.read_item`) and write to ``OUT.tmp``, renamed to ``OUT``
when complete (:func:`export_dataset`). pyarrow and minari are the optional ``[export]`` extra,
imported only when an export runs.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import os
import shutil
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from strawpush import ENV_ID
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.core.files import refuse_foreign, refuse_inside
from strawpush.data.lerobot import LeRobotWriter
from strawpush.data.store import Dataset
from strawpush.task.push import TaskOptions

__all__ = [
    "FORMATS",
    "INSTALL_HINT",
    "MINARI_ID",
    "env_episode",
    "export_dataset",
    "export_lerobot",
    "export_minari",
    "lerobot_columns",
    "reset_options",
]

FORMATS = ("lerobot", "minari")
INSTALL_HINT = 'pip install "strawpush[export]"'
#: The Minari dataset id ``export_minari`` writes by default (``namespace/name-vN``).
MINARI_ID = "strawpush/push-v0"


def _extra(name: str) -> Any:
    """Import the optional dependency ``name`` (the ``[export]`` extra), or a one-line
    DatasetError saying how to install it."""
    # the [export] extra's modules load only when an export runs (importlib: by name)
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as e:
        raise DatasetError(
            f"dataset export needs {name.split('.')[0]}, which is not installed: {INSTALL_HINT}"
        ) from e


# --- what an episode holds --------------------------------------------------------------------
def _episodes(root: Path | str, progress: bool) -> Iterator[tuple[Path, dict, dict]]:
    """Every episode of the push dataset ``root``, read checked, with a progress bar."""
    ds = Dataset.open(root)
    if ds.kind != "push":
        raise DatasetError(f"{root} is a {ds.kind!r} dataset; only push episodes are exported")
    paths = ds.item_paths()
    if not paths:
        raise DatasetError(f"{root} has no episodes to export")
    for p in tqdm(paths, desc="export", unit="ep", disable=not progress):
        arrays, meta = ds.read_item(p)
        yield p, arrays, meta


def lerobot_columns(arrays: dict[str, np.ndarray], meta: dict) -> dict[str, np.ndarray]:
    """One episode's LeRobot features, one row per frame (images still HxWx3 RGB arrays).

    ``action`` row ``k`` is what was sent after frame ``k``: the twist that reached frame
    ``k + 1`` and the residual rate decided at frame ``k``; the last frame has no command after
    it, its action is zero. ``next.reward`` / ``next.done`` row ``k`` are what that action
    led to: frame ``k + 1``'s ``reward`` and ``terminated | truncated`` (the last frame: 0 and
    done)."""
    n = len(arrays["timestamp"])
    action = np.zeros((n, 7))
    action[:-1, :6] = arrays["twist"][1:]
    action[:, 6] = arrays["action_residual_rate"]
    reward, done = np.zeros(n, np.float32), np.ones(n, bool)
    reward[:-1] = arrays["reward"][1:]
    done[:-1] = (arrays["terminated"] | arrays["truncated"])[1:]
    lag = np.asarray(meta.get("tactile_lag") or np.zeros(n), np.int64)
    return {
        "observation.images.tactile": np.ascontiguousarray(arrays["tactile"][..., ::-1]),
        "observation.state": np.hstack([arrays["ee_pose"], arrays["planned_pose"]]).astype(
            np.float32
        ),
        "action": action.astype(np.float32),
        "next.reward": reward,
        "next.done": done,
        "ground_truth.stem_location_mm": arrays["stem_location_mm"],
        "ground_truth.in_contact": arrays["in_contact"],
        "ground_truth.zone": arrays["zone"],
        "ground_truth.contact_force": arrays["contact_force"],
        "ground_truth.neighbour_force": arrays["neighbour_force"],
        "ground_truth.neighbour_location_mm": arrays["neighbour_location_mm"],
        "ground_truth.tactile_lag": lag,
        "timestamp": arrays["timestamp"].astype(np.float32),
    }


def reset_options(meta: dict) -> dict[str, Any]:
    """The ``reset(options=...)`` of ``strawpush/StemPush-v0`` that sets up an episode as it was
    generated: every TaskOptions field (the seed and contact offset included, so nothing is
    drawn), and its delay and camera when it had them."""
    opts = dataclasses.asdict(TaskOptions.from_record(meta["options"]))
    for key in ("delay", "camera"):
        if key in meta:
            opts[key] = meta[key]
    return opts


def env_episode(arrays: dict[str, np.ndarray], meta: dict, env: Any) -> dict[str, Any]:
    """An episode as ``strawpush/StemPush-v0`` gives it (:mod:`strawpush.task.env`): observations
    ``{"tactile", "ee_pose"}`` of frames ``0..T``; per step ``k < T`` the action (the residual
    rate decided at frame ``k``, shape (1,)) and frame ``k + 1``'s reward, ``terminated`` and
    ``truncated`` (stored as the env defines them). ``T`` is the first frame by which the env's
    episode has ended. ``env``: the ``gym.make`` of the env, whose ``max_rate`` applies."""
    if meta.get("source", "sim") != "sim" or (meta.get("delay") or {}).get("compute_from_timing"):
        raise DatasetError(
            f"episode {meta.get('index')} was not simulated by a loop the env can step (source "
            f"{meta.get('source')!r}, delay {meta.get('delay')}): no Minari export"
        )
    steps = int(np.argmax(arrays["terminated"][1:] | arrays["truncated"][1:])) + 1
    rates = arrays["action_residual_rate"][:steps]
    if np.any(np.abs(rates) > env.unwrapped.max_rate):
        raise DatasetError(f"episode {meta['index']}: a residual rate exceeds the env's max_rate")
    after = slice(1, steps + 1)
    return {
        "observations": {
            "tactile": arrays["tactile"][: steps + 1],
            "ee_pose": arrays["ee_pose"][: steps + 1].astype(np.float64),
        },
        "actions": rates[:, None],
        "rewards": arrays["reward"][after],
        "terminations": arrays["terminated"][after],
        "truncations": arrays["truncated"][after],
        "options": reset_options(meta),
    }


# --- output -----------------------------------------------------------------------------------
def export_dataset(
    root: Path | str, out: Path | str, fmt: str, progress: bool = True, **kwargs: Any
) -> dict[str, Any]:
    """Export the push dataset ``root`` as ``fmt`` (:data:`FORMATS`) to the folder ``out``:
    written to ``out.tmp`` (a leftover one from an interrupted export is removed) and renamed to
    ``out`` when complete. ConfigError naming ``out`` when it exists and is not an empty folder,
    or lies inside the dataset. Returns the export's summary."""
    if fmt not in FORMATS:
        raise ConfigError(f"format must be one of {FORMATS}, got {fmt!r}", param="format")
    out = Path(out)
    refuse_inside(out, root, param="out")
    refuse_foreign(out, "out")
    if out.exists() and not (out.is_dir() and not any(out.iterdir())):
        raise ConfigError(
            f"out {out} already exists and is not an empty folder; export to a new path (nothing "
            "was written)",
            param="out",
        )
    tmp = out.with_name(out.name + ".tmp")
    if tmp.is_dir() and not tmp.is_symlink():
        shutil.rmtree(tmp)
    elif tmp.exists() or tmp.is_symlink():
        tmp.unlink()
    tmp.mkdir(parents=True)
    try:
        write = export_lerobot if fmt == "lerobot" else export_minari
        summary = write(root, tmp, progress=progress, **kwargs)
        if out.exists():
            out.rmdir()
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return {**summary, "format": fmt, "out": str(out)}


def _spec_env(options: dict[str, Any]) -> Any:
    """``strawpush/StemPush-v0`` on an episode's finger, delay and camera: the env the Minari
    dataset names (its spec, which ``recover_environment`` makes again)."""
    import gymnasium as gym  # heavy: the env's spaces and spec, only for this export

    import strawpush.task.env  # noqa: F401  (heavy: gymnasium) the env the spec names

    keys = ("membrane_model", "tactile_style", "tactile_renderer", "delay", "camera")
    return gym.make(ENV_ID, options={k: v for k, v in options.items() if k in keys})


def export_minari(
    root: Path | str, out: Path, progress: bool = True, dataset_id: str = MINARI_ID
) -> dict[str, Any]:
    """Write the Minari dataset ``dataset_id`` of ``root``'s episodes under the folder ``out``
    (a Minari datasets root: load it with ``MINARI_DATASETS_PATH=out`` and
    ``minari.load_dataset(dataset_id)``). The images are stored raw (no JPEG): lossless."""
    minari = _extra("minari")
    config = Dataset.open(root).info["config"]
    if "generator" not in config or config.get("noise_std"):  # recorded; or noise the env lacks
        raise DatasetError(
            f"{root} was not made by `strawpush generate push` without --noise: its episodes are "
            "not strawpush/StemPush-v0's (export it with --format lerobot)"
        )
    env, dataset, episodes, steps = None, None, 0, 0
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(out)  # where Minari creates the dataset
    try:
        with warnings.catch_warnings():
            # Minari warns of the metadata strawpush has no value for (author e-mail, link)
            warnings.filterwarnings("ignore", category=UserWarning, module="minari")
            for _, arrays, meta in _episodes(root, progress):
                if env is None:  # one dataset, one finger, delay and camera
                    env = _spec_env(reset_options(meta))
                ep = env_episode(arrays, meta, env)
                options = {"strawpush_json": json.dumps(ep.pop("options"), sort_keys=True)}
                buffer = [minari.data_collector.EpisodeBuffer(id=episodes, options=options, **ep)]
                if dataset is None:  # one episode at a time: never the whole dataset in memory
                    dataset = minari.create_dataset_from_buffers(
                        dataset_id,
                        buffer,
                        env=env,
                        algorithm_name="strawpush generate push (random residual, open loop)",
                        author="strawpush developers",
                        description=f"strawpush push episodes exported from {Path(root).name}",
                        jpeg_encoding=False,
                    )
                else:
                    dataset.update_dataset_from_buffer(buffer)
                episodes, steps = episodes + 1, steps + len(ep["rewards"])
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old
    return {"episodes": episodes, "steps": steps, "dataset_id": dataset_id}


def export_lerobot(root: Path | str, out: Path, progress: bool = True) -> dict[str, Any]:
    """Write ``root``'s episodes to the folder ``out`` in the LeRobotDataset v3.0 layout
    (:mod:`strawpush.data.lerobot`; the features in docs/dataset.md), one task per reference
    kind."""
    pa, pq = _extra("pyarrow"), _extra("pyarrow.parquet")
    writer = LeRobotWriter(out, Dataset.open(root).info["fps"], pa, pq)
    for path, arrays, meta in _episodes(root, progress):
        task = f"push the hanging strawberry stem ({meta.get('trajectory')} reference)"
        writer.add(lerobot_columns(arrays, meta), task, path.name)
    writer.close()
    return {"episodes": len(writer.episodes), "frames": writer.frames, "tasks": len(writer.tasks)}
