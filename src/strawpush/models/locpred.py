"""The location predictor: a small MLP that predicts the stem location [mm] over d-FPC's horizon
from the CLM's readings of the last ``context`` frames and the measured and planned poses -
prediction in location space, where image space loses half of what these inputs know
(docs/models.md, "The bound"). :class:`LocPredTask` trains it with the one trainer
(``strawpush train locpred --data DIR --out RUN``); d-FPC runs it in numpy
(:class:`~strawpush.control.predictors.LocationPredictor`, ``--set dfpc.predictor=location``).

**Inputs** (:func:`features`): the readings relative to the newest one, the newest reading, and
the ``context`` measured and ``horizon`` planned poses relative to the newest measured pose
(positions [mm], rotation vectors [deg]). **Targets**: the true stem location at the moment
each of the next ``horizon`` images shows (a sensing delay's lag), minus the newest reading;
windows whose context is not all in contact are left out, steps without contact are masked.
With ``target="reading"`` the targets are the CLM's readings of those frames instead: the
predictor then predicts in the CLM's space, as the TFM + CLM path does and as d-FPC's reference
(a mean of readings) is. The readings are the CLM's (``clm``: None the shipped one) on every
frame of the push data.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.lib.stride_tricks import sliding_window_view
from torch import Tensor, nn
from torch.utils.data import StackDataset

from strawpush.core.errors import DatasetError
from strawpush.data.item_checks import load_item
from strawpush.data.torch_datasets import TFMDataset
from strawpush.models.checkpoints import load_model
from strawpush.models.clm import predict_mm
from strawpush.models.tasks import LocPredConfig
from strawpush.models.tfm_eval import rollout, tfm_dataset

__all__ = ["LocPredNet", "LocPredStep", "LocPredTask", "features", "numpy_mlp"]


def features(loc: np.ndarray, past: np.ndarray, plan: np.ndarray) -> np.ndarray:
    """(..., F) inputs from readings (..., c) [mm], measured poses (..., c, 6) and planned
    poses (..., h, 6) [m, rad]: F = c + 1 + 6 (c + h) (module docstring)."""
    lead = loc.shape[:-1]
    rel = np.concatenate([past, plan], -2) - past[..., -1:, :]
    return np.concatenate(
        [
            loc - loc[..., -1:],
            loc[..., -1:],
            rel[..., :3].reshape(*lead, -1) * 1e3,
            np.degrees(rel[..., 3:]).reshape(*lead, -1),
        ],
        -1,
    )


class LocPredNet(nn.Module):
    """MLP: standardised :func:`features` -> the change of the location [mm] at each of the
    ``horizon`` next frames from the newest reading."""

    x_mean: Tensor
    x_std: Tensor

    def __init__(self, context: int, horizon: int, hidden: Sequence[int], x_mean=None, x_std=None):
        super().__init__()
        self.context, self.horizon = int(context), int(horizon)
        f = n_in = self.context + 1 + 6 * (self.context + self.horizon)
        layers: list[nn.Module] = []
        for k in hidden:
            layers += [nn.Linear(n_in, int(k)), nn.ReLU()]
            n_in = int(k)
        self.mlp = nn.Sequential(*layers, nn.Linear(n_in, self.horizon))
        self.register_buffer("x_mean", torch.zeros(f) if x_mean is None else torch.tensor(x_mean))
        self.register_buffer("x_std", torch.ones(f) if x_std is None else torch.tensor(x_std))

    def forward(self, x: Tensor) -> Tensor:
        return self.mlp((x - self.x_mean) / self.x_std)


class LocPredStep(nn.Module):
    """What :class:`~strawpush.control.predictors.LocationPredictor` computes in numpy, as one
    module (the exported ``locpred.onnx``): readings ``loc`` (N, c) [mm], measured poses
    ``past`` (N, c, 6) and planned poses ``plan`` (N, h, 6) [m, rad] -> the predicted locations
    ``mm`` (N, h) [mm]: the newest reading plus ``net`` on their :func:`features`."""

    def __init__(self, net: LocPredNet):
        super().__init__()
        self.net = net

    def forward(self, loc: Tensor, past: Tensor, plan: Tensor) -> Tensor:
        n, last = loc.shape[0], loc[:, -1:]
        rel = torch.cat([past, plan], 1) - past[:, -1:, :]
        x = torch.cat(
            [
                loc - last,
                last,
                rel[..., :3].reshape(n, -1) * 1e3,
                (rel[..., 3:] * (180.0 / np.pi)).reshape(n, -1),
            ],
            -1,
        )
        return last + self.net(x)


def numpy_mlp(net: LocPredNet) -> Any:
    """``net``'s forward as a numpy function of (F,) float64 features (for the control step)."""
    mean, std = (b.detach().double().numpy() for b in (net.x_mean, net.x_std))
    lin = [m for m in net.mlp if isinstance(m, nn.Linear)]
    ws = [(m.weight.detach().double().numpy().T, m.bias.detach().double().numpy()) for m in lin]

    def run(x: np.ndarray) -> np.ndarray:
        y = (x - mean) / std
        for i, (w, b) in enumerate(ws):
            y = y @ w + b
            if i < len(ws) - 1:
                y = np.maximum(y, 0.0)
        return y

    return run


