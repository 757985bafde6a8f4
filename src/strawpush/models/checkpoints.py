"""Checkpoint files: the format, atomic writes, safe loading, slim exports, the weights door.

A checkpoint is a ``torch.save`` dict (:func:`checkpoint`) with the tags ``format`` and
``format_version`` (:data:`CHECKPOINT_VERSION`), ``model`` (the task name, ``"clm"`` or
``"tfm"``), the full ``config`` (which holds ``trained_on``, :mod:`strawpush.models.trained_on`)
and the ``state_dict``. A run folder's ``last.pt`` / ``best.pt`` add the optimizer and RNG
states and the trainer's state; a *slim* checkpoint (:func:`export_checkpoint`, like the shipped
weights) holds only the tags, the config and the ``state_dict``, possibly in float16.

:func:`load_model` is the one door to weights at use. Every reader goes through
:func:`read_checkpoint`: ``torch.load`` with ``weights_only=True`` (a file that holds other
Python objects, a crafted pickle, is refused with a DatasetError naming it before anything in
it runs), and weights or a config that are not finite numbers, or a config without its
``trained_on`` record, are refused naming the file and the first such tensor or key.
"""

from __future__ import annotations

import io
import math
import pickle
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

import torch

from strawpush.core.errors import ConfigError, DatasetError
from strawpush.core.files import plain, write_atomic
from strawpush.models.tasks import get_task
from strawpush.models.weights import exported, weights_label, weights_path

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_VERSION",
    "LoadedModel",
    "checkpoint",
    "copy_parameters",
    "export_checkpoint",
    "float_items",
    "load_model",
    "read_checkpoint",
    "read_trained_on",
    "save_atomic",
    "save_slim",
]

CHECKPOINT_FORMAT = "strawpush-checkpoint"
CHECKPOINT_VERSION = 1


def checkpoint(model: str, config: dict, state_dict: dict, **fields: Any) -> dict:
    """A checkpoint dict: the tags, ``model`` (the task name), ``config``, ``state_dict`` and
    ``fields``."""
    return {
        "format": CHECKPOINT_FORMAT,
        "format_version": CHECKPOINT_VERSION,
        "model": model,
        "config": config,
        "state_dict": state_dict,
        **fields,
    }


def save_atomic(obj: dict, path: Path) -> None:
    """``torch.save`` of ``obj`` written atomically (:func:`~strawpush.core.files.write_atomic`):
    ``path`` is either the old file or the whole new one."""
    buf = io.BytesIO()
    torch.save(obj, buf)
    write_atomic(path, buf.getvalue())


def read_checkpoint(path: Path | str, expected_model: str | None = None) -> dict:
    """The raw checkpoint dict of ``path`` (a ``.pt`` file, or a run folder: its ``best.pt``).

    DatasetError for a missing, unreadable, unsafe or foreign file, one whose weights or config
    are not finite numbers or that has no ``trained_on`` record; ConfigError for a checkpoint
    of another model than ``expected_model``.
    """
    path = weights_path(expected_model or "clm", path)
    if not path.is_file():
        raise DatasetError(f"checkpoint {path} does not exist (train a model first?)")
    try:  # tensors and plain data only: a file holding other objects is refused unrun
        ck = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        found = re.search(r"GLOBAL (\S+)", str(e))
        what = f"the Python object {found.group(1)}" if found else "data other than tensors"
        raise DatasetError(
            f"{path} is not a strawpush checkpoint: it holds {what}; only tensors and plain "
            "data are loaded, so it was refused without running anything"
        ) from e
    except Exception as e:  # torch raises many kinds for a foreign file
        raise DatasetError(
            f"{path} is not a strawpush checkpoint (cannot be loaded: {type(e).__name__}: "
            f"{str(e).splitlines()[0] if str(e) else ''})"
        ) from e
    if not isinstance(ck, dict) or ck.get("format") != CHECKPOINT_FORMAT:
        raise DatasetError(f"{path} is not a strawpush checkpoint (no '{CHECKPOINT_FORMAT}' tag)")
    if ck.get("format_version") != CHECKPOINT_VERSION:
        raise DatasetError(
            f"{path}: checkpoint format version {ck.get('format_version')} is not supported "
            f"(this strawpush reads version {CHECKPOINT_VERSION})"
        )
    for k in ("model", "config", "state_dict"):
        if k not in ck:
            raise DatasetError(f"{path}: checkpoint lacks {k!r}")
    if not isinstance(ck["state_dict"], dict):
        raise DatasetError(f"{path}: its state_dict is not a dict of tensors")
    if expected_model is not None and ck["model"] != expected_model:
        raise ConfigError(
            f"{path} holds a {ck['model']!r} model, not a {expected_model!r} one; load it as a "
            f"{ck['model']!r} model or use another checkpoint"
        )
    why = _not_finite(ck["state_dict"], ck["config"])
    if why:
        raise DatasetError(f"{path}: {why}; only finite weights and settings are loaded")
    rec = ck["config"].get("trained_on") if isinstance(ck["config"], dict) else None
    if not isinstance(rec, dict):
        raise DatasetError(
            f"{path}: the weights do not record what they were trained under (the config's "
            "'trained_on': the loop delay and finger of their data), so they were made before "
            f"strawpush recorded it; train them again (strawpush train {ck['model']} --data ...) "
            "on data made by this strawpush"
        )
    return ck


