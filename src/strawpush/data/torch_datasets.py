"""PyTorch datasets over strawpush dataset folders: CLM (contact location) and TFM (tactile
forward model) training samples.

Plain map-style datasets (``__len__`` / ``__getitem__``) that
:class:`torch.utils.data.DataLoader` takes with any ``num_workers``; torch is imported only when
a sample is made. The constructor reads each item of a folder once, without its images, checked
as every read is (:func:`~strawpush.data.splits.load_items`), to split it (by item file, never
by frame: :mod:`strawpush.data.splits`) and index it. Samples are then read as slices from HDF5
files kept open in a small per-process LRU cache (:class:`~strawpush.data.h5files.H5Files`), or,
with ``preload``, from the split's items read once (checked, images too) and held in memory.
:func:`split_items` and :func:`normalization` (:mod:`strawpush.data.stats`) are importable from
here too.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from strawpush.core.config import check_int
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data.alignment import image_frames
from strawpush.data.h5files import H5Files, OpenItem
from strawpush.data.item_checks import ItemCheck, load_item
from strawpush.data.splits import (
    SPLITS,
    load_items,
    same_content,
    sample_split,
    split_items,
    split_of,
)
from strawpush.data.stats import normalization
from strawpush.data.store import Dataset, as_dataset
from strawpush.scene.finger import FingerGeometry

__all__ = ["SPLITS", "CLMDataset", "TFMDataset", "normalization", "split_items"]


class _Items:
    """What both datasets share: their item files (``files``, of ``kinds``), read from the
    open-file cache or, with ``preload``, held in memory (every file read whole and checked,
    images too)."""

    def __init__(self, root: Any, cache_files: int):
        if isinstance(root, (Dataset, str, os.PathLike)):
            root = [root]
        self.datasets = [as_dataset(r) for r in root]
        if not self.datasets:
            raise ConfigError("no dataset folder given", param="root")
        self._cache = H5Files(cache_files)
        self._held: dict[Path, OpenItem] = {}
        self.files: list[Path] = []
        self.kinds: list[str] = []

    def _folders(
        self, split: str, fractions: Sequence[float], seed: int, kind: str | None, who: str
    ) -> Iterator[tuple[Dataset, dict[Path, ItemCheck], dict[Path, Path], list[Path]]]:
        """Per dataset folder (of ``kind``, None: any; else a DatasetError saying that ``who``
        needs one): the folder, its items read without images and checked
        (:func:`~strawpush.data.splits.load_items`), each mapped to the first file of its
        content (:func:`same_content`) and the files of ``split`` (:func:`split_of`)."""
        for ds in self.datasets:
            if kind is not None and ds.kind != kind:
                raise DatasetError(
                    f"{ds.root} is a {ds.kind!r} dataset; {who} needs a {kind!r} dataset"
                )
            items = load_items(ds)
            first = same_content(items)
            yield ds, items, first, split_of(first, split, fractions, seed)

    def _preload(self, preload: bool) -> None:
        if preload:
            kinds = zip(self.files, self.kinds, strict=True)
            self._held = {p: OpenItem(p, load_item(p, k).arrays) for p, k in kinds}

    def _item(self, path: Path) -> OpenItem:
        return self._held.get(path) or self._cache.get(path)

    def _index(self, i: int, what: str) -> int:
        if not -len(self) <= i < len(self):
            raise IndexError(f"{what} {i} out of range ({len(self)} {what}s)")
        return int(i) % len(self)

    def __len__(self) -> int:
        raise NotImplementedError

    def close(self) -> None:
        self._cache.close()


def _cat(parts: list[np.ndarray], dtype: Any) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0, dtype)


class CLMDataset(_Items):
    """Contact-location samples: (tactile - reference) image and the stem/rod location.

    ``root`` is a dataset folder (or :class:`Dataset`), or a list of them. ``source`` selects
    what each folder may be: ``"clm"`` (calibration samples: ``tactile`` and ``reference``
    per sample), ``"push"`` (every in-contact frame of every episode; the reference is the
    episode's first frame, which must be untouched - an episode with ``in_contact[0]`` True is
    skipped with a warning and listed in ``skipped_contact_at_start``), or ``"auto"``
    (either, by the folder's kind). A folder of the wrong kind is a DatasetError.

    Sample ``i`` is a dict of tensors:

    * ``image``: float32 (3, 64, 64), ``(tactile - reference) / 255`` in **[-1, 1]**, channels
      in the stored order (BGR), CHW;
    * ``label``: float32 scalar, the location scaled to [0, 1] over the membrane,
      ``(location_mm - x_base_mm) / (x_tip_mm - x_base_mm)`` with
      ``FingerGeometry().x_base`` / ``x_tip`` (12 and 62 mm by default); not clipped;
    * ``location_mm``: float32 scalar, the raw location [mm from the lens].

    * ``source``: int64 scalar, 0 for a calibration sample, 1 for a push frame.

    ``split`` is ``"train"``, ``"val"``, ``"test"`` or ``"all"``: push folders are split by
    episode (:func:`split_items` with ``fractions`` and ``seed``); calibration samples, which are
    independent, are split per sample by a hash of (seed, shard file, sample index).
    ``push_stride`` keeps every ``push_stride``-th in-contact frame of an episode, ``clm_repeat``
    repeats each shard's samples (in a row); ``preload`` holds the split's items in memory.
    """

    def __init__(
        self,
        root: Any,
        split: str = "train",
        seed: int = 0,
        source: str = "auto",
        fractions: Sequence[float] = (0.8, 0.1, 0.1),
        geometry: Any = None,
        cache_files: int = 8,
        align: bool = True,
        push_stride: int = 1,
        clm_repeat: int = 1,
        preload: bool = False,
    ):
        #: label a push frame's image with the moment it shows (False: the frame's own labels,
        #: 2-3 frames later under the lab loop's sensing delay; docs/dataset.md)
        self.align = bool(align)
        if source not in ("auto", "clm", "push"):
            raise ConfigError(
                f"source must be 'auto', 'clm' or 'push', got {source!r}", param="source"
            )
        super().__init__(root, cache_files)
        geom = geometry if geometry is not None else FingerGeometry()
        self.x_base_mm = float(geom.x_base) * 1000.0
        self.x_tip_mm = float(geom.x_tip) * 1000.0
        self.split = split
        self.skipped_contact_at_start: list[Path] = []
        file_idx: list[np.ndarray] = []
        frames: list[np.ndarray] = []
        locs: list[np.ndarray] = []
        need = None if source == "auto" else source
        who = f"CLMDataset(source={source!r})"
        for ds, items, first, chosen in self._folders(split, fractions, seed, need, who):
            # push frames are split by episode (frames of one push are correlated); calibration
            # samples are independent, so they are split per sample (shards are only storage)
            # (a shard repeating another's content is split as that one: no sample in two splits)
            for path in sorted(first) if ds.kind == "clm" else chosen:
                fr, loc = self._index_item(path, items[path], ds.kind)
                if fr is None:
                    continue
                if ds.kind == "clm" and split != "all":
                    sel = sample_split(first[path], fr, split, fractions, seed)
                    fr, loc = fr[sel], loc[sel]
                if ds.kind == "push":
                    fr, loc = fr[::push_stride], loc[::push_stride]
                else:
                    fr, loc = np.tile(fr, clm_repeat), np.tile(loc, clm_repeat)
                file_idx.append(np.full(len(fr), len(self.files), dtype=np.int64))
                frames.append(fr)
                locs.append(loc)
                self.files.append(path)
                self.kinds.append(ds.kind)
        if self.skipped_contact_at_start:
            warnings.warn(
                f"CLMDataset: skipped {len(self.skipped_contact_at_start)} push episode(s) "
                "already in contact at frame 0 (no untouched reference frame), e.g. "
                f"{self.skipped_contact_at_start[0]}",
                stacklevel=2,
            )
        self._file, self._frame = _cat(file_idx, np.int64), _cat(frames, np.int64)
        self.location_mm = _cat(locs, np.float32)
        self._preload(preload)

    def _index_item(
        self, path: Path, item: ItemCheck, kind: str
    ) -> tuple[np.ndarray | None, np.ndarray]:
        """The samples of one item file (frame indices and locations; None: none), from its
        arrays read and checked (:func:`~strawpush.data.splits.load_items`)."""
        n = item.frames
        if kind == "clm":  # every sample has a finite location (checked)
            return np.arange(n, dtype=np.int64), item.arrays["location_mm"].astype(np.float32)
        contact = item.arrays["in_contact"].astype(bool)
        loc = item.arrays["stem_location_mm"].astype(np.float32)
        # each image's label is that of the moment it shows (a sensing delay's lag)
        if self.align:
            src = image_frames(item.meta, n)
            contact, loc = contact[src], loc[src]
        if n == 0:
            return None, loc
        if contact[0]:
            self.skipped_contact_at_start.append(path)
            return None, loc
        keep = np.flatnonzero(contact)  # finite exactly in contact (checked)
        return keep.astype(np.int64), loc[keep]

    def __len__(self) -> int:
        return len(self._frame)

    def __getitem__(self, i: int) -> dict[str, Any]:
        import torch  # only when a sample is made: importing the datasets must not load torch

        i = self._index(i, "sample")
        k = int(self._file[i])
        path, frame = self.files[k], int(self._frame[i])
        it = self._item(path)
        tac = it.rows("tactile", frame).astype(np.float32)
        ref_key, ref_frame = ("reference", frame) if self.kinds[k] == "clm" else ("tactile", 0)
        ref = it.rows(ref_key, ref_frame).astype(np.float32)
        diff = np.ascontiguousarray(((tac - ref) / 255.0).transpose(2, 0, 1))
        loc = float(self.location_mm[i])
        label = (loc - self.x_base_mm) / (self.x_tip_mm - self.x_base_mm)
        return {
            "image": torch.from_numpy(diff),
            "label": torch.tensor(label, dtype=torch.float32),
            "location_mm": torch.tensor(loc, dtype=torch.float32),
            "source": torch.tensor(int(self.kinds[k] == "push")),
        }


class TFMDataset(_Items):
    """Windows of ``T = context + horizon`` consecutive frames of one push episode.

    Windows start at frames ``0, stride, 2 * stride, ...`` while they fit, so an episode of
    ``n >= T`` frames gives ``(n - T) // stride + 1`` windows; shorter episodes are skipped
    (listed in ``skipped_short``, with a warning). ``root``: a push dataset folder or
    :class:`Dataset` or a list of them (another kind is a DatasetError); ``split``: ``"train"``,
    ``"val"``, ``"test"`` (:func:`split_items` with ``fractions`` and ``seed``) or ``"all"``.

    Sample ``i`` (window of frames ``s .. s + T - 1`` of one episode) is a dict of tensors:

    * ``images``: float32 (T, 3, 64, 64), ``tactile / 255`` in [0, 1], BGR, CHW;
    * ``poses``: float32 (T, 6): ``ee_pose`` (measured) for the first ``context`` frames, then
      ``planned_pose`` for the ``horizon`` frames: ``poses[:context] = ee_pose[s : s+context]``,
      ``poses[context:] = planned_pose[s+context : s+T]`` - the past as it happened and the
      future as planned (the TFM's action input);
    * ``planned_pose``: float32 (T, 6), ``planned_pose[s : s+T]`` for all T frames;
    * ``stem_location_mm``: float32 (T,), NaN (no contact) replaced by 0, with
      ``stem_mask``: bool (T,), True where the location is valid;
    * ``in_contact``: bool (T,); ``timestamp``: float64 (T,) [s since the episode start];
    * ``reference``: float32 (3, 64, 64), the episode's untouched first frame / 255 (the CLM's
      reference);
    * ``episode``: int64, index into ``self.files``; ``start``: int64, ``s``.

    With ``normalize_poses=True``, ``poses`` and ``planned_pose`` are standardised with the
    ``ee_pose`` mean/std of :func:`normalization` (one set for both, so a planned and a
    measured pose stay comparable). ``preload`` holds the split's episodes in memory.
    """

    def __init__(
        self,
        root: Any,
        split: str = "train",
        context: int = 5,
        horizon: int = 10,
        stride: int = 1,
        seed: int = 0,
        fractions: Sequence[float] = (0.8, 0.1, 0.1),
        normalize_poses: bool = False,
        cache_files: int = 8,
        preload: bool = False,
    ):
        self.context, self.horizon, self.stride = (
            check_int(name, v, 1, 2**31 - 1)
            for name, v in (("context", context), ("horizon", horizon), ("stride", stride))
        )
        self.T = self.context + self.horizon
        super().__init__(root, cache_files)
        self.split = split
        self.skipped_short: list[Path] = []
        self.pose_mean: np.ndarray | None = None
        self.pose_std: np.ndarray | None = None
        #: per episode file, the frame each image shows (labels are read there)
        self.image_frames: dict[Path, np.ndarray] = {}
        eps: list[np.ndarray] = []
        starts: list[np.ndarray] = []
        for _, items, _, chosen in self._folders(split, fractions, seed, "push", "TFMDataset"):
            for path in chosen:
                n = items[path].frames
                self.image_frames[path] = image_frames(items[path].meta, n)
                if n < self.T:
                    self.skipped_short.append(path)
                    continue
                s = np.arange(0, n - self.T + 1, self.stride, dtype=np.int64)
                eps.append(np.full(len(s), len(self.files), dtype=np.int64))
                starts.append(s)
                self.files.append(path)
        if not self.files and self.skipped_short:
            raise DatasetError(
                f"TFMDataset: all {len(self.skipped_short)} episode(s) of split {split!r} are "
                f"shorter than a window of {self.T} frames; use a smaller context/horizon"
            )
        if self.skipped_short:
            warnings.warn(
                f"TFMDataset: skipped {len(self.skipped_short)} episode(s) shorter than a "
                f"window of {self.T} frames (context {self.context} + horizon {self.horizon})",
                stacklevel=2,
            )
        self._ep, self._start = _cat(eps, np.int64), _cat(starts, np.int64)
        self.kinds = ["push"] * len(self.files)
        self._preload(preload)
        if normalize_poses:
            if len(self.datasets) > 1:
                raise ConfigError(
                    "normalize_poses needs a single dataset folder", param="normalize_poses"
                )
            norm = normalization(self.datasets[0])
            self.pose_mean = norm["pose_mean"].astype(np.float32)
            self.pose_std = norm["pose_std"].astype(np.float32)

    def __len__(self) -> int:
        return len(self._start)

    def window(self, i: int) -> tuple[Path, int]:
        """(episode file, first frame) of window ``i``."""
        return self.files[int(self._ep[i])], int(self._start[i])

    def __getitem__(self, i: int) -> dict[str, Any]:
        import torch  # only when a sample is made: importing the datasets must not load torch

        i = self._index(i, "window")
        path, s = self.window(i)
        sl = slice(s, s + self.T)
        it = self._item(path)
        img = it.rows("tactile", sl)
        images = np.ascontiguousarray(img.transpose(0, 3, 1, 2), dtype=np.float32) / 255.0
        ee = it.small("ee_pose")[sl].astype(np.float32)
        planned = it.small("planned_pose")[sl].astype(np.float32)
        poses = np.concatenate([ee[: self.context], planned[self.context :]], axis=0)
        if self.pose_mean is not None and self.pose_std is not None:
            poses = (poses - self.pose_mean) / self.pose_std
            planned = (planned - self.pose_mean) / self.pose_std
        at = self.image_frames[path][sl]  # the labels of the moments the images show
        loc = it.small("stem_location_mm")[at].astype(np.float32)
        mask = np.isfinite(loc)
        return {
            "images": torch.from_numpy(images),
            "poses": torch.from_numpy(np.ascontiguousarray(poses)),
            "planned_pose": torch.from_numpy(np.ascontiguousarray(planned)),
            "stem_location_mm": torch.from_numpy(np.where(mask, loc, np.float32(0.0))),
            "stem_mask": torch.from_numpy(mask),
            "in_contact": torch.from_numpy(it.small("in_contact")[at].astype(bool)),
            "timestamp": torch.from_numpy(it.small("timestamp")[sl].astype(np.float64)),
            "reference": torch.from_numpy(
                np.ascontiguousarray(it.rows("tactile", 0).transpose(2, 0, 1)).astype(np.float32)
                / 255.0
            ),
            "episode": torch.tensor(int(self._ep[i]), dtype=torch.int64),
            "start": torch.tensor(s, dtype=torch.int64),
        }
