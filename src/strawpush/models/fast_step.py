"""The d-FPC step at control time: the TFM and the CLM as one ONNX Runtime graph.

Each learned model runs one way in a controller: exported once to ONNX (in memory, at the
controller's construction, ~1 s, or read from ``strawpush models export``'s files) and run by
ONNX Runtime on one thread. Its CPU kernels and one call per step instead of ~200 PyTorch
operator calls make a d-FPC step ~1.5x faster than PyTorch on one core, the CLM ~2.4x
(``strawpush latency``, docs/models.md). PyTorch runs the models in training and evaluation,
and builds the graph.

:class:`StepGraph` is one step as one traceable module, specialised to the context, the horizon
and the decoded steps; :class:`OnnxDFPCStep` keeps the context window and runs it - for a step
(the new frame encoded and read, the horizon predicted and read), for a frame observed while
the controller waits (the graph's encoding part alone, its ``gx_new``) and for the prediction from
the window alone (the graph on it, its last frame as the new one). Its correctness is tested
once, the graph against the TFM's own rollout and the CLM's forward (tests/test_fast_step.py,
tests/test_onnx_files.py). It runs one-cell TFMs with a context of at least 3 frames
(:func:`supports`); d-FPC refuses others.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from strawpush.core.errors import ConfigError
from strawpush.models.clm import CLMNet
from strawpush.models.onnx_files import ort_session, step_encoder, step_onnx
from strawpush.models.tfm import POSE_DIM, TFM, ConvLSTMCell
from strawpush.models.weights import exported

__all__ = [
    "OnnxDFPCStep",
    "StepGraph",
    "gate_rollout",
    "supports",
]


def supports(tfm: TFM) -> str | None:
    """None when the step graph can run ``tfm``, else why not."""
    if len(tfm.cells) != 1:
        return f"the TFM has {len(tfm.cells)} ConvLSTM cells (the step graph runs one)"
    if tfm.context < 3:
        return f"the TFM's context is {tfm.context} frames (the step graph needs >= 3)"
    return None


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
    context frame's gate part (its latent through the ``x`` half of the kernel, + bias):
    ``first`` (1, 4h, 16, 16) the window's first frame's without its change, ``moving`` frames
    1..c-1's with theirs; ``acts`` the (c - 1 + H, 18) action vectors, ``wh`` the kernel's ``h``
    half, ``folded`` / ``bmap`` :meth:`TFM.folded_feedback`. The first step starts from the zero
    state (no convolution). Returns :meth:`TFM.horizon_states`' H hidden states and gains."""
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


class StepGraph(nn.Module):
    """One d-FPC inference step: the new tactile frame encoded, the TFM's ConvLSTM over the
    context window (cached gate parts per frame) and the ``horizon`` (default the TFM's; the
    feedback folded into one kernel), the decoded horizon steps ``read`` (sub-pixel ``dec2``)
    and the CLM on them and on the new frame (pools before ReLUs).

    ``forward(gx0, gxm, x_new, x_prev, x_base, poses, ref) -> (mm, gx_new)``: the inputs and
    outputs of ``dfpc_step.onnx``, documented in :data:`~strawpush.models.onnx_files.IO_DOCS`.
    """

    wx: Tensor
    wh: Tensor
    bias: Tensor
    folded: Tensor
    bmap: Tensor
    sub_w: Tensor
    sub_b: Tensor

    def __init__(self, tfm: TFM, clm: CLMNet, read: Sequence[int], horizon: int | None = None):
        super().__init__()
        why = supports(tfm)
        if why:
            raise ConfigError(f"StepGraph: {why}")
        self.tfm, self.clm = tfm, clm
        self.context, self.horizon = tfm.context, int(horizon or tfm.horizon)
        self.read = [int(k) for k in read]
        if not self.read or any(not 0 <= k < self.horizon for k in self.read):
            raise ConfigError(
                f"StepGraph: read must be horizon steps in 0..{self.horizon - 1}, got {read!r}"
            )
        cell = tfm.cells[0]
        assert isinstance(cell, ConvLSTMCell)
        self.hid = cell.hidden
        self.pad: tuple[int, ...] = tuple(int(v) for v in cell.conv.padding)
        e2 = tfm.feedback.out_channels
        with torch.inference_mode():
            w = cell.conv.weight
            self.register_buffer("wx", w[:, :e2].contiguous().clone())
            self.register_buffer("wh", w[:, e2:].contiguous().clone())
            assert cell.conv.bias is not None
            self.register_buffer("bias", cell.conv.bias.detach().clone())
            folded, bmap = tfm.folded_feedback()
            self.register_buffer("folded", folded.contiguous().clone())
            self.register_buffer("bmap", bmap.clone())
            self.subpixel = tfm.dec2.kernel_size == (3, 3)
            if self.subpixel:
                sub_w, sub_b = tfm.subpixel_dec2()
                self.register_buffer("sub_w", sub_w.clone())
                self.register_buffer("sub_b", sub_b.clone())
        #: the change skip's start (index into the window of c frames) and span
        self.base_index, self.span = tfm.skip_base(self.context)

    def forward(
        self,
        gx0: Tensor,
        gxm: Tensor,
        x_new: Tensor,
        x_prev: Tensor,
        x_base: Tensor,
        poses: Tensor,
        ref: Tensor,
    ) -> tuple[Tensor, Tensor]:
        m = self.tfm
        # TFM.encode of [moving, still], with MaxPool2d nodes instead of its strided-view max
        # (one fused ONNX Runtime kernel each; the same values)
        x, prev = torch.cat([x_new, x_new]), torch.cat([x_prev, x_new])
        z = F.max_pool2d(F.relu(m.enc1(torch.cat([x, 10.0 * (x - prev)], 1))), 2)
        lat = F.max_pool2d(F.relu(m.enc2(z)), 2)
        gx_new = F.conv2d(lat, self.wx, self.bias, padding=self.pad)  # [moving, still]
        acts = m.action(poses[:-1], poses[1:])  # (c - 1 + H, 18)
        moving = [*torch.split(gxm, 1, dim=0), gx_new[:1]]
        hst, gains = gate_rollout(m, gx0, moving, acts, self.wh, self.folded, self.bmap, self.pad)
        idx = self.read
        sub = (self.sub_w, self.sub_b) if self.subpixel else None
        y = m.decode(hst[idx][None], gains[idx][None], x_new, x_base, sub, self.span)[0]
        x = torch.cat([x_new, y]) - ref
        net = self.clm
        if net.input_scale != 1.0:
            x = x * net.input_scale
        for conv in (mod for mod in net.features if isinstance(mod, nn.Conv2d)):
            x = F.relu(F.max_pool2d(conv(x), 2))
        mm = net.to_mm(net.head(x).squeeze(-1))
        return mm, gx_new