def _episode(path: Path, image_frames: np.ndarray, clm: Any) -> dict[str, np.ndarray]:
    """One push episode's CLM readings (every frame) and its labels at the moment each image
    shows (the file read checked, :func:`~strawpush.data.item_checks.load_item`)."""
    a = load_item(path, "push").arrays
    ee, plan, s, ic = a["ee_pose"], a["planned_pose"], a["stem_location_mm"], a["in_contact"]
    t = torch.from_numpy(a["tactile"].transpose(0, 3, 1, 2) / 255.0).float()
    with torch.no_grad():
        loc = np.concatenate([predict_mm(clm, c - t[:1]).numpy() for c in torch.split(t, 256)])
    return {
        "loc": loc.astype(np.float64),
        "ee": ee,
        "plan": plan,
        "s": s[image_frames],
        "ic": ic[image_frames].astype(bool),
    }


def windows(ds: TFMDataset, cfg: dict, clm: Any):
    """(x (N, F), {target: y (N, h)}, mask (N, h), last reading (N,), [window index in ``ds``])
    of the windows of ``ds`` (a split's windows at stride 1) whose context is in contact
    (stride ``cfg["stride"]`` on train/val), for both targets: ``truth`` (the true locations)
    and ``reading`` (the CLM's readings of the next frames), each minus the last reading,
    masked where not in contact."""
    c, h = int(cfg["context"]), int(cfg["horizon"])
    xs, ms, lasts, where = [], [], [], []
    ys: dict[str, list[np.ndarray]] = {"truth": [], "reading": []}
    stride = 1 if ds.split == "test" else int(cfg["stride"])
    first = 0  # the index in ds of the episode's first window
    for path in ds.files:
        e = _episode(path, ds.image_frames[path], clm)
        n = len(e["loc"])
        starts = np.arange(0, n - c - h + 1, stride)
        offset, first = first, first + n - c - h + 1
        ctx = sliding_window_view(e["ic"], c)[starts].all(1)
        starts = starts[ctx]
        if not len(starts):
            continue
        loc = sliding_window_view(e["loc"], c)[starts]
        past = sliding_window_view(e["ee"], c, axis=0)[starts].transpose(0, 2, 1)
        fut = sliding_window_view(e["plan"][c:], h, axis=0)[starts].transpose(0, 2, 1)
        true = sliding_window_view(e["s"][c:], h)[starts]
        mask = np.isfinite(true)
        read = np.where(mask, sliding_window_view(e["loc"][c:], h)[starts], np.nan)
        xs.append(features(loc, past, fut))
        ys["truth"].append(np.nan_to_num(true - loc[:, -1:]))
        ys["reading"].append(np.nan_to_num(read - loc[:, -1:]))
        ms.append(mask)
        lasts.append(loc[:, -1])
        where += [offset + int(s) for s in starts]
    if not xs:
        raise DatasetError(f"locpred: the {ds.split} split has no window in contact")
    y = {k: np.concatenate(v) for k, v in ys.items()}
    return np.concatenate(xs), y, np.concatenate(ms), np.concatenate(lasts), where


def _samples(x: np.ndarray, y: np.ndarray, mask: np.ndarray) -> StackDataset:
    """The trainer's samples: dicts of a window's ``x``, ``y`` and ``mask``."""
    tensors = {
        "x": torch.tensor(x, dtype=torch.float32),
        "y": torch.tensor(y, dtype=torch.float32),
        "mask": torch.tensor(mask),
    }
    return StackDataset(**tensors)  # type: ignore[arg-type]  # a tensor indexes as a dataset


def _masked_mae(err: Tensor, mask: Tensor) -> Tensor:
    m = mask.float()
    return (err.abs() * m).sum() / m.sum().clamp_min(1.0)


