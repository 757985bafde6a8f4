"""The CLM's side of the trainer: :class:`CLMTask` - its config
(:class:`~strawpush.models.tasks.CLMConfig`), data checks, the
in-memory samples, the loss, and the evaluation in mm per contact zone (with a scatter plot).

It trains on CLM calibration sets and/or the in-contact frames of push sets
(``CLMDataset(source="auto")``) and evaluates MAE / max error in mm overall and per zone, and
whether the target - MAE <= :data:`TARGET_MAE_MM` (0.5 mm) in every zone of every folder - is
met.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader

from strawpush.core.errors import DatasetError
from strawpush.core.files import write_atomic
from strawpush.data.schema import IMAGE_SHAPE
from strawpush.data.store import Dataset
from strawpush.data.torch_datasets import CLMDataset
from strawpush.models.clm import CLMNet, predict_mm
from strawpush.models.tasks import CLMConfig
from strawpush.scene.finger import FingerGeometry, zone_of

__all__ = ["TARGET_MAE_MM", "ZONES", "CLMTask", "clm_dataset"]

#: The accuracy we aim for on held-out data: the MAE in every zone of every folder [mm] (was
#: 1 mm, which the shipped CLM met; 0.5 mm since, which it misses in zones 1 and 2)
TARGET_MAE_MM = 0.5
ZONES = (1, 2, 3)
_ZONE_NAMES = {1: "1 (mid-tip)", 2: "2 (mid-base)", 3: "3 (centre)"}
_ZONE_COLOURS = {1: "tab:red", 2: "tab:blue", 3: "tab:green"}


def clm_dataset(
    data: list[Path], cfg: dict, split: str, push_stride: int = 1, clm_repeat: int = 1, **kw: Any
) -> CLMDataset:
    """The CLM samples of ``split`` (calibration samples and in-contact push frames) with the
    split seed and fractions of ``cfg``; ``kw``: more :class:`CLMDataset` arguments."""
    return CLMDataset(
        [Path(d) for d in data],
        split=split,
        source="auto",
        seed=int(cfg["split_seed"]),
        fractions=tuple(cfg["fractions"]),
        align=cfg.get("push_labels", "image") == "image",
        push_stride=push_stride,
        clm_repeat=clm_repeat,
        **kw,
    )


class CLMTask:
    """:class:`strawpush.models.tasks.TrainTask` for the CLM."""

    name = "clm"
    model_type = CLMNet

    config_type = CLMConfig
    #: the config keys that set the network's shape (named when weights do not fit a config)
    size_keys = ("channels", "hidden", "image_shape")

    def build_model(self, cfg: dict) -> CLMNet:
        return CLMNet(
            channels=tuple(cfg["channels"]),
            hidden=tuple(cfg["hidden"]),
            image_shape=tuple(cfg["image_shape"]),
            input_scale=cfg["input_scale"],
            x_base_mm=cfg["x_base_mm"],
            x_tip_mm=cfg["x_tip_mm"],
        )

    def datasets(self, data: list[Path], cfg: dict) -> tuple[CLMDataset, CLMDataset]:
        """(train, val) samples, held in memory."""
        stride = int(cfg["push_stride"])
        tr = clm_dataset(data, cfg, "train", stride, int(cfg["clm_repeat"]), preload=True)
        return tr, clm_dataset(data, cfg, "val", stride, preload=True)

    def loss(self, model: CLMNet, batch: dict, cfg: dict) -> tuple[torch.Tensor, dict[str, float]]:
        x = batch["image"]
        if model.training and cfg.get("noise_grey", 0.0) > 0:
            x = x + torch.randn_like(x) * (float(cfg["noise_grey"]) / 255.0)
        pred = model(x)
        loss = torch.mean((pred - batch["label"]) ** 2)
        span = float(cfg["x_tip_mm"]) - float(cfg["x_base_mm"])
        mae = torch.mean(torch.abs(pred.detach() - batch["label"])) * span
        return loss, {"mae_mm": float(mae)}

    def check_data(self, data: list[Path], cfg: dict) -> None:
        """Each folder a CLM calibration or push set (:meth:`Dataset.open` refuses another
        kind, and keys not of the schema's shapes), of the images the CLM takes."""
        shape = tuple(cfg.get("image_shape", IMAGE_SHAPE))
        for d in data:
            Dataset.open(Path(d))
            if shape != IMAGE_SHAPE:
                raise DatasetError(f"{d}: images are {IMAGE_SHAPE}, the CLM takes {shape}")

    # --- evaluation ---------------------------------------------------------------------------
    @staticmethod
    def figures(pred_mm: np.ndarray, true_mm: np.ndarray, baseline_mm: float) -> dict:
        """MAE / max / RMSE / bias [mm] overall and per zone, the constant baseline's MAE, and
        ``meets_target``: every zone's MAE <= :data:`TARGET_MAE_MM`."""
        g = FingerGeometry()
        zones = np.array([zone_of(g, float(t) / 1000.0) for t in true_mm], dtype=int)
        err = pred_mm - true_mm

        def block(m: np.ndarray) -> dict:
            if not np.any(m):
                return {"n": 0}
            e = err[m]
            return {
                "n": int(m.sum()),
                "mae_mm": float(np.mean(np.abs(e))),
                "max_mm": float(np.max(np.abs(e))),
                "rmse_mm": float(np.sqrt(np.mean(e**2))),
                "bias_mm": float(np.mean(e)),
                "p95_mm": float(np.percentile(np.abs(e), 95)),
                "baseline_mae_mm": float(np.mean(np.abs(baseline_mm - true_mm[m]))),
            }

        all_ = np.ones(len(err), bool)
        out = block(all_)
        out["zones"] = {str(z): block(zones == z) for z in ZONES}
        zm = [v["mae_mm"] for v in out["zones"].values() if v["n"]]
        out["meets_target"] = bool(len(err) and max(zm) <= TARGET_MAE_MM)
        return out

    def evaluate(self, model: CLMNet, data: list[Path], cfg: dict, out_dir: Path | None) -> dict:
        """Figures on the test split of each folder and of all together; a scatter PNG. Push
        frames are scored against the moment their image shows, whatever the model was trained
        on (``push_labels``)."""
        cfg = {**cfg, "push_labels": "image"}
        # the constant baseline predicts the mean training location (over all folders given)
        tr = clm_dataset(data, cfg, "train")
        baseline = float(np.mean(tr.location_mm)) if len(tr) else float("nan")
        per: dict[str, Any] = {}
        preds, trues, names = [], [], []
        for d in data:
            ds = clm_dataset([d], cfg, "test", preload=True)
            if len(ds) == 0:
                per[str(d)] = {"n": 0}
                continue
            batches: Any = DataLoader(ds, batch_size=256)  # type: ignore[arg-type]  # map-style
            pm = np.concatenate([predict_mm(model, b["image"]).cpu().numpy() for b in batches])
            pm = pm.astype(np.float64)
            tm = ds.location_mm.astype(np.float64)
            per[str(d)] = {
                "kind": ds.kinds[0],
                **self.figures(pm, tm, baseline),
            }
            preds.append(pm)
            trues.append(tm)
            names.append(Path(d).name or str(d))
        if not preds:
            raise DatasetError(f"no test samples in {[str(d) for d in data]}")
        figs = {
            "target_mae_mm": TARGET_MAE_MM,
            # every folder (not just the pooled frames, which a big push set dominates) in
            # every zone
            "meets_target": all(v.get("meets_target", False) for v in per.values() if v["n"]),
            "baseline_mm": baseline,
            "split": {"seed": cfg["split_seed"], "fractions": cfg["fractions"]},
            "overall": self.figures(np.concatenate(preds), np.concatenate(trues), baseline),
            "datasets": per,
        }
        if out_dir is not None:
            p = Path(out_dir) / "clm_scatter.png"
            _scatter(p, preds, trues, names, cfg)
            figs["plots"] = [str(p)]
        return figs

    def table(self, figures: dict) -> str:
        lines = [
            f"CLM test split: target MAE <= {figures['target_mae_mm']:g} mm in every zone; "
            f"constant baseline predicts {figures['baseline_mm']:.2f} mm",
            f"{'data':<28} {'zone':<13} {'n':>6} {'MAE mm':>8} {'max mm':>8} {'p95 mm':>8} "
            f"{'base MAE':>9}",
        ]

        def rows(name: str, f: dict) -> None:
            for zn, z in [
                ("all", f),
                *[(_ZONE_NAMES[int(k)], v) for k, v in f.get("zones", {}).items()],
            ]:
                if not z.get("n"):
                    lines.append(f"{name:<28} {zn:<13} {0:>6}")
                    continue
                lines.append(
                    f"{name:<28} {zn:<13} {z['n']:>6} {z['mae_mm']:>8.3f} {z['max_mm']:>8.3f} "
                    f"{z['p95_mm']:>8.3f} {z['baseline_mae_mm']:>9.3f}"
                )
                name = ""

        for d, f in figures["datasets"].items():
            rows(Path(d).name[:28], f)
        rows("ALL", figures["overall"])
        for d, f in figures["datasets"].items():
            if f.get("n"):
                lines.append(f"{Path(d).name}: meets target in every zone: {f['meets_target']}")
        lines.append(f"all folders meet the target: {figures['meets_target']}")
        return "\n".join(lines)


def _scatter(path: Path, preds: list, trues: list, names: list, cfg: dict) -> None:
    import matplotlib  # the plot only: matplotlib loads when an evaluation writes one

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # the plot only (after choosing the Agg backend)

    g = FingerGeometry()
    n = len(preds)
    fig, axes = plt.subplots(1, n, figsize=(4.6 * n, 4.4), squeeze=False)
    lo = min(float(cfg["x_base_mm"]), *(float(t.min()) for t in trues)) - 2
    hi = max(float(cfg["x_tip_mm"]), *(float(t.max()) for t in trues)) + 2
    for ax, pm, tm, name in zip(axes[0], preds, trues, names, strict=True):
        zones = np.array([zone_of(g, float(t) / 1000.0) for t in tm])
        for z in ZONES:
            m = zones == z
            if np.any(m):
                mae = float(np.mean(np.abs(pm[m] - tm[m])))
                ax.scatter(
                    tm[m],
                    pm[m],
                    s=5,
                    alpha=0.5,
                    c=_ZONE_COLOURS[z],
                    label=f"zone {_ZONE_NAMES[z]}: MAE {mae:.2f} mm (n={int(m.sum())})",
                )
        ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
        for b in (0.4, 0.6):
            ax.axvline(g.x_base * 1000 + b * g.length * 1000, color="0.7", lw=0.6)
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_aspect("equal")
        ax.set_xlabel("true location [mm from lens]")
        ax.set_ylabel("predicted location [mm]")
        ax.set_title(f"CLM test split: {name}")
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=110)
    plt.close(fig)
    write_atomic(path, png.getvalue())
