"""The shipped weights and what a weights spec names (:func:`weights_path`).

``weights/clm_default.pt`` (the CLM), ``weights/tfm_default.pt`` (the TFM) and
``weights/locpred_default.pt`` (the location predictor) are slim
checkpoints (:func:`strawpush.models.checkpoints.export_checkpoint`); the ``.json`` beside each
holds the commands that made it, its config and its figures (docs/models.md). A folder of
exported ONNX files (``strawpush models export``) is described by its :data:`EXPORT_MANIFEST`,
which :func:`exported` checks. This module loads nothing heavy, so front ends can name the files
without importing torch.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from strawpush.core.errors import DatasetError
from strawpush.core.files import read_json

__all__ = [
    "DEFAULT_CLM_WEIGHTS",
    "DEFAULT_LOCPRED_WEIGHTS",
    "DEFAULT_TFM_WEIGHTS",
    "EXPORT_FILES",
    "EXPORT_LOCPRED",
    "EXPORT_MANIFEST",
    "WEIGHTS_DIR",
    "exported",
    "sha256_file",
    "weights_label",
    "weights_path",
]

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
#: the shipped CLM (a slim, pruned, float16 checkpoint)
DEFAULT_CLM_WEIGHTS = WEIGHTS_DIR / "clm_default.pt"
#: the shipped TFM (a slim float32 checkpoint)
DEFAULT_TFM_WEIGHTS = WEIGHTS_DIR / "tfm_default.pt"
#: the shipped location predictor (d-FPC's ``predictor=location``; a slim float32 checkpoint)
DEFAULT_LOCPRED_WEIGHTS = WEIGHTS_DIR / "locpred_default.pt"
#: what describes a folder of exported ONNX files, and the file of each weights kind in it (the
#: TFM's: the d-FPC step, which holds the CLM too)
EXPORT_MANIFEST = "models.json"
EXPORT_FILES = {"clm": "clm.onnx", "tfm": "dfpc_step.onnx"}
#: the location predictor's file in such a folder: for other runtimes, not a weights spec (d-FPC
#: runs the location predictor in numpy from its ``.pt``)
EXPORT_LOCPRED = "locpred.onnx"


def weights_path(kind: str, spec: Path | str | None) -> Path:
    """The file weights ``spec`` names for model ``kind`` ("clm" | "tfm"), the one the loader
    (:func:`~strawpush.models.checkpoints.load_model`), the benchmark's hash and the
    training-condition check read: None (or "") the shipped one, a folder of exported ONNX files
    its file of ``kind`` (:data:`EXPORT_FILES`), a run folder its ``best.pt``, anything else the
    path itself (whether it exists is the loader's to say)."""
    if not spec:
        shipped = {
            "clm": DEFAULT_CLM_WEIGHTS,
            "tfm": DEFAULT_TFM_WEIGHTS,
            "locpred": DEFAULT_LOCPRED_WEIGHTS,
        }
        if kind not in shipped:
            raise ValueError(f"only {sorted(shipped)} weights are shipped, not {kind!r}")
        return shipped[kind]
    p = Path(spec)
    if p.is_dir() and (p / EXPORT_MANIFEST).is_file() and kind in EXPORT_FILES:
        return p / EXPORT_FILES[kind]
    return p / "best.pt" if p.is_dir() else p


def sha256_file(path: Path | str) -> str:
    """The sha256 (hex) of a file's bytes."""
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def exported(path: Path | str) -> dict[str, Any]:
    """The manifest entry (:data:`EXPORT_MANIFEST` beside it) of an exported ``.onnx`` file,
    after checking the file's sha256 against it: a DatasetError naming the file when the
    manifest or its entry is missing or the file is not the one it describes."""
    path = Path(path)
    manifest = read_json(path.parent / EXPORT_MANIFEST, "export the models again")
    entry = manifest.get("files", {}).get(path.name) if isinstance(manifest, dict) else None
    if not isinstance(entry, dict):
        raise DatasetError(
            f"{path}: {path.parent / EXPORT_MANIFEST} does not describe it; export the models "
            "again (strawpush models export)"
        )
    try:
        sha = sha256_file(path)
    except OSError as e:
        raise DatasetError(f"{path}: cannot be read ({e.strerror or e})") from e
    if sha != entry.get("sha256"):
        raise DatasetError(
            f"{path}: its sha256 is not the one {EXPORT_MANIFEST} records (a changed or "
            "truncated file); export the models again (strawpush models export)"
        )
    return entry


def weights_label(path: Path | str) -> str:
    """How a message names weights: a shipped file by its name, others by their path."""
    p = Path(path)
    return p.name if p.resolve().parent == WEIGHTS_DIR else str(p)
