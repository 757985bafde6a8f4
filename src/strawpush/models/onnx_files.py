"""The models as ONNX graphs: built once, run in ONNX Runtime, in memory or from ``.onnx`` files.

One path makes every control-time graph (:func:`graph_bytes`): a module traced on its example
inputs, exported to ONNX with named inputs and outputs, each documented in the file (from
:data:`IO_DOCS`) and the graph's facts in its metadata. A controller runs those bytes in an ONNX
Runtime CPU session (:func:`ort_session`), from memory or from the file
:func:`~strawpush.models.onnx_export.export_models` wrote from the same bytes: ``clm.onnx``
(:func:`clm_onnx`, run by :class:`~strawpush.control.perception.ContactEstimator`) and
``dfpc_step.onnx`` (:func:`step_onnx`, run by :class:`~strawpush.models.fast_step.OnnxDFPCStep`,
which runs its encoding part alone for a frame observed without a step: :func:`step_encoder`).
The location predictor's graph (``locpred.onnx``, :func:`locpred_onnx`) is written for other
runtimes only: d-FPC runs that predictor in numpy
(:class:`~strawpush.control.predictors.LocationPredictor`). docs/models.md ("ONNX files") has
the table.
"""

from __future__ import annotations

import io
import json
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from strawpush import __version__

__all__ = [
    "IO_DOCS",
    "clm_onnx",
    "graph_bytes",
    "locpred_onnx",
    "ort_session",
    "step_encoder",
    "step_onnx",
]

#: what each graph's inputs and outputs hold: (units, meaning) by graph and name; ``c`` is the
#: TFM's (or the location predictor's) context, ``H`` the horizon, ``h`` its hidden channels,
#: ``R`` the number of decoded horizon frames (``read``)
IO_DOCS: dict[str, dict[str, tuple[str, str]]] = {
    "clm": {
        "x": ("1", "difference images (tactile - reference) / 255 in [-1, 1], NCHW, BGR"),
        "mm": ("mm", "the CLM's contact location along the finger, from the lens"),
    },
    "dfpc_step": {
        "gx0": (
            "1",
            "gate part (the x half of the ConvLSTM kernel + bias) of the window's "
            "first frame, without its change",
        ),
        "gxm": ("1", "the gate parts of window frames 1..c-2, with their change"),
        "x_new": ("1", "the new tactile frame / 255 in [0, 1], NCHW, BGR"),
        "x_prev": ("1", "the frame before it / 255 in [0, 1]"),
        "x_base": ("1", "the window frame the decoder's change skip starts from / 255 in [0, 1]"),
        "poses": (
            "m, rad",
            "the window's measured end-effector poses (x, y, z, roll, pitch, "
            "yaw: c - 1 before the new frame's, then its) and the H planned ones",
        ),
        "ref": ("1", "the untouched reference frame / 255 in [0, 1]"),
        "mm": (
            "mm",
            "the CLM's locations on the new frame, then on the R decoded horizon frames read",
        ),
        "gx_new": ("1", "the new frame's gate parts (with, without its change) for the next steps"),
    },
    "locpred": {
        "loc": ("mm", "the CLM's readings of the last c frames, oldest first"),
        "past": ("m, rad", "the measured end-effector poses (x, y, z, roll, pitch, yaw) of them"),
        "plan": ("m, rad", "the H planned end-effector poses of the next frames"),
        "mm": ("mm", "the predicted stem locations at the H next frames, from the lens"),
    },
}


def ort_session(model: bytes | Path, threads: int = 1) -> Any:
    """An ONNX Runtime CPU session of ``model`` (the graph's bytes or an ``.onnx`` file) with
    ``threads`` intra-op threads (sequential, all graph optimisations)."""
    import onnxruntime as ort  # heavy: loaded only when a session is made

    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    so.log_severity_level = 3
    src = str(model) if isinstance(model, Path) else model
    return ort.InferenceSession(src, so, providers=["CPUExecutionProvider"])


