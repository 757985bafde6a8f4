"""One d-FPC inference step as one ONNX Runtime graph (the ``onnxruntime`` backend).

At each control step d-FPC encodes the new tactile frame, runs the TFM's ConvLSTM over the
context window and the horizon, decodes the horizon frames its gains use and reads them - and
the current frame - with the CLM. :class:`StepGraph` is that whole step as one traceable torch
module, written the way :class:`~strawpush.models.tfm_predictor.TFMPredictor` and
:class:`~strawpush.control.perception.ContactEstimator` compute it (cached gate parts per frame,
zero-state first step, folded horizon kernel, sub-pixel decoder, pools before ReLUs), so it
gives the same numbers (tested, ~1e-5 mm); :class:`OnnxDFPCStep` exports it once and runs it
with ONNX Runtime on one thread. ONNX Runtime's CPU kernels (NCHWc convolutions, fused Gemm)
and one call per step instead of ~200 PyTorch operator calls make the step faster than the
PyTorch path (``strawpush latency`` times both; docs/models.md has measured figures).

The graph is specialised to the context length, the horizon and the decoded steps; models with
more than one ConvLSTM cell or a context below 3 frames keep the PyTorch path.

Needs ``onnxruntime`` and ``onnx`` (the exporter; both are dependencies of strawpush, imported
only when an :class:`OnnxDFPCStep` is made); without them d-FPC's ``backend="auto"`` falls back
to PyTorch.
"""

from __future__ import annotations

import importlib.util
import io
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from strawpush.core.errors import ConfigError
from strawpush.models.clm import CLMNet
from strawpush.models.tfm import POSE_DIM, TFM
from strawpush.models.tfm_predictor import TFMPredictor, gate_rollout

__all__ = [
    "INSTALL_HINT",
    "CLMmm",
    "OnnxDFPCStep",
    "StepGraph",
    "onnx_session",
    "onnxruntime_available",
    "supports",
]

INSTALL_HINT = "pip install onnxruntime onnx"


def onnxruntime_available() -> bool:
    """Whether ``onnxruntime`` and ``onnx`` can be imported (without importing them)."""
    return all(importlib.util.find_spec(m) is not None for m in ("onnxruntime", "onnx"))


def supports(predictor: TFMPredictor) -> str | None:
    """None when the step graph can run this predictor's TFM, else why not."""
    if not predictor._fast:
        return "the TFM has more than one ConvLSTM cell"
    if predictor.context < 3:
        return f"the context is {predictor.context} frames (the graph needs >= 3)"
    return None


def onnx_session(
    module: nn.Module,
    example: tuple[Tensor, ...],
    inputs: list[str],
    outputs: list[str],
    threads: int = 1,
    dynamic: dict[str, dict[int, str]] | None = None,
) -> Any:
    """``module`` traced on ``example``, exported to ONNX in memory and loaded in an ONNX
    Runtime CPU session with ``threads`` intra-op threads (sequential, all graph optimisations).
    ``dynamic``: ONNX dynamic axes (e.g. a batch dimension)."""
    import onnxruntime as ort  # optional backend: loaded only when a session is made

    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ConfigError(f"threads must be an integer >= 1, got {threads!r}")
    buf = io.BytesIO()
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # tracer warnings (unrolled loops, constants)
        torch.onnx.export(
            module.eval(),
            example,
            buf,  # type: ignore[arg-type]  # a file object is accepted
            dynamo=False,
            input_names=inputs,
            output_names=outputs,
            dynamic_axes=dynamic,
        )
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    so.log_severity_level = 3
    return ort.InferenceSession(buf.getvalue(), so, providers=["CPUExecutionProvider"])


class CLMmm(nn.Module):
    """A CLM returning millimetres (the graph ContactEstimator runs)."""

    def __init__(self, clm: CLMNet):
        super().__init__()
        self.clm = clm

    def forward(self, x: Tensor) -> Tensor:
        return self.clm.to_mm(self.clm(x))


