"""The contact localisation model (CLM): tactile image minus reference -> stem location [mm].

The authors' architecture (:class:`CLMNet`; sizes from its config): conv3 3->8, ReLU, maxpool 2,
conv3 8->16, ReLU, maxpool 2, dense 4096->512->32->1 with ReLU between. The input is
``(tactile - reference) / 255`` in [-1, 1], CHW (as
:class:`strawpush.data.torch_datasets.CLMDataset` gives it); the output is the location scaled
to [0, 1] over the membrane (MSE loss), in mm ``label * (x_tip - x_base) + x_base`` with the
:class:`~strawpush.scene.finger.FingerGeometry` ends (12 and 62 mm by default). Training and
evaluation: :class:`strawpush.models.clm_task.CLMTask`. :func:`prune_dead_units` removes the
hidden dense units that never activate on the training data: the same readings there, fewer
weights (the shipped CLM is pruned so, :func:`export_pruned`).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data.item_checks import load_item
from strawpush.data.schema import IMAGE_SHAPE
from strawpush.data.store import Dataset
from strawpush.models.checkpoints import load_model, read_checkpoint, save_slim

__all__ = [
    "CLMNet",
    "CLMmm",
    "dataset_differences",
    "export_pruned",
    "predict_mm",
    "prune_dead_units",
]


class CLMNet(nn.Module):
    """conv3 -> pool -> conv3 -> pool -> dense ... -> 1 (linear output: the [0, 1] label).

    ``x_base_mm`` / ``x_tip_mm`` (buffers, saved with the weights) map the label to mm.
    """

    x_base_mm: torch.Tensor
    x_tip_mm: torch.Tensor
    image_shape: tuple[int, int, int]

    def __init__(
        self,
        channels: tuple[int, ...] = (8, 16),
        hidden: tuple[int, ...] = (512, 32),
        image_shape: tuple[int, int, int] = IMAGE_SHAPE,
        input_scale: float = 1.0,
        x_base_mm: float = 12.0,
        x_tip_mm: float = 62.0,
    ):
        super().__init__()
        channels, hidden = tuple(channels), tuple(hidden)  # bounded by CLMConfig
        h, w, c = self.image_shape = tuple(image_shape)  # type: ignore[assignment]
        layers: list[nn.Module] = []
        cin = c
        for cout in channels:
            layers += [nn.Conv2d(cin, int(cout), 3, padding=1), nn.ReLU(), nn.MaxPool2d(2)]
            cin = int(cout)
        self.features = nn.Sequential(*layers)
        n = cin * (h // 2 ** len(channels)) * (w // 2 ** len(channels))
        dense: list[nn.Module] = [nn.Flatten()]
        for k in hidden:
            dense += [nn.Linear(n, int(k)), nn.ReLU()]
            n = int(k)
        dense.append(nn.Linear(n, 1))
        self.head = nn.Sequential(*dense)
        self.input_scale = float(input_scale)
        self.register_buffer("x_base_mm", torch.tensor(float(x_base_mm)))
        self.register_buffer("x_tip_mm", torch.tensor(float(x_tip_mm)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(N, 3, H, W) difference images in [-1, 1] -> (N,) labels."""
        return self.head(self.features(x * self.input_scale)).squeeze(-1)

    def to_mm(self, label: torch.Tensor) -> torch.Tensor:
        return label * (self.x_tip_mm - self.x_base_mm) + self.x_base_mm


class CLMmm(nn.Module):
    """A CLM returning millimetres (the graph ContactEstimator runs; ``clm.onnx``)."""

    def __init__(self, clm: CLMNet):
        super().__init__()
        self.clm = clm

    def forward(self, x: Tensor) -> Tensor:
        return self.clm.to_mm(self.clm(x))


def predict_mm(model: CLMNet, images_minus_ref: torch.Tensor) -> torch.Tensor:
    """Locations [mm] of (N, 3, H, W) (or one (3, H, W)) difference images in [-1, 1]."""
    x = images_minus_ref
    single = x.ndim == 3
    if single:
        x = x.unsqueeze(0)
    h, w, c = model.image_shape
    if x.ndim != 4 or tuple(x.shape[1:]) != (c, h, w):
        raise ConfigError(
            f"CLM input must be (N, {c}, {h}, {w}) difference images, got {tuple(x.shape)}"
        )
    p = next(model.parameters())
    with torch.no_grad():
        mm = model.to_mm(model(x.to(device=p.device, dtype=p.dtype)))
    return mm[0] if single else mm


def dataset_differences(
    data: list[Path] | tuple[Path, ...], batch: int = 512
) -> Iterator[torch.Tensor]:
    """Every frame of the datasets as difference images (N, 3, H, W) in [-1, 1], in batches:
    push episodes minus their first (untouched) frame, calibration samples minus their own
    reference. For :func:`prune_dead_units`."""
    for d in data:
        ds = Dataset.open(Path(d))
        for path in ds.item_paths():
            a = load_item(path, ds.kind).arrays  # read checked
            t = a["tactile"]
            r = a["reference"] if ds.kind == "clm" else t[:1]
            for i in range(0, len(t), batch):
                b = r[i : i + batch] if len(r) > 1 else r
                diff = (t[i : i + batch].astype(np.float32) - b.astype(np.float32)) / 255.0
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
