"""``strawpush models export``: the controllers' graphs, and the location predictor's, written as
``.onnx`` files, described in ``models.json`` (:data:`~strawpush.models.weights.EXPORT_MANIFEST`;
docs/models.md, "ONNX files")."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import onnx
from onnx import helper

from strawpush import __version__
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.core.files import refuse_foreign, write_atomic, write_json_atomic
from strawpush.models.checkpoints import load_model
from strawpush.models.fast_step import StepGraph
from strawpush.models.onnx_files import IO_DOCS, clm_onnx, locpred_onnx, step_onnx
from strawpush.models.weights import (
    EXPORT_FILES,
    EXPORT_LOCPRED,
    EXPORT_MANIFEST,
    sha256_file,
    weights_path,
)

__all__ = ["export_models"]


def _io(values: Any, docs: dict[str, tuple[str, str]]) -> list[dict[str, Any]]:
    """name, shape, dtype, units, meaning of a graph's inputs or outputs."""
    rows = []
    for v in values:
        t = v.type.tensor_type
        shape = [d.dim_param or d.dim_value for d in t.shape.dim]
        units, meaning = docs.get(v.name, ("", ""))
        dtype = str(helper.tensor_dtype_to_np_dtype(t.elem_type))
        rows.append(dict(name=v.name, shape=shape, dtype=dtype, units=units, meaning=meaning))
    return rows


def _entry(graph: str, data: bytes, weights: dict[str, Any], path: Path) -> dict[str, Any]:
    model, docs = onnx.load_from_string(data), IO_DOCS[graph]
    return {
        "graph": graph,
        "sha256": sha256_file(path),
        "opset": max(o.version for o in model.opset_import if o.domain in ("", "ai.onnx")),
        "inputs": _io(model.graph.input, docs),
        "outputs": _io(model.graph.output, docs),
        "metadata": {p.key: json.loads(p.value) for p in model.metadata_props},
        "weights": weights,
    }


def export_models(
    clm: Any,
    tfm: Any,
    out: Path | str,
    read: Sequence[int],
    horizon: int,
    delay_frames: int = 0,
    locpred: Any = None,
) -> dict[str, Any]:
    """Write ``out``/clm.onnx and ``out``/dfpc_step.onnx - the graphs the controllers build from
    the CLM and TFM weights specs ``clm`` / ``tfm`` (None: the shipped ones), the step for
    ``horizon`` predicted frames of which it decodes ``read`` (d-FPC's
    :meth:`~strawpush.control.dfpc.DFPCConfig.read_frames` for a loop delay of
    ``delay_frames``) -, ``out``/locpred.onnx (the location predictor of weights spec
    ``locpred`` with its features, :func:`~strawpush.models.onnx_files.locpred_onnx`) and
    ``out``/models.json describing them; returns that description."""
    out = Path(out)
    refuse_foreign(out, "out")
    if out.is_dir() and any(out.iterdir()) and not (out / EXPORT_MANIFEST).is_file():
        raise ConfigError(
            f"out {out} is a folder with other files; export into a new or empty folder or an "
            "earlier export (its files would be read in place of the weights there)",
            param="out",
        )
    specs = {"clm": clm, "tfm": tfm, "locpred": locpred}
    loaded = {k: load_model(k, s) for k, s in specs.items()}
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise DatasetError(f"could not make {out}: {e.strerror or e}") from e
    source = {
        k: {
            "source": loaded[k].source,
            "sha256": sha256_file(weights_path(k, s)),
            "trained_on": loaded[k].trained_on,
        }
        for k, s in specs.items()
    }
    clm_net = loaded["clm"].net.float().eval()
    graph = StepGraph(loaded["tfm"].net.float().eval(), clm_net, read, horizon)  # type: ignore[arg-type]
    made = {
        EXPORT_FILES["clm"]: ("clm", clm_onnx(clm_net), {"clm": source["clm"]}),
        EXPORT_FILES["tfm"]: (
            "dfpc_step",
            step_onnx(graph, delay_frames),
            {k: source[k] for k in ("clm", "tfm")},
        ),
        EXPORT_LOCPRED: (
            "locpred",
            locpred_onnx(loaded["locpred"].net.float().eval()),
            {"locpred": source["locpred"]},
        ),
    }
    files = {}
    for name, (kind, data, weights) in made.items():
        write_atomic(out / name, data)
        files[name] = _entry(kind, data, weights, out / name)
    manifest = {"format": "strawpush-onnx", "strawpush_version": __version__, "files": files}
    write_json_atomic(out / EXPORT_MANIFEST, manifest)
    return manifest
