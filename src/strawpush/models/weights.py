"""The shipped weights and the one door to any weights: which file a weights spec means.

``weights/clm_default.pt`` (the CLM) and ``weights/tfm_default.pt`` (the TFM) are slim
checkpoints (:func:`strawpush.models.checkpoints.export_checkpoint`); the ``.json`` beside each
holds the commands that made it, its config and its figures (docs/models.md).
:func:`weights_path` is what the one loader (:func:`strawpush.models.checkpoints.load_model`),
the benchmark's hash and the training-condition check read: None means the shipped file, a run
folder its ``best.pt``, a file itself. This module loads
nothing heavy, so front ends can name the files without importing torch.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = [
    "DEFAULT_CLM_WEIGHTS",
    "DEFAULT_TFM_WEIGHTS",
    "WEIGHTS_DIR",
    "metadata",
    "weights_label",
    "weights_path",
]

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
#: the shipped CLM (a slim, pruned, float16 checkpoint)
DEFAULT_CLM_WEIGHTS = WEIGHTS_DIR / "clm_default.pt"
#: the shipped TFM (a slim float32 checkpoint)
DEFAULT_TFM_WEIGHTS = WEIGHTS_DIR / "tfm_default.pt"


def weights_path(kind: str, spec: Path | str | None) -> Path:
    """The checkpoint file weights ``spec`` names for model ``kind`` ("clm" | "tfm"): None (or
    "") the shipped one, a run folder its ``best.pt``, anything else the path itself (whether it
    exists is the loader's to say)."""
    if not spec:
        shipped = {"clm": DEFAULT_CLM_WEIGHTS, "tfm": DEFAULT_TFM_WEIGHTS}
        if kind not in shipped:
            raise ValueError(f"only 'clm' and 'tfm' weights are shipped, not {kind!r}")
        return shipped[kind]
    p = Path(spec)
    return p / "best.pt" if p.is_dir() else p


def metadata(weights: Path | str) -> dict[str, Any]:
    """The metadata written beside shipped weights (``<name>.json``: commands, config, figures)."""
    return json.loads(Path(weights).with_suffix(".json").read_text())


def weights_label(path: Path | str) -> str:
    """How a message names weights: a shipped file by its name, others by their path."""
    p = Path(path)
    return p.name if p.resolve().parent == WEIGHTS_DIR else str(p)
