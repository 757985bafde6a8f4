"""The TFM's side of the trainer: :class:`TFMTask` (its config
:class:`~strawpush.models.tasks.TFMConfig`, data checks, the training windows held in memory
(``TFMDataset(preload=True)``) with their pose statistics, the loss, Adam groups; the evaluation is
:mod:`strawpush.models.tfm_eval`'s)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor

from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data.item_checks import load_item
from strawpush.models.checkpoints import load_model
from strawpush.models.tasks import TFMConfig
from strawpush.models.tfm import POSE_DIM, TFM
from strawpush.models.tfm_eval import copy_last, evaluate, table, tfm_dataset

__all__ = ["TFMTask", "pose_statistics"]


def pose_statistics(paths: Sequence[Path]) -> dict[str, list[float]]:
    """``pose_mean``/``pose_std`` of ``ee_pose`` and ``delta_std`` of the per-frame change of
    ``planned_pose`` over the given episode files (a std below 1e-6, 1e-9 for the change,
    becomes 1)."""
    ee, dp = [], []
    for p in paths:
        a = load_item(p, "push", images=False).arrays  # read checked
        ee.append(a["ee_pose"])
        dp.append(np.diff(a["planned_pose"], axis=0))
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


class TFMTask:
    """:class:`strawpush.models.tasks.TrainTask` for the TFM."""

    name = "tfm"
    model_type = TFM

    config_type = TFMConfig
    #: the config keys that set the network's shape (named when weights do not fit a config)
    size_keys = ("context", "horizon", "enc_channels", "hidden", "dec_channels", "kernel")

    def build_model(self, cfg: dict) -> TFM:
        """The TFM a run config describes (``skip_frames`` None: the whole context, ``context -
        1``, at least 1)."""
        m = cfg["skip_frames"]
        return TFM(
            context=cfg["context"],
            horizon=cfg["horizon"],
            enc_channels=cfg["enc_channels"],
            hidden=cfg["hidden"],
            dec_channels=cfg["dec_channels"],
            kernel=cfg["kernel"],
            out_scale=cfg["out_scale"],
            skip_frames=max(int(cfg["context"]) - 1, 1) if m is None else m,
            pose_mean=cfg.get("pose_mean"),
            pose_std=cfg.get("pose_std"),
            delta_std=cfg.get("delta_std"),
        )

    def check_data(self, data: list[Path], cfg: dict) -> None:
        """Push sets (:class:`TFMDataset` refuses another kind; :meth:`Dataset.open` keys not
        of the schema's shapes), every item of the training split checked."""
        tfm_dataset(data, cfg, "train", cfg["stride"])

    def datasets(self, data: list[Path], cfg: dict) -> tuple[Any, Any]:
        """(train, val) windows; fills cfg's pose statistics from the training split."""
        preload = bool(cfg.get("preload", True))
        train = tfm_dataset(data, cfg, "train", cfg["stride"], preload)
        if len(train) == 0:
            raise DatasetError("tfm: the training split has no window")
        cfg.update(pose_statistics(train.files))
        return train, tfm_dataset(data, cfg, "val", cfg["stride"], preload)

    def loss(self, model: TFM, batch: dict, cfg: dict) -> tuple[Tensor, dict[str, float]]:
        c = cfg["context"]
        images, poses = batch["images"], batch["poses"]
        future = images[:, c:]
        pred = model(images[:, :c], poses[:, :c], poses[:, c:])
        err = pred - future
        loss = err.abs().mean()
        with torch.no_grad():
            base = (copy_last(images[:, :c], future.shape[1]) - future).abs().mean()
        figs = {
            "l1": float(err.detach().abs().mean()),
            "l1_copy_last": float(base),
            "l1_ratio": float(err.detach().abs().mean() / base.clamp_min(1e-12)),
        }
        w = float(cfg.get("clm_loss_weight") or 0.0)
        if w > 0:
            term = self._clm_term(pred, future, batch, cfg)
            loss = loss + w * term
            figs["clm_term"] = float(term.detach())
        return loss, figs

    def _clm_term(self, pred: Tensor, future: Tensor, batch: dict, cfg: dict) -> Tensor:
        if getattr(self, "_clm", None) is None:
            self._clm = load_model("clm", cfg.get("clm")).net.float().eval().requires_grad_(False)
        steps = [k for k in cfg.get("clm_loss_steps") or [] if 0 <= k < pred.shape[1]]
        if not steps:
            raise ConfigError(f"tfm: clm_loss_steps must name horizon steps, got {steps}")
        c = cfg["context"]
        ref = batch["reference"][:, None]
        mask = batch["in_contact"][:, c:][:, steps].reshape(-1).float()
        p = (pred[:, steps] - ref).flatten(0, 1)
        with torch.no_grad():
            t = self._clm((future[:, steps] - ref).flatten(0, 1)).reshape(-1)
        e = (self._clm(p).reshape(-1) - t).abs()
        return (e * mask).sum() / mask.sum().clamp_min(1.0)

    def param_groups(self, model: TFM, cfg: dict) -> list[dict]:
        """The residual output conv learns at ``out_lr_factor`` x the rate: at the common
        rates Adam's steps on it turn into residual noise on every static pixel (frames change
        by ~1e-3 per step), which made every earlier run worse than its initialisation."""
        out = list(model.out.parameters())
        ids = {id(q) for q in out}
        rest = [q for q in model.parameters() if id(q) not in ids]
        return [
            {"params": rest, "lr_factor": 1.0},
            {"params": out, "lr_factor": float(cfg.get("out_lr_factor", 1.0))},
        ]

    evaluate = staticmethod(evaluate)
    table = staticmethod(table)
