"""The TFM online, one frame at a time (d-FPC): :class:`TFMPredictor` and the ConvLSTM loop
over cached gate parts it shares with the ONNX Runtime step (:func:`gate_rollout`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from strawpush.core.errors import ConfigError
from strawpush.models.checkpoints import load_checkpoint
from strawpush.models.tfm import POSE_DIM, TFM, ConvLSTMCell
from strawpush.models.weights import weights_label, weights_path

__all__ = ["TFMPredictor", "gate_rollout"]


def gate_rollout(
    model: TFM,
    first: Tensor,
    moving: Sequence[Tensor],
    acts: Tensor,
    wh: Tensor,
    folded: Tensor,
    bmap: Tensor,
    pad: tuple[int, ...],
) -> tuple[Tensor, Tensor]:
    """A one-cell TFM's ConvLSTM over the context window and the horizon, batch 1, from each
    context frame's part of the gate convolution (its latent through the ``x`` half of the
    kernel, + bias): ``first`` (1, 4h, 16, 16) that of the window's first frame without its
    change, ``moving`` those of frames 1..c-1 with theirs, ``acts`` the (c - 1 + H, 18) action
    vectors, ``wh`` the kernel's ``h`` half, ``folded`` / ``bmap`` the horizon steps' folded
    kernel and bias map (:meth:`TFM._folded`). The first step starts from the zero state, so it
    needs no convolution. Returns the H horizon hidden states (H, h, 16, 16) and gains (H,) -
    those of :meth:`TFM.horizon_states`. Shared by :class:`TFMPredictor` and, traced, by the
    ONNX Runtime step (:class:`~strawpush.models.fast_step.StepGraph`)."""
    c = len(moving) + 1
    h = acts.shape[0] - (c - 1)
    cell = model.cells[0]
    assert isinstance(cell, ConvLSTMCell)
    n = cell.hidden
    # the per-step fixed part of the gates: the frame's part (context) or the bias map of the
    # folded feedback (horizon), + the action's; one split, not a slice per step
    fixed = torch.cat([first, *moving, bmap.expand(h - 1, -1, -1, -1)])
    if cell.vec is not None:
        fixed = fixed + cell.vec(acts)[:, :, None, None]
    steps = torch.split(fixed, 1, dim=0)
    hs = []
    hcur = ccur = fixed.new_zeros(1)
    for t in range(c - 1 + h):
        if t == 0:
            gates = steps[0]
        elif t < c:  # context steps, and the first horizon step (the last frame's latent)
            gates = steps[t] + F.conv2d(hcur, wh, None, padding=pad)
        else:  # horizon: the hidden state fed back, folded into one kernel
            gates = steps[t] + F.conv2d(hcur, folded, None, padding=pad)
        gi, gf, go, gg = torch.split(gates, n, dim=1)
        i, o, g = torch.sigmoid(gi), torch.sigmoid(go), torch.tanh(gg)
        ccur = i * g if t == 0 else torch.sigmoid(gf) * ccur + i * g
        hcur = o * torch.tanh(ccur)
        if t >= c - 1:
            hs.append(hcur)
    hst = torch.cat(hs, 0)
    g0 = model.g0[torch.clamp(torch.arange(h), max=model.horizon - 1)]
    gains = g0 + model.gain(torch.cat([hst.mean((2, 3)), acts[c - 1 :]], 1))[:, 0]
    return hst, gains


class TFMPredictor:
    """The TFM for a controller: feed each new frame with :meth:`observe`, then :meth:`predict`
    the next frames for planned poses.

    ``tfm``: a run folder / checkpoint path, a loaded :class:`TFM`, or None for the shipped
    ``weights/tfm_default.pt``. The weights are read when the predictor is made (later changes
    to the model are not seen). Gives the same frames as
    :func:`~strawpush.models.tfm_rollout.rollout` on the last
    ``context`` frames (tested) at a fraction of its cost, because a controller feeds one new
    frame per step:

    * each observed frame is encoded once - with its change since the previous frame and with
      none (for when it is the first frame of the context window, as in training), both in
      one batch - and the frame's part of the first cell's gate convolution (its latent
      through the ``x`` half of the kernel, + bias) is kept with it;
    * the first context step starts from a zero state, so it needs no convolution at all;
      the others convolve only the hidden state (the ``h`` half of the kernel);
    * the action terms of all the steps are one matrix product; the horizon steps after the
      first use the folded kernel (:meth:`TFM._folded`), made once; the gains of all the steps
      are one linear map after the loop;
    * only the requested horizon steps are decoded, in one batch.

    Models with more than one ConvLSTM cell use the plain step (same results, slower).
    """

    def __init__(self, tfm: Any = None, context: int | None = None, threads: int | None = None):
        model: nn.Module
        #: where the weights came from (for messages) and what they were trained under
        #: (:mod:`strawpush.models.trained_on`; None: not recorded, or a model object given)
        self.source, self.trained_on = "the given TFM", None
        if isinstance(tfm, TFM):
            model, cfg = tfm, {"context": tfm.context, "horizon": tfm.horizon}
        else:
            path = weights_path("tfm", tfm)
            model, cfg = load_checkpoint(path, "tfm")
            self.source, self.trained_on = weights_label(path), cfg.get("trained_on")
        if not isinstance(model, TFM):  # pragma: no cover - get_task("tfm") builds TFM
            raise ConfigError(f"{tfm}: not a TFM")
        self.model = model.float().eval()
        self.context = int(context or cfg["context"])
        self.horizon = int(cfg["horizon"])
        if self.context < 2:
            raise ConfigError(f"TFMPredictor: context must be >= 2, got {self.context}")
        self._fast = len(self.model.cells) == 1
        if self._fast:
            cell = self.model.cells[0]
            assert isinstance(cell, ConvLSTMCell)
            with torch.inference_mode():
                e2 = self.model.feedback.out_channels
                w = cell.conv.weight
                self._wx = w[:, :e2].contiguous()
                self._wh = w[:, e2:].contiguous()
                self._bias = cell.conv.bias
                self._folded_w, self._bmap = self.model._folded()
            self._pad: tuple[int, ...] = tuple(int(v) for v in cell.conv.padding)
            self._hid = cell.hidden
        self._subpixel = None
        if self.model.dec2.kernel_size == (3, 3):
            with torch.inference_mode():
                self._subpixel = self.model.subpixel_dec2()
        self.reset()

    def reset(self) -> None:
        self._x: list[Tensor] = []  # frames (1, 3, 64, 64)
        # per frame: (latent with change, latent without), and in the fast path their gate
        # convolution parts (wx * latent + bias)
        self._lat: list[tuple[Tensor, Tensor]] = []
        self._gx: list[tuple[Tensor, Tensor]] = []
        self._poses: list[Tensor] = []

    @property
    def ready(self) -> bool:
        return len(self._x) >= self.context

    def _check_frame(self, image: np.ndarray, pose: np.ndarray) -> tuple[Tensor, np.ndarray]:
        """(frame (1, 3, 64, 64) in [0, 1], pose (1, 6) float32) or a ConfigError."""
        img = np.asarray(image)
        if img.shape != (64, 64, 3) or img.dtype != np.uint8:
            raise ConfigError(
                f"TFMPredictor: image must be uint8 (64, 64, 3), got {img.dtype} {img.shape}"
            )
        p = np.asarray(pose, dtype=np.float32)
        if p.shape != (POSE_DIM,) or not np.all(np.isfinite(p)):
            raise ConfigError(f"TFMPredictor: pose must be 6 finite numbers, got {pose!r}")
        # CHW copy of the uint8 image, then float / 255 in place (the same values as
        # img.astype(float32) / 255 and a permute)
        x = torch.from_numpy(np.ascontiguousarray(img.transpose(2, 0, 1))).float().div_(255.0)
        return x[None], p[None]

    def _push(
        self,
        x: Tensor,
        pose: Tensor,
        lat: tuple[Tensor, Tensor] | None,
        gx: tuple[Tensor, Tensor] | None,
    ) -> None:
        """Append a frame with its latents and gate parts (moving, still), keeping ``context``."""
        self._x.append(x)
        self._lat.append(lat)  # type: ignore[arg-type]  # None: made by the step graph
        if gx is not None:
            self._gx.append(gx)
        self._poses.append(pose)
        if len(self._x) > self.context:
            del self._x[0], self._lat[0], self._poses[0]
            if self._gx:
                del self._gx[0]

    def observe(self, image: np.ndarray, pose: np.ndarray) -> None:
        x, p = self._check_frame(image, pose)
        m = self.model
        with torch.inference_mode():
            if self._x:  # [moving, still] in one batch
                lat = m.encode(torch.cat([x, x]), torch.cat([self._x[-1], x]))
                moving, still = lat[:1], lat[1:]
            else:
                still = m.encode(x, x)
                moving, lat = still, still
            gx = None
            if self._fast:
                g = F.conv2d(lat, self._wx, self._bias, padding=self._pad)
                gx = (g[:1], g[-1:])
        self._push(x, torch.from_numpy(p), (moving, still), gx)

    def predict(self, planned_poses: np.ndarray, steps: Sequence[int] | None = None) -> Tensor:
        """Predicted frames (len(steps) or H, 3, 64, 64) in [0, 1] for planned poses (H, 6);
        ``steps``: the horizon steps (0-based) to decode, all by default."""
        if not self.ready:
            raise ConfigError(
                f"TFMPredictor: {len(self._x)} frames observed, {self.context} needed"
            )
        plan = torch.as_tensor(np.asarray(planned_poses, dtype=np.float32))
        if plan.ndim != 2 or plan.shape[1] != POSE_DIM or not torch.isfinite(plan).all():
            raise ConfigError(
                f"TFMPredictor: planned poses must be finite (H, 6), got {tuple(plan.shape)}"
            )
        m = self.model
        h = plan.shape[0]
        idx = list(range(h)) if steps is None else [int(k) for k in steps]
        if any(not 0 <= k < h for k in idx):
            raise ConfigError(f"TFMPredictor: steps must be in 0..{h - 1}, got {list(steps or [])}")
        c = self.context
        with torch.inference_mode():
            poses = torch.cat([*self._poses, plan], 0)  # (c + H, 6)
            acts = m.action(poses[:-1], poses[1:])  # (c - 1 + H, 18): step t's p_t, p_t+1
            if self._fast:
                hs, gs = gate_rollout(
                    m,
                    self._gx[0][1],
                    [g[0] for g in self._gx[1:c]],
                    acts,
                    self._wh,
                    self._folded_w,
                    self._bmap,
                    self._pad,
                )
                hs, gs = hs[None], gs[None]
            else:
                states = m.init_states(self._x[0])
                for t in range(c - 1):
                    lat = self._lat[t][1] if t == 0 else self._lat[t][0]
                    states = m.cell_step(lat, acts[t : t + 1], states)
                hs, gs = m.horizon_states(states, self._lat[c - 1][0], acts[None, c - 1 :])
            j, span = m.skip_base(len(self._x))
            out = m.decode(hs[:, idx], gs[:, idx], self._x[-1], self._x[j], self._subpixel, span)
        return out[0]