class StepGraph(nn.Module):
    """The d-FPC inference step; see the module docstring.

    forward(gx0, gxm, x_new, x_prev, x_base, poses, ref) -> (mm, gx_new) with, for context
    ``c`` and horizon ``H``: ``gx0`` (1, 4h, 16, 16) the gate part of the window's first frame
    without its change, ``gxm`` (c-2, 4h, 16, 16) those of frames 1..c-2 with their change,
    ``x_new`` / ``x_prev`` / ``x_base`` (1, 3, 64, 64) the new frame, the one before it and
    the one the decoder's change skip starts from (:meth:`TFM.skip_base`) in [0, 1], ``poses``
    (c + H, 6) the window's measured poses and the H planned ones, ``ref`` (1, 3, 64, 64) the
    untouched reference frame; ``mm`` (1 + len(read),) the CLM's locations on the new frame
    and on the decoded horizon steps ``read``; ``gx_new`` (2, 4h, 16, 16) the new frame's gate
    parts (with, without its change) for the next steps.
    """

    wx: Tensor
    wh: Tensor
    bias: Tensor
    folded: Tensor
    bmap: Tensor
    sub_w: Tensor
    sub_b: Tensor

    def __init__(self, predictor: TFMPredictor, clm: CLMNet, read: Sequence[int]):
        super().__init__()
        why = supports(predictor)
        if why:
            raise ConfigError(f"StepGraph: {why}")
        self.tfm: TFM = predictor.model
        self.clm: CLMNet = clm
        self.context, self.horizon = predictor.context, predictor.horizon
        self.read = [int(k) for k in read]
        if not self.read or any(not 0 <= k < self.horizon for k in self.read):
            raise ConfigError(
                f"StepGraph: read must be horizon steps in 0..{self.horizon - 1}, got {read!r}"
            )
        self.hid = predictor._hid
        self.register_buffer("wx", predictor._wx.clone())
        self.register_buffer("wh", predictor._wh.clone())
        assert predictor._bias is not None
        self.register_buffer("bias", predictor._bias.detach().clone())
        self.register_buffer("folded", predictor._folded_w.contiguous().clone())
        self.register_buffer("bmap", predictor._bmap.clone())
        sub = predictor._subpixel
        self.subpixel = sub is not None
        if sub is not None:
            self.register_buffer("sub_w", sub[0].clone())
            self.register_buffer("sub_b", sub[1].clone())
        self.pad: tuple[int, ...] = predictor._pad
        #: the change skip's start (index into the window of c frames) and span
        self.base_index, self.span = self.tfm.skip_base(self.context)

    def _encode(self, x: Tensor, prev: Tensor) -> Tensor:
        """:meth:`TFM.encode` with ``MaxPool2d`` nodes instead of its strided-view max (one
        fused ONNX Runtime kernel each; the same values)."""
        m = self.tfm
        z = F.max_pool2d(F.relu(m.enc1(torch.cat([x, 10.0 * (x - prev)], 1))), 2)
        return F.max_pool2d(F.relu(m.enc2(z)), 2)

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
        lat = self._encode(torch.cat([x_new, x_new]), torch.cat([x_prev, x_new]))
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
    """Runs :class:`StepGraph` in ONNX Runtime and keeps ``predictor``'s frame cache as
    :meth:`TFMPredictor.observe` would (so the two paths can be mixed and compared).

    ``step(image, pose, plan)``: observe the new frame (uint8 (64, 64, 3), its measured pose)
    and return the CLM's locations [mm] on it and on the predicted horizon steps ``read``
    (numpy (1 + len(read),)). Needs :attr:`can_step` (``context - 1`` frames observed) and a
    reference frame (:meth:`set_reference`).
    """

    def __init__(
        self,
        predictor: TFMPredictor,
        clm: CLMNet,
        read: Sequence[int],
        threads: int = 1,
    ):
        if not onnxruntime_available():
            raise ConfigError(f"the onnxruntime backend needs onnxruntime and onnx: {INSTALL_HINT}")
        self.predictor = predictor
        self.graph = StepGraph(predictor, clm, read).eval()
        c, h = predictor.context, predictor.horizon
        nh = 4 * self.graph.hid
        ex = (
            torch.zeros(1, nh, 16, 16),
            torch.zeros(c - 2, nh, 16, 16),
            torch.zeros(1, 3, 64, 64),
            torch.zeros(1, 3, 64, 64),
            torch.zeros(1, 3, 64, 64),
            predictor.model.pose_mean.expand(c + h, POSE_DIM).clone(),
            torch.zeros(1, 3, 64, 64),
        )
        self.session = onnx_session(
            self.graph,
            ex,
            ["gx0", "gxm", "x_new", "x_prev", "x_base", "poses", "ref"],
            ["mm", "gx_new"],
            threads=threads,
        )
        self.read = list(self.graph.read)
        self._ref: np.ndarray | None = None

    @property
    def can_step(self) -> bool:
        return len(self.predictor._x) >= self.predictor.context - 1

    def set_reference(self, reference: np.ndarray) -> None:
        ref = np.asarray(reference)
        if ref.shape != (64, 64, 3) or ref.dtype != np.uint8:
            raise ConfigError(f"reference must be uint8 (64, 64, 3), got {ref.dtype} {ref.shape}")
        self._ref = np.ascontiguousarray(ref.transpose(2, 0, 1)[None], dtype=np.float32) / 255.0

    def step(self, image: np.ndarray, pose: np.ndarray, plan: np.ndarray) -> np.ndarray:
        p = self.predictor
        if self._ref is None:
            raise ConfigError("OnnxDFPCStep: set_reference() first")
        if not self.can_step:
            raise ConfigError(
                f"OnnxDFPCStep: {len(p._x)} frames observed, {p.context - 1} needed before a step"
            )
        x, pz = p._check_frame(image, pose)
        q = np.asarray(plan, dtype=np.float32)
        if q.shape != (p.horizon, POSE_DIM) or not np.all(np.isfinite(q)):
            raise ConfigError(
                f"OnnxDFPCStep: planned poses must be finite ({p.horizon}, 6), got {q.shape}"
            )
        c = p.context
        gx = p._gx[-(c - 1) :]
        poses = np.concatenate([np.concatenate([t.numpy() for t in p._poses[-(c - 1) :]]), pz, q])
        feeds = {
            "gx0": gx[0][1].numpy(),
            "gxm": np.concatenate([g[0].numpy() for g in gx[1:]]),
            "x_new": x.numpy(),
            "x_prev": p._x[-1].numpy(),
            # the window's frame base_index (the new frame is its last, c - 1)
            "x_base": p._x[self.graph.base_index - (c - 1)].numpy(),
            "poses": poses,
            "ref": self._ref,
        }
        mm, gx_new = self.session.run(None, feeds)
        g = torch.from_numpy(gx_new)
        p._push(x, torch.from_numpy(pz), None, (g[:1], g[1:]))
        return mm.astype(float)
