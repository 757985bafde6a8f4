"""The contact localisation model (CLM): tactile image minus reference -> stem location [mm].

The authors' architecture (:class:`CLMNet`; sizes from its config): conv3 3->8, ReLU, maxpool 2,
conv3 8->16, ReLU, maxpool 2, dense 4096->512->32->1 with ReLU between. The input is
``(tactile - reference) / 255`` in [-1, 1], CHW (as
:class:`strawpush.data.torch_datasets.CLMDataset` gives it); the output is the location scaled
to [0, 1] over the membrane (MSE loss), in mm ``label * (x_tip - x_base) + x_base`` with the
:class:`~strawpush.scene.finger.FingerGeometry` ends (12 and 62 mm by default). Training and
evaluation: :class:`strawpush.models.clm_task.CLMTask`; removing never-active units:
:mod:`strawpush.models.clm_prune`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data.schema import IMAGE_SHAPE
from strawpush.models.checkpoints import load_model
from strawpush.models.weights import weights_path

__all__ = ["CLMNet", "CLMPredictor", "CLMmm", "load_clm", "predict_mm"]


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


class CLMPredictor:
    """Contact location [mm] from uint8 tactile and reference images (numpy, HxWx3, BGR).

    ``run_or_ckpt``: a run folder (its ``best.pt``), a ``.pt`` file, or None for the shipped
    default weights.
    """

    def __init__(self, run_or_ckpt: Path | str | None = None, device: str = "cpu"):
        loaded = load_model("clm", run_or_ckpt, device=device)
        self.model: CLMNet = loaded.net  # type: ignore[assignment]  # the clm task builds CLMNet
        self.config = loaded.config
        #: what the weights were trained under (:mod:`strawpush.models.trained_on`) and how
        #: messages name them
        self.trained_on, self.source = loaded.trained_on, loaded.source
        self.image_shape = tuple(self.model.image_shape)

    def _check(self, name: str, a: Any) -> np.ndarray:
        a = np.asarray(a)
        if a.dtype.kind not in "uif" and a.dtype != np.bool_:
            raise ConfigError(f"CLMPredictor: {name} must be numeric, got dtype {a.dtype}")
        if a.ndim == 3:
            a = a[None]
        if a.ndim != 4 or tuple(a.shape[1:]) != self.image_shape:
            raise ConfigError(
                f"CLMPredictor: {name} must be {self.image_shape} (or N x {self.image_shape}) "
                f"images in grey levels 0..255, got shape {a.shape}"
            )
        a = a.astype(np.float32)
        if not np.all(np.isfinite(a)):
            raise ConfigError(f"CLMPredictor: {name} contains NaN or infinite pixels")
        return a

    def predict_mm(self, image: np.ndarray, reference: np.ndarray) -> float | np.ndarray:
        """Location [mm from the lens]: a float for one image, an (N,) array for N images.

        ``reference`` (the untouched image) is one image or one per image.
        """
        single = np.asarray(image).ndim == 3
        img = self._check("image", image)
        ref = self._check("reference", reference)
        if len(ref) not in (1, len(img)):
            raise ConfigError(
                f"CLMPredictor: {len(ref)} reference images for {len(img)} images (give 1 or N)"
            )
        diff = ((img - ref) / 255.0).transpose(0, 3, 1, 2)
        mm = predict_mm(self.model, torch.from_numpy(np.ascontiguousarray(diff))).cpu().numpy()
        return float(mm[0]) if single else mm.astype(np.float64)


def load_clm(spec: Any) -> tuple[Any, str]:
    """(CLM network in eval mode, where it came from) from a CLM run folder or checkpoint
    (``spec``; None: the shipped ``models/weights/clm_default.pt``), or (None, why not)."""
    path = weights_path("clm", spec)
    if not path.exists():
        return None, f"no CLM at {path}"
    try:
        return load_model("clm", path).net, str(path)
    except (ConfigError, DatasetError) as e:
        return None, f"CLM at {path} cannot be loaded ({e})"