class OnnxDFPCStep:
    """d-FPC's TFM + CLM at control time: the context window and :class:`StepGraph` in ONNX
    Runtime, built from ``tfm`` and ``clm`` or read from an exported file (:meth:`load`); the
    two are the same graph, run the same way. The TFM's weights only build the graph: the step
    keeps neither them nor PyTorch tensors, and every number it returns is the graph's.

    :meth:`observe` adds a frame (uint8 (64, 64, 3), its measured pose) to the window while the
    controller waits (its gate parts: the graph's ``gx_new``, computed once by the graph's
    encoding part, :func:`~strawpush.models.onnx_files.step_encoder`); :meth:`step`
    observes the new frame in the graph and returns the CLM's locations [mm] on it and on the
    horizon steps ``read`` (numpy (1 + len(read),)); :meth:`predict_mm` reads the horizon after
    the window's last frame. They need a reference frame (:meth:`set_reference`) and
    :attr:`can_step` (``context - 1`` frames observed) or :attr:`ready` (``context``).
    """

    def __init__(self, tfm: TFM, clm: CLMNet, read: Sequence[int], horizon: int | None = None):
        g = StepGraph(tfm.float().eval(), clm, read, horizon).eval()
        self._setup(step_onnx(g), g.context, g.horizon, g.read, g.base_index)

    @classmethod
    def load(cls, path: Path | str) -> OnnxDFPCStep:
        """The step of an exported ``dfpc_step.onnx`` (checked against its manifest,
        :func:`~strawpush.models.weights.exported`)."""
        exported(path)
        step = cls.__new__(cls)
        step._setup(Path(path).read_bytes())
        return step

    def _setup(self, graph: bytes, *facts: Any) -> None:
        """Sessions of the step ``graph`` and of its encoding part (:func:`step_encoder`);
        ``facts`` (context, horizon, read, base_index) are read from its metadata when not
        given."""
        self.session = ort_session(graph)
        self.encoder = ort_session(step_encoder(graph))
        if not facts:
            meta = self.session.get_modelmeta().custom_metadata_map
            facts = tuple(json.loads(meta[k]) for k in ("context", "horizon", "read", "base_index"))
        context, horizon, read, base_index = facts
        self.context, self.horizon = int(context), int(horizon)
        self.read, self.base_index = [int(k) for k in read], int(base_index)
        self._ref: np.ndarray | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the observed frames (a new push)."""
        # the last ``context`` frames (1, 3, 64, 64) in [0, 1], their poses (1, 6) and gate
        # parts (wx * latent + bias: with the frame's change, without), float32
        self._x: list[np.ndarray] = []
        self._poses: list[np.ndarray] = []
        self._gx: list[tuple[np.ndarray, np.ndarray]] = []

    @property
    def can_step(self) -> bool:
        return len(self._x) >= self.context - 1

    @property
    def ready(self) -> bool:
        """A whole context window observed (what :meth:`predict_mm` needs)."""
        return len(self._x) >= self.context

    def set_reference(self, reference: np.ndarray) -> None:
        ref = np.asarray(reference)
        if ref.shape != (64, 64, 3) or ref.dtype != np.uint8:
            raise ConfigError(f"reference must be uint8 (64, 64, 3), got {ref.dtype} {ref.shape}")
        self._ref = np.ascontiguousarray(ref.transpose(2, 0, 1)[None], dtype=np.float32) / 255.0

    def _frame(self, image: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(frame (1, 3, 64, 64) float32 in [0, 1], pose (1, 6) float32) or a ConfigError."""
        img = np.asarray(image)
        if img.shape != (64, 64, 3) or img.dtype != np.uint8:
            raise ConfigError(
                f"d-FPC: image must be uint8 (64, 64, 3), got {img.dtype} {img.shape}"
            )
        p = np.asarray(pose, dtype=np.float32)
        if p.shape != (POSE_DIM,) or not np.all(np.isfinite(p)):
            raise ConfigError(f"d-FPC: pose must be 6 finite numbers, got {pose!r}")
        x = np.ascontiguousarray(img.transpose(2, 0, 1), dtype=np.float32) / 255.0
        return x[None], p[None]

    def _push(self, x: np.ndarray, pose: np.ndarray, gx_new: np.ndarray) -> None:
        self._x.append(x)
        self._poses.append(pose)
        self._gx.append((gx_new[:1], gx_new[1:]))
        if len(self._x) > self.context:
            del self._x[0], self._poses[0], self._gx[0]

    def observe(self, image: np.ndarray, pose: np.ndarray) -> None:
        """Add a frame to the window without a step: the graph's encoding part encodes it
        (its ``gx_new``; the first frame of a push is its own predecessor)."""
        x, p = self._frame(image, pose)
        prev = self._x[-1] if self._x else x
        self._push(x, p, self.encoder.run(["gx_new"], {"x_new": x, "x_prev": prev})[0])

    def _plan(self, plan: np.ndarray) -> np.ndarray:
        q = np.asarray(plan, dtype=np.float32)
        if q.shape != (self.horizon, POSE_DIM) or not np.all(np.isfinite(q)):
            raise ConfigError(
                f"OnnxDFPCStep: planned poses must be finite ({self.horizon}, 6), got {q.shape}"
            )
        return q

    def predict_mm(self, plan: np.ndarray) -> np.ndarray:
        """The CLM's locations [mm] (len(read),) on the horizon frames ``read`` after the
        window's last frame, for the planned poses ``plan`` (H, 6): the graph run on the
        window, its last frame as the new one (what :meth:`step` on that frame read). d-FPC's
        one step a push whose frame was observed without a step (the step that fixes its
        reference location)."""
        if self._ref is None:
            raise ConfigError("OnnxDFPCStep: set_reference() first")
        if not self.ready:
            raise ConfigError(
                f"OnnxDFPCStep: {len(self._x)} frames observed, {self.context} needed"
            )
        c, q = self.context, self._plan(plan)
        feeds = self._feeds(self._x[-1], self._poses[-1], -c, -1, q)
        return self.session.run(["mm"], feeds)[0][1:].astype(float)

    def _feeds(self, x: np.ndarray, pose: np.ndarray, a: int, b: int, q: np.ndarray) -> dict:
        """The graph's inputs for the new frame ``x`` at ``pose`` after the window's frames
        ``a:b`` (the c - 1 before it) and the planned poses ``q``."""
        xs, gx = self._x[a : b or None], self._gx[a : b or None]
        return {
            "gx0": gx[0][1],
            "gxm": np.concatenate([g[0] for g in gx[1:]]),
            "x_new": x,
            "x_prev": xs[-1],
            "x_base": [*xs, x][self.base_index],  # the window of c frames' base_index
            "poses": np.concatenate([*self._poses[a : b or None], pose, q]),
            "ref": self._ref,
        }

    def step(self, image: np.ndarray, pose: np.ndarray, plan: np.ndarray) -> np.ndarray:
        """Observe ``image`` at ``pose`` and read it and the horizon frames of the planned
        poses ``plan`` (H, 6)."""
        if self._ref is None:
            raise ConfigError("OnnxDFPCStep: set_reference() first")
        c = self.context
        if not self.can_step:
            raise ConfigError(
                f"OnnxDFPCStep: {len(self._x)} frames observed, {c - 1} needed before a step"
            )
        x, pz = self._frame(image, pose)
        q = self._plan(plan)
        mm, gx_new = self.session.run(None, self._feeds(x, pz, -(c - 1), 0, q))
        self._push(x, pz, gx_new)
        return mm.astype(float)
