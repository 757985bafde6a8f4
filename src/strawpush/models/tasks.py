"""What a model gives the trainer: the :class:`TrainTask` protocol and the registry of tasks.

One trainer (:func:`strawpush.models.train.train`) serves both models. A model plugs in as a
*task*, an object with this interface (the CLM's is :class:`strawpush.models.clm_task.CLMTask`,
the TFM's :class:`strawpush.models.tfm_task.TFMTask`; :func:`get_task` imports them by name)::

    class TrainTask(Protocol):
        name: str                                   # "clm" | "tfm": the checkpoint's model tag
        model_type: type[torch.nn.Module]           # the class build_model makes
        def default_config(self) -> dict            # every hyper-parameter, JSON-able
        def build_model(self, cfg: dict) -> torch.nn.Module
        def datasets(self, data: list[Path], cfg: dict) -> tuple[Dataset, Dataset]  # train, val
        def loss(self, model, batch: dict, cfg: dict) -> tuple[Tensor, dict[str, float]]
        def evaluate(self, model, data: list[Path], cfg: dict, out_dir: Path | None) -> dict
        def check_data(self, data: list[Path], cfg: dict) -> None   # DatasetError on mismatch

    optional:
        def table(self, figures: dict) -> str       # the text `strawpush evaluate` prints
        def param_groups(self, model, cfg) -> list[dict]  # optional: Adam groups, "lr_factor"
        def check_config(self, cfg: dict) -> None   # the model's sizes in their bounds

Contract:

* ``default_config()`` must hold the trainer's keys ``epochs, batch, lr, patience, seed`` (and
  may hold ``weight_decay``, ``grad_clip``; missing ones get
  :data:`~strawpush.models.train_config.TRAINER_DEFAULTS`) plus every model/data
  hyper-parameter. The trainer's ``overrides`` may only change keys that are there (and must
  match the default's type). The trainer adds ``data`` (the absolute dataset folders) and
  ``model`` (the task name).
* ``datasets()`` returns map-style torch datasets whose items are dicts of tensors (the default
  collate stacks them); the trainer moves every tensor of a batch to the device. It may add
  *derived* entries to ``cfg`` (e.g. normalisation statistics of the training split) that
  ``build_model`` or ``evaluate`` need later: they are saved in ``config.json`` and in the
  checkpoints (so :func:`~strawpush.models.checkpoints.load_model` sees them) and are not
  compared on resume. It is called before the model is built; it is not called when a resumed
  run has nothing left to do.
* ``loss()`` is called in train mode (with gradients) and in eval mode under ``no_grad`` for
  validation; augmentation belongs in ``loss`` behind ``model.training``. The second return
  value holds extra per-batch figures (floats), averaged over the epoch (weighted by batch
  size, the batch size being the first dimension of the first tensor in the batch).
* ``evaluate()`` computes every figure on the held-out **test** split of ``data`` (the split
  defined by ``cfg``, so it is the one training never saw), writes its PNGs to ``out_dir``
  (when given) and returns a JSON-able dict.
* ``check_data()`` raises :class:`~strawpush.core.errors.DatasetError` when a folder's kind,
  schema or image size does not fit the model (called before training and before evaluation).

This module does not import torch (front ends read :data:`TASKS` without loading it).
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from strawpush.core.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    import torch

__all__ = ["TASKS", "TrainTask", "get_task"]

#: model name -> "module:class" of its task
TASKS = {"clm": "strawpush.models.clm_task:CLMTask", "tfm": "strawpush.models.tfm_task:TFMTask"}


@runtime_checkable
class TrainTask(Protocol):
    """What a model provides to the trainer; see the module docstring for the contract."""

    name: str
    model_type: type

    def default_config(self) -> dict: ...

    def build_model(self, cfg: dict) -> torch.nn.Module: ...

    def datasets(self, data: list[Path], cfg: dict) -> tuple[Any, Any]: ...

    def loss(self, model: Any, batch: dict, cfg: dict) -> tuple[Any, dict[str, float]]: ...

    def evaluate(self, model: Any, data: list[Path], cfg: dict, out_dir: Path | None) -> dict: ...

    def check_data(self, data: list[Path], cfg: dict) -> None: ...


def get_task(name: str) -> TrainTask:
    """The task object of model ``name`` ("clm" or "tfm"). Imported by name when asked for: the
    task modules load torch and use the checkpoints, which use this registry."""
    if name not in TASKS:
        raise ConfigError(f"model must be one of {sorted(TASKS)}, got {name!r}", param="model")
    mod_name, cls_name = TASKS[name].split(":")
    try:
        mod = importlib.import_module(mod_name)
        cls = getattr(mod, cls_name)
    except ImportError as e:
        if getattr(e, "name", None) == "torch":
            raise ConfigError(
                "torch is needed to train or evaluate models: pip install torch==2.13.0"
            ) from e
        raise ConfigError(f"model {name!r} is not available ({mod_name}: {e})") from e
    except AttributeError as e:
        raise ConfigError(f"model {name!r} is not available ({mod_name} has no {cls_name})") from e
    return cls()