def float_items(obj: Any, at: str = "") -> Iterator[tuple[str, float]]:
    """(key path, value) of every float in JSON-like data: ``fractions[1]``, ``a.b``."""
    if isinstance(obj, float):
        yield at, obj
    elif isinstance(obj, dict):
        for k, v in obj.items():
            yield from float_items(v, f"{at}.{k}" if at else str(k))
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            yield from float_items(v, f"{at}[{i}]")


def _not_finite(state: dict, cfg: Any) -> str | None:
    """The first tensor of ``state`` holding NaN or inf, or number of ``cfg`` that is one, in
    words (None: all finite)."""
    for k, v in state.items():
        if isinstance(v, torch.Tensor) and (v.is_floating_point() or v.is_complex()):
            bad = v[~torch.isfinite(v)]
            if bad.numel():
                what = "NaN" if torch.isnan(bad).any() else "inf"
                return f"tensor {k!r} holds {what} ({bad.numel()} of {v.numel()} values)"
    for k, x in float_items(cfg):
        if not math.isfinite(x):
            return f"config key {k!r} is {x}"
    return None


def read_trained_on(kind: str, spec: Path | str | None) -> dict:
    """The ``trained_on`` record of weights ``spec`` (:func:`~strawpush.models.weights.
    weights_path`: None the shipped ``kind`` weights; :mod:`strawpush.models.trained_on`),
    read without building the model. Weights without one (made before strawpush recorded the
    loop delay and finger of the training data) are refused: a DatasetError saying how to
    make new ones. An exported ``.onnx`` file: its manifest's record."""
    path = weights_path(kind, spec)
    if path.suffix == ".onnx":  # an exported file (strawpush models export)
        return exported(path)["weights"][kind]["trained_on"]
    return read_checkpoint(path, kind)["config"]["trained_on"]


def _misfit(state: dict, ref: dict) -> str | None:
    """The first difference between a file's ``state_dict`` and the one its config's model
    has (a missing, extra or differently shaped tensor), in words; None when they fit."""
    for k, v in ref.items():
        if k not in state:
            return f"the weights lack {k}"
        got = getattr(state[k], "shape", None)
        if got is None:
            return f"{k} in the weights is not a tensor"
        if tuple(got) != tuple(v.shape):
            return f"weights for {k} are {tuple(got)} but the config makes {tuple(v.shape)}"
    extra = sorted(set(state) - set(ref))
    return f"the weights hold {extra[0]}, which the config's model has not" if extra else None


class LoadedModel(NamedTuple):
    """What :func:`load_model` gives: the network in eval mode, where it came from (as a
    message names it: a shipped file by its name, others by their path), its ``trained_on``
    record (None only for a network given as an object) and its checkpoint's config."""

    net: torch.nn.Module
    source: str
    trained_on: dict | None
    config: dict


