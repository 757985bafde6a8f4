"""The LeRobotDataset v3.0 layout, written with pyarrow (for :mod:`strawpush.data.export`).

:class:`LeRobotWriter` writes ``meta/info.json``, ``meta/stats.json``, ``meta/tasks.parquet``,
``meta/episodes/chunk-000/file-000.parquet`` and ``data/chunk-XXX/file-XXX.parquet`` (one row
per frame) from one episode's columns at a time, each episode's rows written as it comes (the
writer holds none of them after :meth:`LeRobotWriter.add`); the tactile image is a lossless PNG
inside the parquet, LeRobot's ``image`` feature. The statistics are those of every frame: an
image's from per-channel counts of its 256 grey levels kept as the episodes come, the other
features' read back from the data files one feature at a time on
:meth:`LeRobotWriter.close`. The features are :data:`LEROBOT_FEATURES` plus the index
columns every LeRobot dataset has (units: docs/dataset.md, "Exporting"). pyarrow is handed in by
the caller (the optional ``[export]`` extra).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np

__all__ = ["LEROBOT_FEATURES", "LeRobotWriter", "feature_stats", "hf_feature", "image_stats"]

_POSE = ["x", "y", "z", "roll", "pitch", "yaw"]
_TWIST = ["vx", "vy", "vz", "wx", "wy", "wz"]
#: The exported features (dtype, per-frame shape, names); shape [1] is a scalar column.
LEROBOT_FEATURES: dict[str, dict[str, Any]] = {
    "observation.images.tactile": {
        "dtype": "image",
        "shape": [64, 64, 3],
        "names": ["height", "width", "channels"],
    },
    "observation.state": {
        "dtype": "float32",
        "shape": [12],
        "names": [f"measured.{n}" for n in _POSE] + [f"commanded.{n}" for n in _POSE],
    },
    "action": {"dtype": "float32", "shape": [7], "names": [*_TWIST, "residual_rate"]},
    "next.reward": {"dtype": "float32", "shape": [1], "names": None},
    "next.done": {"dtype": "bool", "shape": [1], "names": None},
    "ground_truth.stem_location_mm": {"dtype": "float32", "shape": [1], "names": None},
    "ground_truth.in_contact": {"dtype": "bool", "shape": [1], "names": None},
    "ground_truth.zone": {"dtype": "int8", "shape": [1], "names": None},
    "ground_truth.contact_force": {"dtype": "float32", "shape": [1], "names": None},
    "ground_truth.neighbour_force": {"dtype": "float32", "shape": [1], "names": None},
    "ground_truth.neighbour_location_mm": {"dtype": "float32", "shape": [1], "names": None},
    "ground_truth.tactile_lag": {"dtype": "int64", "shape": [1], "names": None},
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
}
#: The columns every LeRobot dataset has besides its features (int64 scalars).
INDEX_COLUMNS = ("frame_index", "episode_index", "index", "task_index")
DATA_FILE_MB = 100  # LeRobot's default data file size: a new file starts past it
CHUNK_FILES = 1000  # LeRobot's files per chunk folder
_QUANTILES = (1, 10, 50, 90, 99)


def hf_feature(ft: dict[str, Any]) -> dict[str, Any]:
    """The Hugging Face ``datasets`` feature of a LeRobot one (the parquet's schema metadata)."""
    if ft["dtype"] == "image":
        return {"_type": "Image"}
    value = {"dtype": ft["dtype"], "_type": "Value"}
    if ft["shape"] == [1]:
        return value
    return {"feature": value, "length": ft["shape"][0], "_type": "List"}


def feature_stats(rows: np.ndarray) -> dict[str, Any]:
    """LeRobot's statistics of a (non-image) feature's rows: min, max, mean, std, count and the
    quantiles q01..q99; NaN ignored (the stem location without contact). An image's are
    :func:`image_stats`."""
    a = rows.reshape(len(rows), -1)
    f = a.astype(np.float64)
    lo, hi = (a.min(0), a.max(0)) if a.dtype.kind in "biu" else (np.nanmin(f, 0), np.nanmax(f, 0))
    out = {"min": lo, "max": hi, "mean": np.nanmean(f, 0), "std": np.nanstd(f, 0)}
    out.update({f"q{q:02d}": np.nanquantile(f, q / 100, axis=0) for q in _QUANTILES})
    return {**{k: v.tolist() for k, v in out.items()}, "count": [len(rows)]}


def image_stats(counts: np.ndarray, frames: int) -> dict[str, Any]:
    """LeRobot's statistics of ``frames`` images from ``counts`` (3, 256): how many of their
    pixels hold each grey level in each channel. Min, max, mean and std per channel in [0, 1],
    shaped (3, 1, 1), and the count; the mean and std summed over the 256 levels instead of
    every pixel."""
    counts = np.asarray(counts, np.int64)
    level, n = np.arange(256) / 255.0, counts.sum(1)
    mean = (counts @ np.arange(256)) / (255.0 * n)
    std = np.sqrt((counts * (level - mean[:, None]) ** 2).sum(1) / n)
    held = [np.flatnonzero(c) for c in counts]
    lo, hi = np.array([level[h[0]] for h in held]), np.array([level[h[-1]] for h in held])
    per = {"min": lo, "max": hi, "mean": mean, "std": std}
    return {**{k: v.reshape(3, 1, 1).tolist() for k, v in per.items()}, "count": [int(frames)]}


class LeRobotWriter:
    """Writes a LeRobot v3.0 dataset to the folder ``out``, one episode at a time
    (:meth:`add`), its metadata on :meth:`close`. ``pa``, ``pq``: ``pyarrow`` and
    ``pyarrow.parquet``."""

    def __init__(self, out: Path, fps: float, pa: Any, pq: Any):
        self.out, self.pa, self.pq = Path(out), pa, pq
        self.fps = int(fps) if float(fps).is_integer() else float(fps)  # LeRobot writes an int
        scalar = {"dtype": "int64", "shape": [1], "names": None}
        self.features = {**LEROBOT_FEATURES, **{n: dict(scalar) for n in INDEX_COLUMNS}}
        self.tasks: list[str] = []
        self.episodes: list[dict[str, Any]] = []
        #: per image feature, how many pixels of each channel hold each grey level (3, 256)
        self.levels = {
            n: np.zeros((3, 256), np.int64)
            for n, ft in self.features.items()
            if ft["dtype"] == "image"
        }
        self.frames = 0
        #: the episode rows held in memory: those of the episode being added, none between adds
        self.buffered_rows = 0
        self.data_files: list[Path] = []
        self._writer: Any = None
        self._file_index, self._file_bytes = 0, 0

    def add(self, cols: dict[str, np.ndarray], task: str, source: str) -> None:
        """Append one episode: ``cols`` holds every feature of :data:`LEROBOT_FEATURES`, one row
        per frame (images HxWx3 RGB uint8); ``task`` its text, ``source`` its item file."""
        if task not in self.tasks:
            self.tasks.append(task)
        n, ep = len(cols["timestamp"]), len(self.episodes)
        cols = {**cols, "frame_index": np.arange(n), "episode_index": np.full(n, ep)}
        cols["index"] = self.frames + np.arange(n)
        cols["task_index"] = np.full(n, self.tasks.index(task))
        self.buffered_rows = n
        table = self._table(cols)
        if self._writer is not None and self._file_bytes > DATA_FILE_MB * 2**20:
            self._writer.close()
            self._writer, self._file_index, self._file_bytes = None, self._file_index + 1, 0
        chunk, file = divmod(self._file_index, CHUNK_FILES)
        if self._writer is None:
            path = self.out / "data" / f"chunk-{chunk:03d}" / f"file-{file:03d}.parquet"
            path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = self.pq.ParquetWriter(path, table.schema)
            self.data_files.append(path)
        self._writer.write_table(table)  # the rows go to the file now, not at close
        self._file_bytes += table.nbytes
        self.episodes.append(
            {
                "episode_index": ep,
                "tasks": [task],
                "length": n,
                "data/chunk_index": chunk,
                "data/file_index": file,
                "dataset_from_index": self.frames,
                "dataset_to_index": self.frames + n,
                "meta/episodes/chunk_index": 0,
                "meta/episodes/file_index": 0,
                "strawpush/episode_file": source,
            }
        )
        for name, counts in self.levels.items():
            im = np.asarray(cols[name], np.uint8).reshape(-1, 3)
            for c in range(3):
                counts[c] += np.bincount(im[:, c], minlength=256)
        self.frames += n
        self.buffered_rows = 0

    def _table(self, cols: dict[str, np.ndarray]) -> Any:
        """One episode's rows as a pyarrow table of the LeRobot schema (images as PNG bytes)."""
        pa, fields = self.pa, {}
        for name, ft in self.features.items():
            a = cols[name]
            if ft["dtype"] == "image":  # cv2 encodes from BGR: the PNG holds RGB
                png = [cv2.imencode(".png", np.ascontiguousarray(im[..., ::-1]))[1] for im in a]
                fields[name] = pa.StructArray.from_arrays(
                    [
                        pa.array([p.tobytes() for p in png], pa.binary()),
                        pa.nulls(len(a), pa.string()),
                    ],
                    names=["bytes", "path"],
                )
            elif ft["shape"] == [1]:
                fields[name] = pa.array(np.asarray(a, ft["dtype"]))
            else:
                flat = pa.array(np.asarray(a, ft["dtype"]).reshape(-1))
                fields[name] = pa.FixedSizeListArray.from_arrays(flat, ft["shape"][0])
        hf = {"info": {"features": {n: hf_feature(ft) for n, ft in self.features.items()}}}
        return pa.table(fields).replace_schema_metadata({"huggingface": json.dumps(hf)})

    def _column(self, name: str) -> np.ndarray:
        """Feature ``name`` of every frame, read back from the data files: (frames,) or
        (frames, width), the values as written (the columns are written in their dtype)."""
        parts = []
        for path in self.data_files:
            col = self.pq.read_table(path, columns=[name]).column(name).combine_chunks()
            width = self.features[name]["shape"][0]
            if self.features[name]["shape"] == [1]:
                parts.append(col.to_numpy(zero_copy_only=False))
            else:
                parts.append(col.flatten().to_numpy(zero_copy_only=False).reshape(-1, width))
        return np.concatenate(parts)

    def close(self) -> None:
        """Finish the data file and write ``meta/``: episodes, tasks, stats and info."""
        pa, pq, meta = self.pa, self.pq, self.out / "meta"
        if self._writer is not None:
            self._writer.close()
        (meta / "episodes" / "chunk-000").mkdir(parents=True)
        pq.write_table(
            pa.Table.from_pylist(self.episodes), meta / "episodes/chunk-000/file-000.parquet"
        )
        # the pandas index LeRobot's reader restores: the task's text
        column = {
            "name": "task",
            "field_name": "task",
            "pandas_type": "unicode",
            "numpy_type": "object",
            "metadata": None,
        }
        index = {"index_columns": ["task"], "columns": [column]}
        tasks = pa.table({"task_index": pa.array(range(len(self.tasks)), pa.int64())})
        tasks = tasks.append_column("task", pa.array(self.tasks, pa.string()))
        pq.write_table(
            tasks.replace_schema_metadata({"pandas": json.dumps(index)}), meta / "tasks.parquet"
        )
        stats = {
            n: image_stats(self.levels[n], self.frames)
            if n in self.levels
            else feature_stats(self._column(n))
            for n in self.features
        }
        (meta / "stats.json").write_text(json.dumps(stats, indent=2))
        info = {
            "codebase_version": "v3.0",
            "robot_type": "franka_panda_tactile_finger",
            "total_episodes": len(self.episodes),
            "total_frames": self.frames,
            "total_tasks": len(self.tasks),
            "chunks_size": CHUNK_FILES,
            "data_files_size_in_mb": DATA_FILE_MB,
            "video_files_size_in_mb": 200,
            "fps": self.fps,
            "splits": {"train": f"0:{len(self.episodes)}"},
            "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
            "video_path": None,
            "features": self.features,
        }
        (meta / "info.json").write_text(json.dumps(info, indent=4))
