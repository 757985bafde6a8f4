"""The CLM's training data: :class:`CLMDataset` splits read once into memory."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import h5py
import numpy as np
import torch

from strawpush.core.errors import DatasetError
from strawpush.data.schema import IMAGE_SHAPE
from strawpush.data.torch_datasets import CLMDataset

__all__ = ["InMemoryCLM", "clm_dataset"]


def clm_dataset(data: list[Path], cfg: dict, split: str) -> CLMDataset:
    """The CLM samples of ``split`` (calibration samples and in-contact push frames) with the
    split seed and fractions of ``cfg``."""
    return CLMDataset(
        [Path(d) for d in data],
        split=split,
        source="auto",
        seed=int(cfg["split_seed"]),
        fractions=tuple(cfg["fractions"]),
        align=cfg.get("push_labels", "image") == "image",
    )


class InMemoryCLM:
    """The samples of a :class:`CLMDataset` read once into memory (uint8 images, one reference
    per sample index), optionally every ``push_stride``-th push frame and calibration samples
    repeated ``clm_repeat`` times. Items are like CLMDataset's, plus ``source`` (0 calibration,
    1 push)."""

    def __init__(self, ds: Any, push_stride: int = 1, clm_repeat: int = 1):
        files, fidx, frames = ds.files, ds._file, ds._frame
        kinds = ds._kinds
        tac: list[np.ndarray] = []
        ref_idx: list[np.ndarray] = []
        refs: list[np.ndarray] = []
        locs: list[np.ndarray] = []
        src: list[np.ndarray] = []
        for k, path in enumerate(files):
            sel = np.flatnonzero(fidx == k)
            if len(sel) == 0:
                continue
            fr = frames[sel]
            loc = ds.location_mm[sel]
            if kinds[k] == "push" and push_stride > 1:
                fr, loc = fr[::push_stride], loc[::push_stride]
            try:
                with h5py.File(path, "r") as f:
                    t = f["tactile"][()][fr]
                    if kinds[k] == "clm":
                        r = f["reference"][()][fr]
                    else:
                        r = f["tactile"][0][None]
            except (OSError, KeyError, ValueError) as e:
                raise DatasetError(f"{path}: cannot be read ({e})") from e
            rep = clm_repeat if kinds[k] == "clm" else 1
            base = sum(len(x) for x in refs)
            ri = np.arange(len(fr)) + base if kinds[k] == "clm" else np.full(len(fr), base)
            for _ in range(rep):
                tac.append(t)
                ref_idx.append(ri)
                locs.append(loc)
                src.append(np.full(len(fr), 0 if kinds[k] == "clm" else 1, np.int64))
            refs.append(r)
        h, w, c = IMAGE_SHAPE
        self.tactile = np.concatenate(tac) if tac else np.zeros((0, h, w, c), np.uint8)
        self.refs = np.concatenate(refs) if refs else np.zeros((0, h, w, c), np.uint8)
        self.ref_idx = np.concatenate(ref_idx) if ref_idx else np.zeros(0, np.int64)
        self.location_mm = np.concatenate(locs) if locs else np.zeros(0, np.float32)
        self.source = np.concatenate(src) if src else np.zeros(0, np.int64)
        self.x_base_mm, self.x_tip_mm = float(ds.x_base_mm), float(ds.x_tip_mm)

    def __len__(self) -> int:
        return len(self.tactile)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        t = self.tactile[i].astype(np.float32)
        r = self.refs[self.ref_idx[i]].astype(np.float32)
        diff = np.ascontiguousarray(((t - r) / 255.0).transpose(2, 0, 1))
        loc = float(self.location_mm[i])
        lab = (loc - self.x_base_mm) / (self.x_tip_mm - self.x_base_mm)
        return {
            "image": torch.from_numpy(diff),
            "label": torch.tensor(lab, dtype=torch.float32),
            "location_mm": torch.tensor(loc, dtype=torch.float32),
            "source": torch.tensor(int(self.source[i])),
        }
