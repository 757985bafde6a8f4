"""The marker CLM: the contact location [mm] from the marker field instead of the whole image.

The second representation of touch (docs/tactile.md): :class:`~strawpush.sim.markers.MarkerTracker`
finds the dots in the reference image and follows them into the tactile image; their
displacements, splatted onto a fixed ``grid`` x ``grid`` field over the image
(:func:`flow_field`: each cell the Gaussian-weighted mean displacement of the markers near it),
are the model's input. The field does not depend on which dots were found or how many (a
camera's noise changes that from image to image, a finger unit's printing from finger to
finger), only on where the membrane moved, and it carries nothing of the lighting, the LED glow
or the camera's tone.

* :func:`marker_features` - tactile and reference images (N, 64, 64, 3) -> fields (N, 2, G, G);
* :class:`MarkerCLMNet` - a small CNN, field -> the location label in [0, 1] over the membrane
  (the image CLM's label, :mod:`strawpush.models.clm`);
* :func:`fit_marker_clm` - a compact fit (Adam on MSE, the whole set in memory), from scratch or
  from a fitted model (``init``: calibrating it on a few presses of a new finger);
* :class:`MarkerCLM` - the fitted model: ``predict_mm(images, references)``, ``save`` / ``load``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn

from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data.store import Dataset
from strawpush.models.checkpoints import save_atomic
from strawpush.scene.finger import FingerGeometry
from strawpush.sim.markers import MarkerTracker

__all__ = [
    "MarkerCLM",
    "MarkerCLMNet",
    "clm_samples",
    "fit_marker_clm",
    "flow_field",
    "marker_features",
]

#: cells per side of the flow field, and the splat's Gaussian sigma [px]
GRID = 16
SIGMA_PX = 2.0


def flow_field(
    rest: np.ndarray, disp: np.ndarray, size: int = 64, grid: int = GRID, sigma: float = SIGMA_PX
) -> np.ndarray:
    """(2, grid, grid) float32: the displacements ``disp`` (n, 2) of markers at ``rest`` (n, 2)
    [px, u right, v down] averaged onto the cells of a ``size`` px image, each marker weighted
    by a Gaussian of its distance from the cell's centre (cells without markers read ~0)."""
    c = (np.arange(grid) + 0.5) * (size / grid)
    wu = np.exp(-((rest[:, 0:1] - c[None, :]) ** 2) / (2 * sigma**2))  # (n, grid) along u
    wv = np.exp(-((rest[:, 1:2] - c[None, :]) ** 2) / (2 * sigma**2))  # (n, grid) along v
    total = wv.T @ wu  # (grid v, grid u): the weights' sum
    out = np.stack([wv.T @ (wu * disp[:, k : k + 1]) for k in (0, 1)])
    return (out / (total + 0.2)).astype(np.float32)


def marker_features(images: np.ndarray, references: np.ndarray) -> np.ndarray:
    """(N, 2, GRID, GRID) flow fields of tactile ``images`` (N, H, W, 3) uint8 against their
    ``references`` (one, or one per image): a tracker on each reference, followed into its
    image."""
    imgs, refs = np.asarray(images), np.asarray(references)
    if imgs.ndim == 3:
        imgs = imgs[None]
    if refs.ndim == 3:
        refs = refs[None]
    if len(refs) not in (1, len(imgs)):
        raise ConfigError(f"{len(refs)} reference images for {len(imgs)} images (give 1 or N)")
    out = np.empty((len(imgs), 2, GRID, GRID), np.float32)
    tracker = None
    for i, img in enumerate(imgs):
        if tracker is None or len(refs) > 1:
            tracker = MarkerTracker(refs[i if len(refs) > 1 else 0])
        out[i] = flow_field(tracker.rest, tracker.displacements(img), size=img.shape[1])
    return out


