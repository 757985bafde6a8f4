"""Tactile forward model (TFM): an action-conditioned ConvLSTM video predictor.

Given the last ``context`` tactile frames with the robot poses measured at them and the
``horizon`` poses planned for the next frames, the TFM predicts the next ``horizon`` tactile
frames. It follows the authors' design, scaled down for a one-core latency budget and changed
where training on CPU needed it (docs/models.md, "TFM", has the layer table and the authors'):
a conv encoder of the frame and its change (16x16 latent), a ConvLSTM on [latent, action] whose
horizon runs in the latent space (the last hidden state, through a 1x1 conv, is the next step's
input), and a decoder per horizon step, all steps in one batch, so a controller decodes only the
steps it reads. The output is ``clamp(x + g_k * v + out_scale * tanh(...), 0, 1)`` with ``x`` the
last observed frame, ``v`` its change skip (the mean per-frame change over the last
``skip_frames`` frames), ``g_k`` a gain per step (``g0[k]`` + a linear map of the pooled hidden
state and the action) and a bounded learned residual (its conv starts at zero).

Poses are ``[x y z roll pitch yaw]`` [m, rad] in the base frame, raw; the model standardises
them with statistics stored as buffers (so in every checkpoint): ``pose_mean`` / ``pose_std``
(of the training split's ``ee_pose``) for the poses, ``delta_std`` (of the per-frame change of
``planned_pose``) for their difference - one frame's motion is ~1e-3 of the pose spread. Step
``t`` of a rollout takes the poses ``p_t``, ``p_t+1`` of ``[past_poses, planned_poses]``, so a
prediction at horizon step ``k`` depends on planned poses ``0..k`` only (causal).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from strawpush.core.errors import ConfigError
from strawpush.models.tasks import ACTION_DIM, POSE_DIM

__all__ = [
    "ACTION_DIM",
    "EXTRAPOLATION_INIT",
    "IMAGE_CHW",
    "POSE_DIM",
    "TFM",
    "ConvLSTMCell",
    "n_parameters",
]

IMAGE_CHW = (3, 64, 64)
#: initial gain of the skip path from the last frame change to the predicted residual
EXTRAPOLATION_INIT = 0.5


def _max_pool2(x: Tensor) -> Tensor:
    """2x2 max pooling, stride 2, as the max of four strided views: equal to
    ``F.max_pool2d(x, 2)``, without its indices (faster on the CPU at these sizes)."""
    return torch.maximum(
        torch.maximum(x[..., ::2, ::2], x[..., 1::2, ::2]),
        torch.maximum(x[..., ::2, 1::2], x[..., 1::2, 1::2]),
    )


class ConvLSTMCell(nn.Module):
    """ConvLSTM (Shi et al. 2015) without peepholes: one conv over ``[x, h]`` gives the gates."""

    hidden: int

    def __init__(self, cin: int, hidden: int, kernel: int = 3, vector: int = 0):
        super().__init__()
        self.hidden = hidden
        self.conv = nn.Conv2d(cin + hidden, 4 * hidden, kernel, padding=kernel // 2)
        # a vector tiled over the map and concatenated to x, seen through a 1x1 kernel: the
        # same as a linear map broadcast over the map, which is how it is computed
        self.vec = nn.Linear(vector, 4 * hidden, bias=False) if vector else None
        bias = self.conv.bias
        assert bias is not None
        with torch.no_grad():  # forget-gate bias 1: remember by default
            bias.zero_()
            bias[hidden : 2 * hidden].fill_(1.0)

    def forward(
        self, x: Tensor, state: tuple[Tensor, Tensor], v: Tensor | None = None
    ) -> tuple[Tensor, Tensor]:
        h, c = state
        gates = self.conv(torch.cat([x, h], 1))
        if self.vec is not None and v is not None:
            gates = gates + self.vec(v)[:, :, None, None]
        i, f, o, g = torch.chunk(gates, 4, dim=1)
        c = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
        return torch.sigmoid(o) * torch.tanh(c), c


class TFM(nn.Module):
    """The network; see the module docstring. Use :func:`~strawpush.models.tfm_eval.rollout` for
    predictions."""

    pose_mean: Tensor
    pose_std: Tensor
    delta_std: Tensor
    stats_set: Tensor

    def __init__(
        self,
        context: int = 5,
        horizon: int = 10,
        enc_channels: Sequence[int] = (8, 16),
        hidden: Sequence[int] = (16,),
        dec_channels: Sequence[int] = (16, 8),
        kernel: int = 3,
        out_scale: float = 0.02,
        skip_frames: int = 1,
        pose_mean: Sequence[float] | None = None,
        pose_std: Sequence[float] | None = None,
        delta_std: Sequence[float] | None = None,
    ):
        super().__init__()
        # the sizes are bounded by TFMConfig (the trainer's config and a checkpoint's)
        self.context, self.horizon, k = int(context), int(horizon), int(kernel)
        (e1, e2), hid, (d1, d2) = enc_channels, [int(u) for u in hidden], dec_channels
        self.out_scale = float(out_scale)
        #: the decoder's change skip is the mean per-frame change over this many frames
        self.skip_frames = int(skip_frames)
        p = k // 2
        # the encoder sees the frame and its change since the previous frame (x10)
        self.enc1 = nn.Conv2d(6, e1, k, padding=p)
        self.enc2 = nn.Conv2d(e1, e2, k, padding=p)
        cells, cin = [], e2
        for j, h in enumerate(hid):
            cells.append(ConvLSTMCell(cin, h, k, vector=ACTION_DIM if j == 0 else 0))
            cin = h
        self.cells = nn.ModuleList(cells)
        # horizon steps feed the last hidden state back as the next step's latent input
        self.feedback = nn.Conv2d(hid[-1], e2, 1)
        self.dec1 = nn.Conv2d(hid[-1], d1, k, padding=p)
        self.dec2 = nn.Conv2d(d1, d2, k, padding=p)
        # + the last observed image and its last change, space-to-depth (24 channels at 32x32)
        self.out = nn.Conv2d(d2 + 24, 12, k, padding=p)
        nn.init.zeros_(self.out.weight)
        assert self.out.bias is not None
        nn.init.zeros_(self.out.bias)
        # gain on the change skip per horizon step: g0[k] + a linear map of the pooled hidden
        # state and the step's action. With the last change (skip_frames 1) it starts as
        # 1 - 0.5^(k+1) ("half the last change again, and again": the first shipped model);
        # with the mean change over m > 1 frames as 0.5 (k+1), half the linear extrapolation
        # (on the new finger's data: L1 0.86-0.95x copy-last at every step, docs/models.md)
        g0 = [
            1.0 - EXTRAPOLATION_INIT ** (i + 1)
            if self.skip_frames == 1
            else EXTRAPOLATION_INIT * (i + 1)
            for i in range(self.horizon)
        ]
        self.g0 = nn.Parameter(torch.tensor(g0))
        self.gain = nn.Linear(hid[-1] + ACTION_DIM, 1)
        nn.init.zeros_(self.gain.weight)
        nn.init.zeros_(self.gain.bias)
        for name, v in (("pose_mean", pose_mean), ("pose_std", pose_std), ("delta_std", delta_std)):
            default = 0.0 if name == "pose_mean" else 1.0
            t = torch.full((POSE_DIM,), default) if v is None else torch.as_tensor(v).float()
            if t.shape != (POSE_DIM,) or not torch.isfinite(t).all():
                raise ConfigError(f"TFM: {name} must be {POSE_DIM} finite numbers, got {v!r}")
            if name != "pose_mean" and not (t > 0).all():
                raise ConfigError(f"TFM: {name} must be positive, got {v!r}")
            self.register_buffer(name, t)
        self.register_buffer("stats_set", torch.tensor(pose_mean is not None))

    # -- pieces -----------------------------------------------------------------------------
    def encode(self, x: Tensor, prev: Tensor) -> Tensor:
        """(B,3,64,64) frame and the frame before it -> (B,e2,16,16) latent."""
        z = _max_pool2(F.relu(self.enc1(torch.cat([x, 10.0 * (x - prev)], 1))))
        return _max_pool2(F.relu(self.enc2(z)))

    def action(self, pose: Tensor, nxt: Tensor) -> Tensor:
        """(B, 6), (B, 6) raw poses -> the (B, 18) standardised state+action vector."""
        return torch.cat(
            [
                (pose - self.pose_mean) / self.pose_std,
                (nxt - self.pose_mean) / self.pose_std,
                (nxt - pose) / self.delta_std,
            ],
            1,
        )

    def cell_step(
        self, inp: Tensor, a: Tensor, states: list[tuple[Tensor, Tensor]]
    ) -> list[tuple[Tensor, Tensor]]:
        """One ConvLSTM step of the chain on a latent ``inp`` and action vector ``a``."""
        out = []
        for cell, st in zip(self.cells, states, strict=True):
            st = cell(inp, st, a)
            out.append(st)
            inp = st[0]
        return out

    def init_states(self, x: Tensor) -> list[tuple[Tensor, Tensor]]:
        b, _, hgt, wid = x.shape
        out = []
        for cell in self.cells:
            assert isinstance(cell, ConvLSTMCell)
            z = x.new_zeros(b, cell.hidden, hgt // 4, wid // 4)
            out.append((z, z))
        return out

    def horizon_states(
        self, states: list[tuple[Tensor, Tensor]], latent: Tensor, actions: Tensor
    ) -> tuple[Tensor, Tensor]:
        """From the state before the last observed frame, its latent and the H actions
        (B, H, 18): the hidden states (B, H, hid, 16, 16) and gains (B, H) of the H steps."""
        hs, gs = [], []
        inp = latent
        for k in range(actions.shape[1]):
            a = actions[:, k]
            states = self.cell_step(inp, a, states)
            h = states[-1][0]
            hs.append(h)
            g0 = self.g0[min(k, self.horizon - 1)]
            gs.append(g0 + self.gain(torch.cat([h.mean((2, 3)), a], 1)).squeeze(1))
            inp = self.feedback(h)
        return torch.stack(hs, 1), torch.stack(gs, 1)

    def folded_feedback(self) -> tuple[Tensor, Tensor]:
        """For one cell: a horizon step's gates ``conv([feedback(h), h])`` are one conv of
        ``h`` (the 1x1 feedback folded into the 3x3 kernel) plus a fixed map (the feedback's
        bias through the zero-padded conv): (weight (4hid, hid, k, k), bias map). Same
        result, half the input channels (the d-FPC step's horizon,
        :mod:`~strawpush.models.fast_step`)."""
        cell = self.cells[0]
        assert isinstance(cell, ConvLSTMCell)
        conv = cell.conv
        e2 = self.feedback.out_channels
        wx, wh = conv.weight[:, :e2], conv.weight[:, e2:]
        fb = self.feedback.weight[:, :, 0, 0]  # (e2, hid)
        w = torch.einsum("ojkl,ji->oikl", wx, fb) + wh
        assert self.feedback.bias is not None
        const = self.feedback.bias.view(1, -1, 1, 1).expand(1, e2, 16, 16)
        bmap = F.conv2d(const, wx, conv.bias, padding=conv.padding)
        return w, bmap

    def subpixel_dec2(self) -> tuple[Tensor, Tensor]:
        """``dec2`` after the x2 nearest upsampling as one convolution at the low resolution
        with 4x the output channels, followed by a pixel shuffle: (weight, bias). Output pixel
        ``(2i+a, 2j+b)`` sees low-resolution rows ``i-1, i`` (a = 0: kernel rows -1 | 0+1) or
        ``i, i+1`` (a = 1: rows -1+0 | +1), the same for columns. Exact (3x3 kernels)."""
        w, bias = self.dec2.weight, self.dec2.bias
        assert bias is not None
        if w.shape[-1] != 3:
            raise ConfigError("subpixel_dec2 needs a 3x3 dec2 kernel")
        o, i = w.shape[:2]
        # (parity, low-res offset -1/0/+1, high-res kernel row -1/0/+1) membership
        m = w.new_zeros(2, 3, 3)
        m[0, 0, 0] = m[0, 1, 1] = m[0, 1, 2] = 1.0
        m[1, 1, 0] = m[1, 1, 1] = m[1, 2, 2] = 1.0
        k = torch.einsum("aru,bsv,oiuv->oabirs", m, m, w).reshape(o * 4, i, 3, 3)
        return k.contiguous(), bias.repeat_interleave(4)

    def skip_base(self, n_frames: int) -> tuple[int, int]:
        """For ``n_frames`` observed frames: (index of the frame the change skip starts
        from, the frames it spans) - ``skip_frames`` back, fewer when fewer are there."""
        j = max(n_frames - 1 - self.skip_frames, 0)
        return j, max(n_frames - 1 - j, 1)

    def decode(
        self,
        h: Tensor,
        g: Tensor,
        x: Tensor,
        base: Tensor,
        subpixel: tuple[Tensor, Tensor] | None = None,
        span: int | None = None,
    ) -> Tensor:
        """Hidden states (B, H, hid, 16, 16) and gains (B, H) of H horizon steps, the last
        observed frame ``x`` and the frame ``base`` ``span`` frames before it (default
        ``skip_frames``; 1: the frame before) -> the H predicted frames (B, H, 3, 64, 64); the
        steps are independent (decode any subset). ``subpixel``: :meth:`subpixel_dec2`'s
        weights (same result, faster)."""
        b, n = h.shape[:2]
        m = self.skip_frames if span is None else span
        d = x - base if m == 1 else (x - base) / float(m)
        y = F.relu(self.dec1(h.flatten(0, 1)))
        if subpixel is None:
            y = F.relu(self.dec2(F.interpolate(y, scale_factor=2.0, mode="nearest")))
        else:  # the same, without the upsampled copy (see :meth:`subpixel_dec2`)
            y = F.relu(F.pixel_shuffle(F.conv2d(y, *subpixel, padding=self.dec2.padding), 2))
        skip = torch.cat([F.pixel_unshuffle(x, 2), F.pixel_unshuffle(d, 2)], 1)
        # the out conv is linear in [y, skip]: its skip part is the same for every step, so
        # it is computed once per sample instead of once per step (same result)
        nd = y.shape[1]
        w = self.out.weight
        y = F.conv2d(y, w[:, :nd], self.out.bias, padding=self.out.padding)
        s = F.conv2d(skip, w[:, nd:], None, padding=self.out.padding)
        y = (y.view(b, n, *y.shape[1:]) + s[:, None]).flatten(0, 1)
        res = self.out_scale * torch.tanh(F.pixel_shuffle(y, 2))
        base = x[:, None] + g[:, :, None, None, None] * d[:, None]
        return torch.clamp(base + res.view(b, n, 3, 64, 64), 0.0, 1.0)

    # -- whole rollouts ---------------------------------------------------------------------
    def forward(self, past_images: Tensor, past_poses: Tensor, planned_poses: Tensor) -> Tensor:
        """Predicted frames (B, H, 3, 64, 64) for the H planned poses; no input checks (see
        :func:`~strawpush.models.tfm_eval.rollout`)."""
        c = past_images.shape[1]
        poses = torch.cat([past_poses, planned_poses], 1)
        states = self.init_states(past_images[:, 0])
        for t in range(c - 1):
            prev = past_images[:, max(t - 1, 0)]
            inp = self.encode(past_images[:, t], prev)
            states = self.cell_step(inp, self.action(poses[:, t], poses[:, t + 1]), states)
        x = past_images[:, c - 1]
        prev = past_images[:, c - 2] if c > 1 else x
        h = planned_poses.shape[1]
        acts = torch.stack([self.action(poses[:, c - 1 + k], poses[:, c + k]) for k in range(h)], 1)
        hs, gs = self.horizon_states(states, self.encode(x, prev), acts)
        j, span = self.skip_base(c)
        return self.decode(hs, gs, x, past_images[:, j], span=span)


def n_parameters(model: nn.Module) -> int:
    """The number of parameters of ``model``."""
    return sum(p.numel() for p in model.parameters())