class LocPredTask:
    """:class:`strawpush.models.tasks.TrainTask` for the location predictor."""

    name = "locpred"
    model_type = LocPredNet
    config_type = LocPredConfig
    size_keys = ("context", "horizon", "hidden")

    def build_model(self, cfg: dict) -> LocPredNet:
        return LocPredNet(
            cfg["context"], cfg["horizon"], cfg["hidden"], cfg.get("x_mean"), cfg.get("x_std")
        )

    def _clm(self, cfg: dict) -> Any:
        return load_model("clm", cfg.get("clm")).net.float().eval()

    def check_data(self, data: list[Path], cfg: dict) -> None:
        """Push sets, as the TFM's (:meth:`~strawpush.models.tfm_task.TFMTask.check_data`)."""
        tfm_dataset(data, cfg, "train", 1)

    def datasets(self, data: list[Path], cfg: dict) -> tuple[Any, Any]:
        """(train, val) windows; fills cfg's feature statistics from the training split."""
        clm = self._clm(cfg)
        x, y, m, _, _ = windows(tfm_dataset(data, cfg, "train", 1), cfg, clm)
        std = x.std(0)
        cfg.update(x_mean=x.mean(0).tolist(), x_std=np.where(std > 1e-6, std, 1.0).tolist())
        vx, vy, vm, _, _ = windows(tfm_dataset(data, cfg, "val", 1), cfg, clm)
        t = cfg["target"]
        return _samples(x, y[t], m), _samples(vx, vy[t], vm)

    def loss(self, model: LocPredNet, batch: dict, cfg: dict) -> tuple[Tensor, dict[str, float]]:
        pred = model(batch["x"])
        loss = _masked_mae(pred - batch["y"], batch["mask"])
        base = _masked_mae(batch["y"], batch["mask"])
        return loss, {"mae_copy_last": float(base)}

    def evaluate(self, model: LocPredNet, data: list[Path], cfg: dict, out_dir: Path | None):
        """MAE [mm] per horizon step on the test split's windows in contact through the
        context, against the true locations and against the CLM's readings of the true frames:
        the predictor, copy-last, and the CLM reading the TFM's frames (``tfm``)."""

        def mae(err: np.ndarray, mask: np.ndarray) -> list[float]:
            return [float(np.abs(err[mask[:, j], j]).mean()) for j in range(err.shape[1])]

        clm = self._clm(cfg)
        ds = tfm_dataset(data, cfg, "test", 1)
        x, ys, m, last, where = windows(ds, cfg, clm)
        with torch.no_grad():
            pred = model(torch.tensor(x, dtype=torch.float32)).double().numpy()
        sel = np.arange(0, len(x), int(cfg["eval_stride"]))
        s = self._tfm_readings(cfg, clm, ds, [where[i] for i in sel], last[sel])
        out: dict[str, Any] = {"split": "test", "target": cfg["target"]}
        out.update(windows=len(x), tfm_windows=len(sel))
        for target, y in ys.items():
            out[target] = {
                "locpred_mae_mm": mae(pred - y, m),
                "copy_last_mae_mm": mae(-y, m),
                "tfm_clm_mae_mm": mae(s - y[sel], m[sel]),
                "locpred_mae_mm_tfm_windows": mae(pred[sel] - y[sel], m[sel]),
            }
        return out

    def _tfm_readings(
        self, cfg: dict, clm: Any, ds: TFMDataset, where: list[int], last: np.ndarray
    ) -> np.ndarray:
        """The CLM's readings of the TFM's predicted frames of the windows ``where`` of ``ds``,
        minus ``last``."""
        tfm = load_model("tfm", cfg.get("tfm")).net
        c, h = int(cfg["context"]), int(cfg["horizon"])
        out = []
        for i in range(0, len(where), 32):
            items = [ds[j] for j in where[i : i + 32]]
            t = torch.stack([it["images"][:c] for it in items])
            p = torch.stack([it["poses"] for it in items])
            ref = torch.stack([it["reference"] for it in items])
            y = rollout(tfm, t, p[:, :c], p[:, c:])  # type: ignore[arg-type]
            mm = predict_mm(clm, (y - ref[:, None]).flatten(0, 1)).reshape(len(t), h)
            out.append(mm.double().numpy())
        return np.concatenate(out) - last[:, None]

    @staticmethod
    def table(res: dict) -> str:
        rows = [
            f"locpred (trained on {res['target']}), MAE [mm] on the {res['split']} split's "
            f"{res['windows']} windows in contact through the context (right: the "
            f"{res['tfm_windows']} of them the TFM ran), against the true locations | the "
            "CLM's readings of the true frames",
            "step " + "  ||  ".join(["locpred  copy_last  |  locpred  tfm+clm"] * 2),
        ]
        keys = ("locpred_mae_mm", "copy_last_mae_mm", "locpred_mae_mm_tfm_windows")
        for j in range(len(res["truth"]["locpred_mae_mm"])):
            cells = []
            for t in ("truth", "reading"):
                a, b, c = (res[t][k][j] for k in keys)
                cells.append(f"{a:7.3f}  {b:9.3f}  |  {c:7.3f}  {res[t]['tfm_clm_mae_mm'][j]:7.3f}")
            rows.append(f"t+{j + 1:<3} " + "  ||  ".join(cells))
        return "\n".join(rows)