def load_model(kind: str, spec: Any = None, device: str | torch.device = "cpu") -> LoadedModel:
    """The one door to learned weights: the ``kind`` ("clm" | "tfm") model of ``spec``.

    ``spec``: None (or "") the shipped weights, a run folder its ``best.pt``, a ``.pt`` file
    (:func:`~strawpush.models.weights.weights_path`: the file a benchmark hashes is the file
    read here), or a network of the kind's class, passed through (no record). Float16 weights
    (slim checkpoints) are cast to the model's dtype. The file is read by
    :func:`read_checkpoint`; the config's sizes are checked before the model is built, and the
    weights' shapes against it before they are loaded (DatasetError naming the file and the
    first misfit)."""
    task = get_task(kind)
    if isinstance(spec, torch.nn.Module):
        if not isinstance(spec, task.model_type):
            raise ConfigError(
                f"a {kind} model must be a {task.model_type.__name__}, got {type(spec).__name__}",
                param=kind,
            )
        return LoadedModel(spec.to(device).eval(), f"the given {kind.upper()}", None, {})
    if spec is not None and not isinstance(spec, (str, Path)):
        raise ConfigError(
            f"{kind} weights must be a run folder, a .pt file, a {kind.upper()} or None, got "
            f"{type(spec).__name__}",
            param=kind,
        )
    path = weights_path(kind, spec)
    ck = read_checkpoint(path, kind)
    cfg = dict(ck["config"])
    try:  # the config checked by the task's first (its sizes bounded; a field the file lacks
        # takes its default; the run's other keys - model, data, derived values - are not its)
        names = task.config_type.field_names()
        task.config_type.from_dict({k: v for k, v in cfg.items() if k in names})
        model = task.build_model(cfg)
    except ConfigError as e:
        raise DatasetError(f"{path}: its config does not describe a model: {e}") from None
    except (KeyError, TypeError, ValueError) as e:
        what = f"lacks the key {e}" if isinstance(e, KeyError) else f"is malformed ({e})"
        raise DatasetError(f"{path}: its config {what}") from None
    ref = model.state_dict()
    misfit = _misfit(ck["state_dict"], ref)
    if misfit is not None:
        keys = getattr(task, "size_keys", ())
        sizes = ", ".join(f"{k}={cfg.get(k)}" for k in keys)
        raise DatasetError(
            f"{path}: the weights do not fit the config: {misfit}"
            + (f" (the config says {sizes})" if sizes else "")
        )
    model.load_state_dict(ck["state_dict"])  # they fit (_misfit); copied in the model's dtype
    return LoadedModel(model.to(device).eval(), weights_label(path), cfg["trained_on"], cfg)


def copy_parameters(model: torch.nn.Module, state_dict: dict, source: Path | str) -> None:
    """Copy the parameters of ``state_dict`` (of checkpoint ``source``) into ``model`` (the same
    architecture), e.g. to fine-tune from another run. The buffers stay ``model``'s: they come
    from its config (normalisation statistics, the membrane's ends)."""
    params = dict(model.named_parameters())
    misfit = _misfit({k: v for k, v in state_dict.items() if k in params}, params)
    if misfit is not None:
        raise DatasetError(f"{source}: the weights do not fit the model: {misfit}")
    with torch.no_grad():
        for n, p in params.items():
            p.copy_(state_dict[n])


def save_slim(ck: dict, dst: Path | str, state_dict: dict, half: bool = True, **fields: Any) -> int:
    """Write a slim checkpoint of the checkpoint ``ck`` (as read) to ``dst``: its tags, config,
    ``epoch``, ``best_val`` and strawpush version, ``state_dict`` (float16 when ``half``) and
    ``fields``; returns its size in bytes. Optimizer and RNG states are left out: a slim
    checkpoint is for inference, not resuming."""
    sd = {
        k: (v.half() if half and v.is_floating_point() else v).clone()
        for k, v in state_dict.items()
    }
    keep = {k: ck.get(k) for k in ("epoch", "best_val", "strawpush_version")}
    dst = Path(dst)
    save_atomic(checkpoint(ck["model"], ck["config"], sd, **keep, **fields), dst)
    return dst.stat().st_size


def export_checkpoint(
    src: Path | str,
    dst: Path | str,
    expected_model: str,
    half: bool = True,
    extra: dict | None = None,
) -> int:
    """Write a slim checkpoint (:func:`save_slim`, with the ``extra`` fields) of ``src`` (run
    folder or ``.pt``) to ``dst``; returns its size in bytes."""
    ck = read_checkpoint(src, expected_model)
    return save_slim(ck, dst, ck["state_dict"], half, **(plain(extra) if extra else {}))