def graph_bytes(
    module: Any,
    example: tuple[Any, ...],
    inputs: Sequence[str],
    outputs: Sequence[str],
    dynamic: dict[str, dict[int, str]] | None = None,
    graph: str = "",
    meta: dict[str, Any] | None = None,
) -> bytes:
    """``module`` traced on ``example`` and exported to ONNX (its inputs and outputs named
    ``inputs`` / ``outputs``, documented from :data:`IO_DOCS` of ``graph``, ``meta`` as
    metadata strings). ``dynamic``: ONNX dynamic axes (e.g. a batch dimension)."""
    import onnx  # heavy: loaded only when a graph is made
    import torch  # heavy: loaded only when a graph is made

    buf = io.BytesIO()
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # tracer warnings (unrolled loops, constants)
        torch.onnx.export(
            module.eval(),
            example,
            buf,  # type: ignore[arg-type]  # a file object is accepted
            dynamo=False,
            input_names=list(inputs),
            output_names=list(outputs),
            dynamic_axes=dynamic,
        )
    model = onnx.load_from_string(buf.getvalue())
    docs = IO_DOCS.get(graph, {})
    for v in [*model.graph.input, *model.graph.output]:
        units, meaning = docs.get(v.name, ("", ""))
        v.doc_string = f"{meaning} [{units}]" if meaning else ""
    for k, val in (meta or {}).items():
        model.metadata_props.add(key=k, value=str(val))
    model.producer_name, model.producer_version = "strawpush", __version__
    return bytes(model.SerializeToString())


def clm_onnx(net: Any) -> bytes:
    """The graph :class:`~strawpush.control.perception.ContactEstimator` runs (``clm.onnx``):
    :class:`~strawpush.models.clm.CLMmm` of the CLM ``net``, input ``x`` (N, 3, 64, 64)
    difference images, output ``mm`` (N,)."""
    import torch  # heavy: loaded only when a graph is made

    from strawpush.models.clm import CLMmm  # loads torch

    h, w, c = net.image_shape
    example = (torch.zeros(2, c, h, w),)
    return graph_bytes(CLMmm(net), example, ["x"], ["mm"], {"x": {0: "n"}}, "clm")


def step_onnx(graph: Any, delay_frames: int = 0) -> bytes:
    """The d-FPC step ``graph`` (a :class:`~strawpush.models.fast_step.StepGraph`) in ONNX
    (``dfpc_step.onnx``; inputs and outputs named as in its ``forward``), its metadata the
    context, the horizon, the frames ``read``, ``base_index`` and the loop delay [frames] it
    was made for (JSON values)."""
    import torch  # heavy: loaded only when a graph is made

    c, h, nh = graph.context, graph.horizon, 4 * graph.hid
    frames = [torch.zeros(1, 3, 64, 64) for _ in range(4)]  # x_new, x_prev, x_base, ref
    poses = graph.tfm.pose_mean.expand(c + h, graph.tfm.pose_mean.shape[-1]).clone()
    gates = (torch.zeros(1, nh, 16, 16), torch.zeros(c - 2, nh, 16, 16))
    ex = (*gates, *frames[:3], poses, frames[3])
    meta = dict(context=c, horizon=h, read=graph.read, base_index=graph.base_index)
    meta["delay_frames"] = int(delay_frames)
    meta_json = {k: json.dumps(v) for k, v in meta.items()}
    inputs = list(IO_DOCS["dfpc_step"])[:7]
    return graph_bytes(graph, ex, inputs, ["mm", "gx_new"], None, "dfpc_step", meta_json)


def step_encoder(step: bytes) -> bytes:
    """The part of a d-FPC step graph (``dfpc_step.onnx``'s bytes) that encodes a frame: the
    nodes from ``x_new`` and ``x_prev`` to ``gx_new``, with the step's own weights (the same
    kernels, the same numbers). An ONNX Runtime inference session runs every node of a graph
    whatever outputs are asked for, so the encoding alone needs its own graph."""
    import onnx  # heavy: loaded only when a graph is made
    import onnx.utils  # heavy: loaded only when a graph is made

    model = onnx.utils.Extractor(onnx.load_from_string(step))
    return bytes(model.extract_model(["x_new", "x_prev"], ["gx_new"]).SerializeToString())


def locpred_onnx(net: Any) -> bytes:
    """The location predictor ``net`` (a :class:`~strawpush.models.locpred.LocPredNet`) with
    its features as one graph (``locpred.onnx``,
    :class:`~strawpush.models.locpred.LocPredStep`): inputs ``loc`` (n, c), ``past`` (n, c, 6),
    ``plan`` (n, H, 6), output ``mm`` (n, H); its metadata the context and the horizon."""
    import torch  # heavy: loaded only when a graph is made

    from strawpush.models.locpred import LocPredStep  # loads torch

    c, h = net.context, net.horizon
    ex = (torch.zeros(2, c), torch.zeros(2, c, 6), torch.zeros(2, h, 6))
    names = list(IO_DOCS["locpred"])
    batch = {k: {0: "n"} for k in names}
    meta = {"context": json.dumps(c), "horizon": json.dumps(h)}
    return graph_bytes(LocPredStep(net), ex, names[:3], names[3:], batch, "locpred", meta)
