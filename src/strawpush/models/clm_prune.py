"""Removing the CLM's hidden dense units that never activate on its training data: the same
readings there, fewer weights (the shipped CLM is pruned this way)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import torch
from torch import nn

from strawpush.core.errors import DatasetError
from strawpush.data.store import Dataset
from strawpush.models.checkpoints import load_model, read_checkpoint, save_slim
from strawpush.models.clm import CLMNet

__all__ = ["dataset_differences", "export_pruned", "prune_dead_units"]


def dataset_differences(
    data: list[Path] | tuple[Path, ...], batch: int = 512
) -> Iterator[torch.Tensor]:
    """Every frame of the datasets as difference images (N, 3, H, W) in [-1, 1], in batches:
    push episodes minus their first (untouched) frame, calibration samples minus their own
    reference. For :func:`prune_dead_units`."""
    for d in data:
        ds = Dataset.open(Path(d))
        for path in ds.item_paths():
            try:
                with h5py.File(path, "r") as f:
                    t = f["tactile"][()]
                    r = f["reference"][()] if ds.kind == "clm" else t[:1]
            except (OSError, KeyError) as e:
                raise DatasetError(f"{path}: cannot be read ({e})") from e
            for i in range(0, len(t), batch):
                a = t[i : i + batch].astype(np.float32)
                b = r[i : i + batch] if len(r) > 1 else r
                diff = (a - b.astype(np.float32)) / 255.0
                yield torch.from_numpy(np.ascontiguousarray(diff.transpose(0, 3, 1, 2)))


def prune_dead_units(model: CLMNet, batches: Any) -> tuple[CLMNet, dict]:
    """The CLM without the hidden dense units that never activate on ``batches`` (an iterable
    of (N, 3, H, W) difference images): a ReLU unit whose input is <= 0 on every sample
    outputs 0 there, so removing it (its row, and its column in the next layer) gives the
    same locations on those samples - checked here, the largest difference is returned.
    (pruned model, {"hidden_before", "hidden_after", "samples", "max_abs_diff_mm"})."""
    lin = [m for m in model.head if isinstance(m, nn.Linear)]
    peak = [torch.full((m.out_features,), -torch.inf) for m in lin[:-1]]
    n = 0
    kept: list[torch.Tensor] = []
    with torch.no_grad():
        for x in batches:
            z = model.features(x * model.input_scale).flatten(1)
            for j, m in enumerate(lin[:-1]):
                z = m(z)
                peak[j] = torch.maximum(peak[j], z.max(0).values)
                z = torch.relu(z)
            n += len(x)
            kept.append(x[:: max(1, len(x) // 8)])  # a sample of inputs for the check
    if n == 0:
        raise DatasetError("prune_dead_units: no samples")
    alive = [torch.nonzero(p > 0).flatten() for p in peak]
    alive = [a if len(a) else torch.tensor([0]) for a in alive]  # keep >= 1 unit per layer
    h, w, c = model.image_shape
    out = CLMNet(
        channels=tuple(m.out_channels for m in model.features if isinstance(m, nn.Conv2d)),
        hidden=tuple(len(a) for a in alive),
        image_shape=(h, w, c),
        input_scale=model.input_scale,
        x_base_mm=float(model.x_base_mm),
        x_tip_mm=float(model.x_tip_mm),
    )
    new_lin = [m for m in out.head if isinstance(m, nn.Linear)]
    with torch.no_grad():
        out.features.load_state_dict(model.features.state_dict())
        for j, (src, dst) in enumerate(zip(lin, new_lin, strict=True)):
            wgt: torch.Tensor = src.weight
            b: torch.Tensor = src.bias
            if j > 0:
                wgt = wgt[:, alive[j - 1]]
            if j < len(alive):
                wgt, b = wgt[alive[j]], b[alive[j]]
            dst.weight.copy_(wgt)
            dst.bias.copy_(b)
        xs = torch.cat(kept)
        diff = (out.to_mm(out(xs)) - model.to_mm(model(xs))).abs().max()
    out.eval()
    return out, {
        "hidden_before": [m.out_features for m in lin[:-1]],
        "hidden_after": [len(a) for a in alive],
        "samples": n,
        "max_abs_diff_mm": float(diff),
    }


def export_pruned(src: Path | str, data: list[Path], dst: Path | str, half: bool = True) -> dict:
    """Write ``src`` (CLM run folder or ``.pt``) without its dead units (:func:`prune_dead_units`
    over every frame of ``data``) as a slim checkpoint ``dst``; its config's ``hidden`` holds
    the kept sizes and ``pruned`` the figures. Returns those figures (+ ``bytes``)."""
    ck = read_checkpoint(src, "clm")
    model: CLMNet = load_model("clm", src).net  # type: ignore[assignment]  # the clm task's
    pruned, info = prune_dead_units(model, dataset_differences(list(data)))
    info["data"] = [str(d) for d in data]
    ck = {**ck, "config": {**ck["config"], "hidden": info["hidden_after"]}}
    info["bytes"] = save_slim(ck, dst, pruned.state_dict(), half, pruned=info)
    return info
