"""Evaluating a trained model on the held-out test split (``strawpush evaluate clm|tfm``).

An evaluation whose figures are not all finite numbers (a model whose outputs overflow) is a
failure, not a result: :func:`evaluate_run` raises a DatasetError naming them (the CLI exits 2)
and writes no ``json_out``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import torch

from strawpush.core.errors import ConfigError, DatasetError
from strawpush.core.files import check_out_file, make_dir, refuse_inside, write_json_atomic
from strawpush.models.checkpoints import float_items, load_model
from strawpush.models.tasks import get_task
from strawpush.models.train_runtime import device_of

__all__ = ["RUN_FILES", "evaluate_run"]


#: the files of a run folder (:func:`strawpush.models.train.train`) an output may not replace
RUN_FILES = ("best.pt", "last.pt", "config.json", "history.json")


def evaluate_run(
    model_name: str,
    run: Path | str,
    data: Sequence[Path | str] | None = None,
    out_dir: Path | str | None = None,
    device: str = "auto",
    json_out: Path | str | None = None,
) -> dict:
    """Load ``run``'s best checkpoint and evaluate it on the test split of ``data`` (default:
    the run's own training data); the plots go to ``out_dir``, the figures to ``json_out``
    (when given: both checked before the evaluation, outside the data and the run's files)."""
    run = Path(run)
    check_out_file(json_out, "json")
    kept = [run / n for n in RUN_FILES] if run.is_dir() else [run]  # the run's own files
    refuse_inside(json_out, *kept, param="json")
    refuse_inside(out_dir, *kept, param="out")
    model, _, _, cfg = load_model(model_name, run, device_of(device))
    task = get_task(model_name)
    dirs = [Path(d) for d in (data if data else cfg.get("data", []))]
    if not dirs:
        raise ConfigError("data: give at least one dataset folder", param="data")
    refuse_inside(json_out, *dirs, param="json")
    refuse_inside(out_dir, *dirs, param="out")
    od = make_dir(out_dir, "out") if out_dir is not None else None
    task.check_data(dirs, cfg)
    with torch.no_grad():
        figures = task.evaluate(model, dirs, cfg, od)
    bad = [f"{k} = {v}" for k, v in float_items(figures) if not math.isfinite(v)]
    if bad:
        raise DatasetError(
            f"evaluating {run} gave figures that are not finite numbers ({', '.join(bad[:3])}"
            f"{', ...' if len(bad) > 3 else ''}): the model's outputs are not finite numbers; "
            "no --json written"
        )
    res = {"model": model_name, "run": str(run), "data": [str(d) for d in dirs], **figures}
    if json_out is not None:
        write_json_atomic(json_out, res)
    return res
