"""The TFM evaluation on the test split: a split's windows (:func:`tfm_dataset`), predictions
from a batch of them (:func:`rollout`, with its input checks), per-step L1 and SSIM
(:func:`ssim`) against the copy-last-frame baseline (:func:`copy_last`), the CLM's reading of
predicted frames, the text table and the PNG strip. A controller runs the TFM as
:class:`~strawpush.models.fast_step.OnnxDFPCStep` instead (the same frames, cheaper per step)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
from torch import Tensor

from strawpush.core.errors import ConfigError, DatasetError
from strawpush.core.files import write_atomic
from strawpush.data.torch_datasets import TFMDataset
from strawpush.models.checkpoints import load_model
from strawpush.models.clm import predict_mm
from strawpush.models.tfm import IMAGE_CHW, POSE_DIM, TFM

__all__ = [
    "METRICS",
    "check_rollout_inputs",
    "copy_last",
    "evaluate",
    "rollout",
    "ssim",
    "table",
    "tfm_dataset",
    "write_strip",
]

#: the per-step figures: L1 and SSIM of the model, its 8-bit frames and copy-last
METRICS = tuple(f"{m}_{k}" for m in ("l1", "ssim") for k in ("model", "model_8bit", "copy_last"))


def check_rollout_inputs(past_images: Tensor, past_poses: Tensor, planned_poses: Tensor) -> None:
    """A ConfigError naming the input that is not a finite float tensor of its shape."""
    named = {"past_images": past_images, "past_poses": past_poses, "planned_poses": planned_poses}
    for name, t in named.items():
        if not isinstance(t, torch.Tensor) or not t.is_floating_point():
            what = t.dtype if isinstance(t, torch.Tensor) else type(t).__name__
            raise ConfigError(f"rollout: {name} must be a floating-point torch.Tensor, got {what}")
    if past_images.ndim != 5 or tuple(past_images.shape[2:]) != IMAGE_CHW:
        raise ConfigError(
            f"rollout: past_images must be (B, C, 3, 64, 64), got {tuple(past_images.shape)}"
        )
    b, c = past_images.shape[:2]
    if b < 1 or c < 1:
        raise ConfigError(f"rollout: need a batch and a context of >= 1 frame, got {b}, {c}")
    if tuple(past_poses.shape) != (b, c, POSE_DIM):
        raise ConfigError(
            f"rollout: past_poses must be (B, C, 6) = {(b, c, POSE_DIM)}, got "
            f"{tuple(past_poses.shape)}"
        )
    q = planned_poses.shape
    if len(q) != 3 or q[0] != b or q[2] != POSE_DIM or q[1] < 1:
        raise ConfigError(
            f"rollout: planned_poses must be (B, H, 6) with B = {b} and a horizon H >= 1, got "
            f"{tuple(q)}"
        )
    for name, t in named.items():
        if not torch.isfinite(t).all():
            raise ConfigError(f"rollout: {name} holds NaN or infinite values")


def rollout(
    model: TFM,
    past_images: Tensor,
    past_poses: Tensor,
    planned_poses: Tensor,
    quantize: bool = False,
) -> Tensor:
    """Predict the next H frames (B, H, 3, 64, 64) in [0, 1].

    past_images: (B, C, 3, 64, 64) float in [0, 1] (BGR as stored); past_poses: (B, C, 6)
    measured poses at those frames; planned_poses: (B, H, 6) poses planned for the next H frames
    [m, rad]. The ConvLSTM is warmed up on the C context frames, then rolls out the horizon in
    its latent space; C and H may differ from the lengths the model was trained with. Checks
    the inputs (:func:`check_rollout_inputs`) and runs without gradients, in eval mode.
    ``quantize``: the frames rounded to 1/255 (the sensor's 8-bit levels).
    """
    check_rollout_inputs(past_images, past_poses, planned_poses)
    was = model.training
    model.eval()
    try:
        with torch.inference_mode():
            y = model(past_images, past_poses, planned_poses)
            return torch.round(y * 255.0) / 255.0 if quantize else y
    finally:
        model.train(was)


def tfm_dataset(
    data: Sequence[Path], cfg: dict, split: str, stride: int, preload: bool = False
) -> TFMDataset:
    """The TFM windows of ``split`` with the context, horizon and split of ``cfg`` (``preload``:
    the split's episodes held in memory)."""
    return TFMDataset(
        [Path(d) for d in data],
        split=split,
        context=cfg["context"],
        horizon=cfg["horizon"],
        stride=stride,
        seed=cfg["split_seed"],
        fractions=cfg["fractions"],
        preload=preload,
    )


def copy_last(past_images: Tensor, horizon: int) -> Tensor:
    """The copy-last-frame baseline: the last context frame repeated H times."""
    return past_images[:, -1:].expand(-1, horizon, -1, -1, -1)


def ssim(
    x: Tensor, y: Tensor, data_range: float = 1.0, window: int = 11, sigma: float = 1.5
) -> Tensor:
    """Structural similarity (Wang et al. 2004) per image: x, y (..., C, H, W) -> (...).

    Gaussian window (11, sigma 1.5; separable, applied as two banded matrix products), K1 = 0.01,
    K2 = 0.03, per channel, averaged over the valid (unpadded) positions and the channels;
    float32 unless the input is float64. 1 for identical images.
    """
    if x.shape != y.shape or x.ndim < 3:
        raise ConfigError(
            f"ssim: x and y must have the same (..., C, H, W) shape, got "
            f"{tuple(x.shape)} and {tuple(y.shape)}"
        )
    lead, (c, h, w) = x.shape[:-3], x.shape[-3:]
    if h < window or w < window:
        raise ConfigError(f"ssim: images of {h}x{w} are smaller than the {window}-px window")
    dt = torch.float64 if x.dtype == torch.float64 else torch.float32
    x = x.reshape(-1, h, w).to(dt)
    y = y.reshape(-1, h, w).to(dt)
    i = torch.arange(window, dtype=dt, device=x.device) - (window - 1) / 2
    g = torch.exp(-(i**2) / (2 * sigma**2))
    g = g / g.sum()

    def band(n: int) -> Tensor:  # (n - window + 1, n): valid 1-D correlation as a matrix
        m = torch.zeros(n - window + 1, n, dtype=dt, device=x.device)
        for i in range(n - window + 1):
            m[i, i : i + window] = g
        return m

    bv, bh = band(h), band(w).T

    def blur(t: Tensor) -> Tensor:
        return bv @ t @ bh

    mx, my = blur(x), blur(y)
    sxx = blur(x * x) - mx * mx
    syy = blur(y * y) - my * my
    sxy = blur(x * y) - mx * my
    c1, c2 = (0.01 * data_range) ** 2, (0.03 * data_range) ** 2
    s = ((2 * mx * my + c1) * (2 * sxy + c2)) / ((mx * mx + my * my + c1) * (sxx + syy + c2))
    return s.reshape(-1, c, s.shape[-2], s.shape[-1]).mean(dim=(1, 2, 3)).float().reshape(lead)


def _accumulate(model: TFM, ds: Any, idx: np.ndarray, cfg: dict, clm: Any) -> tuple:
    """Over the windows ``idx`` of ``ds``: per-step sums of :data:`METRICS`, the CLM's
    absolute errors at t+H (pred, true, copy_last) and (copy-last L1 at t+H, window) pairs."""
    c, h = cfg["context"], cfg["horizon"]
    acc = {k: torch.zeros(h, dtype=torch.float64) for k in METRICS}
    clm_err: dict[str, list[float]] = {"pred": [], "true": [], "copy_last": []}
    worst: list[tuple[float, int]] = []
    bs = int(cfg.get("eval_batch_size", 32))
    model.eval()
    for s in range(0, len(idx), bs):
        items = [ds[int(i)] for i in idx[s : s + bs]]
        imgs = torch.stack([it["images"] for it in items])
        poses = torch.stack([it["poses"] for it in items])
        past, fut = imgs[:, :c], imgs[:, c:]
        pred = rollout(model, past, poses[:, :c], poses[:, c:])
        pred_q = torch.round(pred * 255.0) / 255.0  # rollout's quantize
        base = copy_last(past, h)
        eb = (base - fut).abs().mean(dim=(2, 3, 4)).double()
        for key, frames in (("model", pred), ("model_8bit", pred_q), ("copy_last", base)):
            acc[f"l1_{key}"] += (frames - fut).abs().mean(dim=(2, 3, 4)).double().sum(0)
            acc[f"ssim_{key}"] += ssim(frames, fut).double().sum(0)
        worst += [(float(eb[j, -1]), int(idx[s + j])) for j in range(len(items))]
        if clm is not None:
            mask = torch.stack([it["stem_mask"][-1] for it in items])
            if mask.any():
                ref = torch.stack([it["reference"] for it in items])[mask]
                true_mm = torch.stack([it["stem_location_mm"][-1] for it in items])[mask]
                for key, frames in (("pred", pred), ("true", fut), ("copy_last", base)):
                    mm = predict_mm(clm, frames[mask, -1] - ref)
                    clm_err[key] += (mm - true_mm).abs().tolist()
    return acc, clm_err, worst


def _clm_figures(clm: Any, clm_note: str, clm_err: dict[str, list[float]]) -> dict:
    if clm is not None and clm_err["true"]:
        e = {k: float(np.mean(v)) for k, v in clm_err.items()}
        return {
            "source": clm_note,
            "frames": len(clm_err["true"]),
            "mae_mm_pred_t+H": e["pred"],
            "mae_mm_true_t+H": e["true"],
            "mae_mm_copy_last_t+H": e["copy_last"],
            "ratio_pred_to_true": e["pred"] / max(e["true"], 1e-12),
        }
    return {"source": None, "note": clm_note if clm is None else "no contact frames"}


def evaluate(model: TFM, data: Sequence[Path], cfg: dict, out_dir: Path | None) -> dict:
    """Per-horizon-step L1 and SSIM of the TFM and of copy-last on the TEST split, the CLM
    location error on predicted vs true frames (when a CLM loads), and a PNG strip."""
    ds = tfm_dataset(data, cfg, "test", int(cfg.get("eval_stride", 5)))
    n = min(len(ds), int(cfg.get("eval_max_windows") or len(ds)))
    if n == 0:
        raise DatasetError("tfm evaluate: the test split has no window")
    idx = np.unique(np.linspace(0, len(ds) - 1, n).round().astype(int))
    c, h = cfg["context"], cfg["horizon"]
    try:  # the CLM figures are skipped, with the reason, when no CLM loads
        loaded = load_model("clm", cfg.get("clm"))
        clm, clm_note = loaded.net, loaded.source
    except (ConfigError, DatasetError) as e:
        clm, clm_note = None, f"no CLM: {e}"
    t0 = time.perf_counter()
    acc, clm_err, worst = _accumulate(model, ds, idx, cfg, clm)
    m = len(idx)
    res: dict[str, Any] = {
        "split": "test",
        "windows": m,
        "test_episodes": len(ds.files),
        "context": c,
        "horizon": h,
        "per_step": [
            {"step": k + 1, **{key: float(v[k] / m) for key, v in acc.items()}} for k in range(h)
        ],
        **{f"{key}_mean": float(v.sum() / (m * h)) for key, v in acc.items()},
        "seconds": time.perf_counter() - t0,
    }
    for key in ("model", "model_8bit"):
        res[f"{key}_beats_copy_last_l1_every_step"] = all(
            r[f"l1_{key}"] < r["l1_copy_last"] for r in res["per_step"]
        )
    res["clm"] = _clm_figures(clm, clm_note, clm_err)
    worst.sort(reverse=True)
    k = int(cfg.get("strip_windows", 3))
    if k > 0 and out_dir is not None:
        chosen = [i for _, i in worst[:k]]
        res["strip_png"] = str(write_strip(model, ds, chosen, out_dir / "tfm_strip.png"))
        res["strip_windows"] = [
            {"episode": ds.window(i)[0].name, "start": ds.window(i)[1]} for i in chosen
        ]
    return res


def table(res: dict) -> str:
    """The evaluation as text: one row per horizon step, then the CLM errors."""
    lines = [
        f"TFM on the {res['split']} split: {res['windows']} windows of {res['test_episodes']} "
        f"episodes (context {res['context']}, horizon {res['horizon']})",
        f"{'step':>4}  {'L1 model':>9} {'L1 8-bit':>9} {'L1 copy':>9}   "
        f"{'SSIM model':>10} {'SSIM 8-bit':>10} {'SSIM copy':>10}",
    ]
    for r in res["per_step"]:
        lines.append(
            f"t+{r['step']:<2}  {r['l1_model']:9.5f} {r['l1_model_8bit']:9.5f} "
            f"{r['l1_copy_last']:9.5f}   {r['ssim_model']:10.5f} {r['ssim_model_8bit']:10.5f} "
            f"{r['ssim_copy_last']:10.5f}"
        )
    lines.append(
        f"beats copy-last on L1 at every step: model {res['model_beats_copy_last_l1_every_step']}"
        f", 8-bit {res['model_8bit_beats_copy_last_l1_every_step']}"
    )
    c = res.get("clm") or {}
    if c.get("source"):
        lines.append(
            f"CLM ({c['source']}) on {c['frames']} in-contact t+{res['horizon']} frames: MAE "
            f"{c['mae_mm_pred_t+H']:.2f} mm on predicted, {c['mae_mm_true_t+H']:.2f} mm on true "
            f"(ratio {c['ratio_pred_to_true']:.2f}), {c['mae_mm_copy_last_t+H']:.2f} mm on "
            "copy-last"
        )
    else:
        lines.append(f"CLM: not evaluated ({c.get('note')})")
    return "\n".join(lines)


#: the strip's row labels, per window (the difference rows scaled by the strip's gain)
STRIP_ROWS = ("true frames", "TFM prediction", "|TFM - true| x{g:g}", "|copy-last - true| x{g:g}")


def write_strip(model: TFM, ds: Any, windows: Sequence[int], path: Path, gain: float = 4.0) -> Path:
    """PNG: per window, rows of true frames t+1..t+H, predicted frames, |pred - true| x gain
    and |last - true| x gain (the copy-last error), with the last context frame on the left;
    every row and column labelled (:data:`STRIP_ROWS`, ``t`` .. ``t+H``)."""
    c = ds.context
    rows = []
    for i in windows:
        it = ds[int(i)]
        imgs, poses = it["images"][None], it["poses"][None]
        pred = rollout(model, imgs[:, :c], poses[:, :c], poses[:, c:])[0]
        fut, last = imgs[0, c:], imgs[0, c - 1]
        base = last.expand_as(fut)
        blank = torch.zeros_like(last)
        for first, frames in (
            (last, fut),
            (last, pred),
            (blank, ((pred - fut).abs() * gain).clamp(0, 1)),
            (blank, ((base - fut).abs() * gain).clamp(0, 1)),
        ):
            row = torch.cat(
                [
                    first,
                    torch.ones(3, 64, 2),
                    *[torch.cat([f, torch.ones(3, 64, 1)], 2) for f in frames],
                ],
                2,
            )
            rows.append(row)
        rows.append(torch.ones(3, 3, rows[-1].shape[2]))
    img8 = (torch.cat(rows, 1).permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
    big = cv2.resize(img8, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)
    img = _labelled(big, windows, ds.horizon, gain)
    write_atomic(path, cv2.imencode(".png", img)[1].tobytes())
    return path


def _labelled(img: np.ndarray, windows: Sequence[int], horizon: int, gain: float) -> np.ndarray:
    """The 2x strip with a column header (``t (last context)``, ``t+1`` ..) and row labels."""
    left, top, white = 190, 26, (255, 255, 255)
    out = np.zeros((img.shape[0] + top, img.shape[1] + left, 3), np.uint8)
    out[top:, left:] = img
    font = cv2.FONT_HERSHEY_SIMPLEX

    def put(text: str, x: int, y: int) -> None:
        cv2.putText(out, text, (x, y), font, 0.42, white, 1, cv2.LINE_AA)

    put("t (last context)", left + 2, 18)
    for j in range(horizon):
        put(f"t+{j + 1}", left + 2 * (66 + 65 * j) + 44, 18)
    block = 2 * (4 * 64 + 3)
    for w, i in enumerate(windows):
        y0 = top + w * block
        put(f"window {i}", 6, y0 + 16)
        for r, name in enumerate(STRIP_ROWS):
            put(name.format(g=gain), 6, y0 + 128 * r + 70)
    return out
