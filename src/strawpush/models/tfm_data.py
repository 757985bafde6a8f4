"""The TFM's training data: windows of push episodes held in memory, and pose statistics."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import torch
from torch import Tensor

from strawpush.core.errors import DatasetError
from strawpush.data.torch_datasets import TFMDataset
from strawpush.models.tfm import POSE_DIM

__all__ = ["InMemoryWindows", "pose_statistics", "tfm_dataset"]


class InMemoryWindows:
    """The windows of a :class:`TFMDataset`, with the split's images held in memory (uint8).

    Samples have the keys of TFMDataset's (raw, unnormalised poses)."""

    def __init__(self, ds: Any):
        self.context, self.horizon, self.T = ds.context, ds.horizon, ds.T
        self.files = list(ds.files)
        self._ep, self._start = ds._ep, ds._start
        self.images: list[np.ndarray] = []
        self.small: list[dict[str, np.ndarray]] = []
        for p in self.files:
            try:
                with h5py.File(p, "r") as f:
                    self.images.append(f["tactile"][:])
                    # the labels of the moments the images show (a sensing delay's lag)
                    at = getattr(ds, "image_frames", {}).get(p, slice(None))
                    self.small.append(
                        {
                            k: f[k][:] if k.endswith("pose") else f[k][:][at]
                            for k in ("ee_pose", "planned_pose", "stem_location_mm", "in_contact")
                        }
                    )
            except (OSError, KeyError) as e:
                raise DatasetError(f"{p}: cannot be read ({e})") from e

    def __len__(self) -> int:
        return len(self._start)

    def __getitem__(self, i: int) -> dict[str, Tensor]:
        if not -len(self) <= i < len(self):
            raise IndexError(f"window {i} out of range ({len(self)} windows)")
        i = int(i) % len(self)
        e, s = int(self._ep[i]), int(self._start[i])
        sl = slice(s, s + self.T)
        img = self.images[e][sl].transpose(0, 3, 1, 2).astype(np.float32) / 255.0
        sm = self.small[e]
        ee = sm["ee_pose"][sl].astype(np.float32)
        planned = sm["planned_pose"][sl].astype(np.float32)
        poses = np.concatenate([ee[: self.context], planned[self.context :]], 0)
        loc = sm["stem_location_mm"][sl].astype(np.float32)
        mask = np.isfinite(loc)
        return {
            "images": torch.from_numpy(np.ascontiguousarray(img)),
            "poses": torch.from_numpy(poses),
            "planned_pose": torch.from_numpy(planned),
            "stem_location_mm": torch.from_numpy(np.where(mask, loc, np.float32(0))),
            "stem_mask": torch.from_numpy(mask),
            "in_contact": torch.from_numpy(sm["in_contact"][sl].astype(bool)),
            # the episode's untouched first frame (the CLM's reference), for clm_loss_weight
            "reference": torch.from_numpy(
                np.ascontiguousarray(self.images[e][0].transpose(2, 0, 1)).astype(np.float32)
                / 255.0
            ),
            "episode": torch.tensor(e),
            "start": torch.tensor(s),
        }


def tfm_dataset(data: Sequence[Path], cfg: dict, split: str, stride: int) -> TFMDataset:
    """The TFM windows of ``split`` with the context, horizon and split of ``cfg``."""
    return TFMDataset(
        [Path(d) for d in data],
        split=split,
        context=cfg["context"],
        horizon=cfg["horizon"],
        stride=stride,
        seed=cfg["split_seed"],
        fractions=cfg["fractions"],
    )


def pose_statistics(paths: Sequence[Path]) -> dict[str, list[float]]:
    """``pose_mean``/``pose_std`` of ``ee_pose`` and ``delta_std`` of the per-frame change of
    ``planned_pose`` over the given episode files (a std below 1e-6, 1e-9 for the change,
    becomes 1)."""
    ee, dp = [], []
    for p in paths:
        with h5py.File(p, "r") as f:
            ee.append(f["ee_pose"][:])
            dp.append(np.diff(f["planned_pose"][:], axis=0))
    e, d = np.concatenate(ee), np.concatenate(dp)
    if not (np.isfinite(e).all() and np.isfinite(d).all()):
        raise DatasetError("ee_pose / planned_pose hold NaN or infinite values")

    def safe(s: np.ndarray, least: float) -> list[float]:
        return [float(x) if x >= least else 1.0 for x in s]

    return {
        "pose_mean": [float(x) for x in e.mean(0)],
        "pose_std": safe(e.std(0), 1e-6),
        "delta_std": safe(d.std(0), 1e-9) if len(d) else [1.0] * POSE_DIM,
    }