def clm_samples(root: Path | str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every sample of the CLM calibration set at ``root``, in order: (tactile (N, H, W, 3),
    reference (N, H, W, 3), location_mm (N,))."""
    ds = Dataset.open(root)
    if ds.kind != "clm":
        raise DatasetError(f"{root}: a {ds.kind!r} dataset, not a CLM calibration set")
    parts: dict[str, list[np.ndarray]] = {"tactile": [], "reference": [], "location_mm": []}
    for path in ds.item_paths():
        arrays, _ = ds.read_item(path)
        for k, v in parts.items():
            v.append(np.asarray(arrays[k]))
    if not parts["tactile"]:
        raise DatasetError(f"{root}: no samples")
    t, r, loc = (np.concatenate(parts[k]) for k in ("tactile", "reference", "location_mm"))
    return t, r, loc.astype(np.float64)


class MarkerCLMNet(nn.Module):
    """conv3 2->16, ReLU, pool, conv3 16->32, ReLU, pool, dense ->64 -> 1 (the [0, 1] label)."""

    def __init__(self, grid: int = GRID):
        super().__init__()
        self.grid = int(grid)
        n = 32 * (self.grid // 4) ** 2
        self.net = nn.Sequential(
            nn.Conv2d(2, 16, 3, padding=1),
            nn.ReLU(),
            nn.MaxPool2d(2),
            nn.Conv2d(16, 32, 3, padding=1),
            nn.ReLU(),
            nn.MaxPool2d(2),
            nn.Flatten(),
            nn.Linear(n, 64),
            nn.ReLU(),
            nn.Linear(64, 1),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(N, 2, grid, grid) flow fields [px] -> (N,) labels."""
        return self.net(x).squeeze(-1)


class MarkerCLM:
    """A fitted marker CLM: the network and the label's ends [mm] (FingerGeometry's)."""

    def __init__(
        self, net: MarkerCLMNet, x_base_mm: float | None = None, x_tip_mm: float | None = None
    ):
        g = FingerGeometry()
        self.net = net.eval()
        self.x_base_mm = 1000.0 * g.x_base if x_base_mm is None else float(x_base_mm)
        self.x_tip_mm = 1000.0 * g.x_tip if x_tip_mm is None else float(x_tip_mm)

    def label(self, mm: np.ndarray) -> np.ndarray:
        return (np.asarray(mm, np.float64) - self.x_base_mm) / (self.x_tip_mm - self.x_base_mm)

    def predict_features(self, features: np.ndarray) -> np.ndarray:
        """Locations [mm] (N,) of flow fields (N, 2, G, G)."""
        with torch.no_grad():
            lab = self.net(torch.from_numpy(np.ascontiguousarray(features, np.float32))).numpy()
        return lab.astype(np.float64) * (self.x_tip_mm - self.x_base_mm) + self.x_base_mm

    def predict_mm(self, images: np.ndarray, references: np.ndarray) -> np.ndarray:
        """Locations [mm from the lens] (N,) of tactile images against their references."""
        return self.predict_features(marker_features(images, references))

    def save(self, path: Path | str) -> Path:
        """The weights and label ends as one torch file (written atomically)."""
        d = {
            "format": "strawpush-marker-clm",
            "grid": self.net.grid,
            "x_base_mm": self.x_base_mm,
            "x_tip_mm": self.x_tip_mm,
            "state_dict": self.net.state_dict(),
        }
        save_atomic(d, Path(path))
        return Path(path)

    @classmethod
    def load(cls, path: Path | str) -> MarkerCLM:
        """The model :meth:`save` wrote; a DatasetError naming the file otherwise."""
        try:
            d = torch.load(Path(path), map_location="cpu", weights_only=True)
            if not isinstance(d, dict) or d.get("format") != "strawpush-marker-clm":
                raise DatasetError(f"{path}: not a marker CLM file")
            net = MarkerCLMNet(int(d["grid"]))
            net.load_state_dict(d["state_dict"])
        except (OSError, RuntimeError, KeyError, ValueError) as e:
            raise DatasetError(f"{path}: cannot be loaded as a marker CLM ({e})") from e
        return cls(net, d["x_base_mm"], d["x_tip_mm"])


def fit_marker_clm(
    features: np.ndarray,
    location_mm: np.ndarray,
    epochs: int = 150,
    lr: float = 2e-3,
    batch: int = 64,
    seed: int = 0,
    init: MarkerCLM | None = None,
) -> MarkerCLM:
    """A marker CLM fitted to flow fields (N, 2, G, G) and their true locations [mm]: Adam on
    the label's MSE for ``epochs`` passes in shuffled batches (seeded), the learning rate
    falling as a cosine to 5 %; ``init``: go on from that model (a copy; fine-tuning)."""
    x = np.asarray(features, np.float32)
    if x.ndim != 4 or len(x) != len(location_mm) or len(x) == 0:
        raise ConfigError(f"features {x.shape} and {len(location_mm)} locations do not match")
    torch.manual_seed(seed)
    gen = np.random.default_rng(seed)
    net = MarkerCLMNet(x.shape[-1])
    model = MarkerCLM(net)
    if init is not None:
        net.load_state_dict(init.net.state_dict())
        model = MarkerCLM(net, init.x_base_mm, init.x_tip_mm)
    xt = torch.from_numpy(x)
    yt = torch.from_numpy(model.label(location_mm).astype(np.float32))
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, epochs, eta_min=0.05 * lr)
    net.train()
    for _ in range(int(epochs)):
        order = torch.from_numpy(gen.permutation(len(x)))
        for i in range(0, len(x), batch):
            idx = order[i : i + batch]
            opt.zero_grad()
            loss = torch.mean((net(xt[idx]) - yt[idx]) ** 2)
            loss.backward()
            opt.step()
        sched.step()
    net.eval()
    return model
