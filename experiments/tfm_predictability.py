"""How much of the stem's motion over the TFM's horizon can any predictor know?

The TFM target asks that the CLM read the predicted t+10 frame within 2x its error on the true
frame. This experiment measures, on the test windows of a push dataset (the TFM evaluation's
windows), what limits that figure:

1. the CLM error at t+10 on true, predicted (shipped TFM) and copied-last frames, split by the
   window's kind: contact through the whole context, contact starting inside the context, and
   contact starting inside the horizon (the copied frame shows no contact at all);
2. the best a location predictor does from everything the TFM sees: the CLM's readings of the
   context frames and the measured + planned poses, fitted on the training windows (least
   squares, and a small MLP) - a bound for any image predictor read by this CLM;
3. whether the image channels the TFM uses can carry it: scaling the TFM's gain on the last
   frame change, and shifting the current deformation (frame - reference) along the cone axis
   by the best amount per window (an oracle), with the L1 that costs;
4. a per-dot oracle: each marker dot of frame t moved by its measured displacement to t+10
   (intensity centroids in 5x5 windows at the renderer's marker positions), with and without
   scaling its brightness by the measured change.

    python experiments/tfm_predictability.py --data /tmp/ds430 [--json out.json]

Runs ~5 min on one core of the development VM. Figures are printed (and written with --json).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import h5py
import numpy as np
import torch
import torch.nn.functional as F

from strawpush.models.checkpoints import load_model
from strawpush.models.clm import predict_mm
from strawpush.models.tfm_eval import rollout, tfm_dataset
from strawpush.models.weights import DEFAULT_CLM_WEIGHTS, DEFAULT_TFM_WEIGHTS


def _windows(ds, idx, c):
    items = [ds[int(i)] for i in idx]
    imgs = torch.stack([it["images"] for it in items])
    poses = torch.stack([it["poses"] for it in items])
    true_mm = torch.stack([it["stem_location_mm"][-1] for it in items])
    mask = torch.stack([it["stem_mask"][-1] for it in items])
    ic = torch.stack([it["in_contact"] for it in items])
    eps = [int(it["episode"]) for it in items]
    return imgs, poses, true_mm, mask, ic, eps


def _refs(ds, eps):
    cache: dict[int, torch.Tensor] = {}
    out = []
    for e in eps:
        if e not in cache:
            with h5py.File(ds.files[e], "r") as f:
                cache[e] = torch.from_numpy(f["tactile"][0].transpose(2, 0, 1) / 255.0).float()
        out.append(cache[e])
    return torch.stack(out)


def _location_features(ds, clm, c, h, stride, with_image=False):
    """(features, target Δs) per window with the whole context in contact: the CLM's readings
    of the context frames, the measured and planned poses relative to the current one, and
    with ``with_image`` the mean |frame - reference| of the context frames."""
    cache: dict[int, dict] = {}
    x, y = [], []
    for i in range(0, len(ds), stride):
        e, s = int(ds._ep[i]), int(ds._start[i])
        if e not in cache:
            with h5py.File(ds.files[e], "r") as f:
                t = torch.from_numpy(f["tactile"][:].transpose(0, 3, 1, 2) / 255.0).float()
                with torch.no_grad():
                    loc = predict_mm(clm, t - t[:1]).numpy()
                dev = (t - t[:1]).abs().mean((1, 2, 3)).numpy() * 1e3  # deformation
                cache[e] = {
                    "loc": loc,
                    "dev": dev,
                    "ee": f["ee_pose"][:],
                    "plan": f["planned_pose"][:],
                    "s": f["stem_location_mm"][:],
                    "ic": f["in_contact"][:],
                }
        d = cache[e]
        if not (np.isfinite(d["s"][s + c + h - 1]) and d["ic"][s : s + c].all()):
            continue
        loc = d["loc"][s : s + c]
        poses = np.concatenate([d["ee"][s : s + c], d["plan"][s + c : s + c + h]])
        rel = poses - poses[c - 1]
        feats = [loc - loc[-1], [loc[-1]], rel[:, :3].ravel() * 1e3, np.degrees(rel[:, 3:]).ravel()]
        if with_image:  # how deformed the membrane is in each context frame (a force proxy)
            feats.append(d["dev"][s : s + c])
        x.append(np.concatenate(feats))
        y.append(d["s"][s + c + h - 1] - loc[-1])
    return np.asarray(x, np.float32), np.asarray(y, np.float32)


def _shift(img: torch.Tensor, dy: float) -> torch.Tensor:
    n = img.shape[0]
    theta = torch.zeros(n, 2, 3)
    theta[:, 0, 0] = theta[:, 1, 1] = 1.0
    theta[:, 1, 2] = -dy * 2.0 / img.shape[-2]
    grid = F.affine_grid(theta, list(img.shape), align_corners=False)
    return F.grid_sample(img, grid, mode="bilinear", padding_mode="zeros", align_corners=False)


R_DOT = 2  # half-width of a dot's window [px] (dots are ~6 px apart)


def _dots() -> np.ndarray:
    """(K, 2) integer (row, col) of the untouched membrane's markers inside the image: the
    renderer's own marker positions, projected (the images are the default renderer's)."""
    from strawpush.sim.tactile import TactileRenderer

    r = TactileRenderer()
    uv = r.lens.project(r.dots.positions(np.zeros(r.n_markers)))
    rc = np.round(uv[:, ::-1]).astype(int)
    size = r.style.size
    keep = (rc >= R_DOT).all(1) & (rc < size - R_DOT).all(1)
    return rc[keep]


def _windows_of(pk: np.ndarray) -> list[tuple[slice, slice]]:
    r = R_DOT
    return [(slice(max(a - r, 0), a + r + 1), slice(max(b - r, 0), b + r + 1)) for a, b in pk]


def _centroids(img: torch.Tensor, wins: list) -> np.ndarray:
    g = img.mean(0).numpy()
    yy, xx = np.mgrid[0 : g.shape[0], 0 : g.shape[1]]
    out = []
    for sr, sc in wins:
        w = g[sr, sc]
        w = np.clip(w - np.percentile(w, 40), 0, None)
        s = w.sum() + 1e-9
        out.append(((w * yy[sr, sc]).sum() / s, (w * xx[sr, sc]).sum() / s))
    return np.asarray(out)


def _brightness(img: torch.Tensor, wins: list) -> np.ndarray:
    g = img.mean(0).numpy()
    return np.asarray(
        [np.clip(g[sr, sc] - np.percentile(g[sr, sc], 20), 0, None).sum() for sr, sc in wins]
    )


def _move_dots(img: torch.Tensor, wins: list, delta: np.ndarray, gain: np.ndarray | None):
    """``img`` with each dot window sampled ``delta`` px back (and scaled by ``gain`` above a
    blurred background)."""
    import cv2

    hgt, wid = img.shape[-2:]
    flow = np.zeros((hgt, wid, 2), np.float32)
    gmap = np.ones((hgt, wid), np.float32)
    for j, (sr, sc) in enumerate(wins):
        flow[sr, sc] = delta[j]
        if gain is not None:
            gmap[sr, sc] = gain[j]
    yy, xx = np.mgrid[0:hgt, 0:wid].astype(np.float32)
    sy, sx = yy - flow[..., 0], xx - flow[..., 1]
    grid = np.stack([(sx + 0.5) / (wid / 2) - 1, (sy + 0.5) / (hgt / 2) - 1], -1)
    out = F.grid_sample(
        img[None],
        torch.from_numpy(grid)[None],
        mode="bilinear",
        padding_mode="border",
        align_corners=False,
    )[0]
    if gain is None:
        return out
    bg = torch.from_numpy(cv2.blur(img.permute(1, 2, 0).numpy().min(2), (9, 9)))[None]
    return (bg + torch.from_numpy(gmap)[None] * (out - bg)).clamp(0, 1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, nargs="+", required=True)
    ap.add_argument("--tfm", default=str(DEFAULT_TFM_WEIGHTS))
    ap.add_argument("--windows", type=int, default=500, help="test windows (evenly spread)")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    model, _, _, cfg = load_model("tfm", a.tfm)
    clm, src = load_model("clm", None).net, str(DEFAULT_CLM_WEIGHTS)
    c, h = cfg["context"], cfg["horizon"]
    ds = tfm_dataset(a.data, cfg, "test", 5)
    idx = np.unique(np.linspace(0, len(ds) - 1, min(a.windows, len(ds))).round().astype(int))
    imgs, poses, true_mm, mask, ic, eps = _windows(ds, idx, c)
    ref = _refs(ds, eps)
    past, fut = imgs[:, :c], imgs[:, c:]
    res: dict = {"clm": src, "tfm": a.tfm, "windows": int(mask.sum())}

    def clm_err(frames):
        with torch.no_grad():
            return (predict_mm(clm, frames - ref) - true_mm).abs()

    pred = rollout(model, past, poses[:, :c], poses[:, c:])
    e_true, e_pred, e_copy = clm_err(fut[:, -1]), clm_err(pred[:, -1]), clm_err(past[:, -1])
    kinds = {
        "all": mask,
        "contact through the context": mask & ic[:, :c].all(1),
        "contact starts in the context": mask & ic[:, c - 1] & ~ic[:, :c].all(1),
        "contact starts in the horizon": mask & ~ic[:, c - 1],
    }
    res["clm_error_mm_t+H"] = {
        k: {
            "n": int(m.sum()),
            "true": float(e_true[m].mean()),
            "tfm": float(e_pred[m].mean()),
            "copy_last": float(e_copy[m].mean()),
        }
        for k, m in kinds.items()
        if m.any()
    }

    # 2. the location predictability bound
    train = tfm_dataset(a.data, cfg, "train", cfg.get("stride", 4))
    res["location_bound_mm"] = {}
    for with_image in (False, True):
        xtr, ytr = _location_features(train, clm, c, h, 1, with_image)
        xte, yte = _location_features(ds, clm, c, h, 1, with_image)
        lin = np.linalg.lstsq(np.c_[xtr, np.ones(len(xtr))], ytr, rcond=None)[0]
        mu, sd = xtr.mean(0), xtr.std(0) + 1e-6
        torch.manual_seed(0)
        net = torch.nn.Sequential(
            torch.nn.Linear(xtr.shape[1], 128),
            torch.nn.ReLU(),
            torch.nn.Linear(128, 128),
            torch.nn.ReLU(),
            torch.nn.Linear(128, 1),
        )
        opt = torch.optim.Adam(net.parameters(), 1e-3, weight_decay=1e-4)
        xt, yt = torch.tensor((xtr - mu) / sd), torch.tensor(ytr)
        for _ in range(40):
            perm = torch.randperm(len(xt))
            for j in range(0, len(xt), 256):
                b = perm[j : j + 256]
                loss = (net(xt[b]).squeeze(1) - yt[b]).abs().mean()
                opt.zero_grad()
                loss.backward()
                opt.step()
        with torch.no_grad():
            mlp = net(torch.tensor((xte - mu) / sd)).squeeze(1).numpy()
        key = "readings_poses_deformation" if with_image else "readings_poses"
        res["location_bound_mm"][key] = {
            "windows_train": len(xtr),
            "windows_test": len(xte),
            "hold_last_reading": float(np.abs(yte).mean()),
            "linear": float(np.abs(np.c_[xte, np.ones(len(xte))] @ lin - yte).mean()),
            "mlp": float(np.abs(mlp - yte).mean()),
        }

    # 3. what the TFM's image channels can carry
    g0 = model.g0.detach().clone()
    gains = {}
    k = torch.arange(1, h + 1, dtype=torch.float32)
    l1_copy = (past[:, -1:] - fut).abs().mean((2, 3, 4)).mean(0)
    for alpha in (0.0, 0.3, 1.0):
        with torch.no_grad():
            model.g0.copy_(g0 + alpha * k)
        p = rollout(model, past, poses[:, :c], poses[:, c:])
        l1 = (p - fut).abs().mean((2, 3, 4)).mean(0)
        gains[str(alpha)] = {
            "l1_ratio_t+1": float(l1[0] / l1_copy[0]),
            "l1_ratio_t+H": float(l1[-1] / l1_copy[-1]),
            "clm_mm_t+H": float(clm_err(p[:, -1])[mask].mean()),
        }
    with torch.no_grad():
        model.g0.copy_(g0)
    res["gain_plus_alpha_k"] = gains
    x, r, fm = past[mask, -1], ref[mask], fut[mask, -1]
    errs, l1s = [], []
    for dy in np.linspace(-4, 4, 33):
        s = (r + _shift(x - r, float(dy))).clamp(0, 1)
        with torch.no_grad():
            errs.append((predict_mm(clm, s - r) - true_mm[mask]).abs())
        l1s.append((s - fm).abs().mean((1, 2, 3)))
    e, l1 = torch.stack(errs), torch.stack(l1s)
    best = e.argmin(0)
    res["shift_oracle"] = {
        "clm_mm_t+H": float(e.min(0).values.mean()),
        "l1_ratio_t+H": float(l1[best, torch.arange(len(x))].mean() / (x - fm).abs().mean()),
    }
    # 4. the per-dot oracle
    sel = torch.nonzero(mask).flatten().tolist()
    dots = _dots()
    res["dot_oracle"] = {"markers": len(dots)}
    l1_last = float(np.mean([(past[i, -1] - fut[i, -1]).abs().mean() for i in sel]))
    for with_gain in (False, True):
        frames, l1 = [], []
        for i in sel:
            wins = _windows_of(dots)
            delta = _centroids(fut[i, -1], wins) - _centroids(past[i, -1], wins)
            gain = None
            if with_gain:
                b0, b1 = _brightness(past[i, -1], wins), _brightness(fut[i, -1], wins)
                gain = np.clip((b1 + 1e-3) / (b0 + 1e-3), 0.5, 2.0)
            f = _move_dots(past[i, -1], wins, delta, gain)
            frames.append(f)
            l1.append(float((f - fut[i, -1]).abs().mean()))
        with torch.no_grad():
            e = (predict_mm(clm, torch.stack(frames) - ref[sel]) - true_mm[sel]).abs()
        res["dot_oracle"]["move_and_scale" if with_gain else "move"] = {
            "clm_mm_t+H": float(e.mean()),
            "l1_ratio_t+H": float(np.mean(l1) / l1_last),
        }
    res["seconds"] = time.perf_counter() - t0
    print(json.dumps(res, indent=1))
    if a.json:
        a.json.write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
