"""Checkpoint files: the format, atomic writes, safe loading, slim exports.

A checkpoint is a ``torch.save`` dict with the tags ``format="strawpush-checkpoint"``,
``format_version`` (:data:`CHECKPOINT_VERSION`) and ``model`` (the task name: ``"clm"`` or
``"tfm"``), the full ``config`` and the ``state_dict``. A run folder's ``last.pt`` / ``best.pt``
(:func:`strawpush.models.train.train`) add the optimizer and RNG states, the epoch and the best
validation loss (:func:`full_checkpoint`); a *slim* checkpoint (:func:`export_checkpoint`, like
the shipped weights) holds only the tags, the config and the ``state_dict``, possibly in
float16. Checkpoints hold tensors and plain JSON-like data only. The config holds
``trained_on`` (the loop delay and finger of the data, :mod:`strawpush.models.trained_on`), and
so does every slim export; weights without it are refused (:func:`read_trained_on`).

:func:`load_model` is the one door to weights at use: what a spec means (None: the shipped
file), the network, where it came from and its record.

Loading never runs code from the file: every ``torch.load`` here uses ``weights_only=True``, so a
file that holds other Python objects (a crafted pickle) is refused with a
:class:`~strawpush.core.errors.DatasetError` naming it, before anything in it runs. Every reader
goes through :func:`read_checkpoint`, which also refuses weights or a config that are not
finite numbers (NaN or inf in any tensor of the ``state_dict``, or any number of the config),
naming the file and the first such tensor or key.
"""

from __future__ import annotations

import math
import os
import pickle
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

import torch

from strawpush import __version__
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.core.files import plain, remove_temp
from strawpush.models.tasks import check_run_config, get_task
from strawpush.models.weights import exported, weights_label, weights_path

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_VERSION",
    "LoadedModel",
    "copy_parameters",
    "export_checkpoint",
    "full_checkpoint",
    "load_model",
    "read_checkpoint",
    "read_trained_on",
    "save_atomic",
]

CHECKPOINT_FORMAT = "strawpush-checkpoint"
CHECKPOINT_VERSION = 1


def save_atomic(obj: dict, path: Path) -> None:
    """``torch.save`` to a temporary file, flushed to disk and renamed: ``path`` is either the
    old file or the whole new one."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        torch.save(obj, tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as e:  # a full disk, an interrupt: no temporary file is left behind
        remove_temp(tmp)
        if isinstance(e, (OSError, RuntimeError)):  # torch's writer reports a full disk so
            why = e.strerror if isinstance(e, OSError) and e.strerror else str(e).splitlines()[0]
            raise DatasetError(f"could not write checkpoint {path}: {why}") from e
        raise


def _load_plain(path: Path) -> Any:
    """``torch.load`` of tensors and plain data only (``weights_only=True``): a file holding
    other Python objects is refused before any of it runs."""
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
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


def read_checkpoint(path: Path | str, expected_model: str | None = None) -> dict:
    """The raw checkpoint dict of ``path`` (a ``.pt`` file, or a run folder: its ``best.pt``).

    DatasetError for a missing, unreadable, unsafe or foreign file, or one without a
    ``trained_on`` record (:func:`read_trained_on`); ConfigError for a checkpoint of another
    model than ``expected_model``.
    """
    path = weights_path(expected_model or "clm", path)
    if not path.is_file():
        raise DatasetError(f"checkpoint {path} does not exist (train a model first?)")
    ck = _load_plain(path)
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
    if expected_model is not None and ck["model"] != expected_model:
        raise ConfigError(
            f"{path} holds a {ck['model']!r} model, not a {expected_model!r} one; load it as a "
            f"{ck['model']!r} model or use another checkpoint"
        )
    why = _not_finite(ck["state_dict"], ck["config"])
    if why:
        raise DatasetError(f"{path}: {why}; only finite weights and settings are loaded")
    _record(ck, path)
    return ck


def _numbers(obj: Any, at: str = "") -> Iterator[tuple[str, float]]:
    """(key path, value) of every float in a JSON-like config: ``fractions[1]``, ``a.b``."""
    if isinstance(obj, float):
        yield at, obj
    elif isinstance(obj, dict):
        for k, v in obj.items():
            yield from _numbers(v, f"{at}.{k}" if at else str(k))
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            yield from _numbers(v, f"{at}[{i}]")


def _not_finite(state: Any, cfg: Any) -> str | None:
    """The first tensor of ``state`` holding NaN or inf, or number of ``cfg`` that is one, in
    words (None: all finite)."""
    for k, v in state.items() if isinstance(state, dict) else ():
        if isinstance(v, torch.Tensor) and (v.is_floating_point() or v.is_complex()):
            bad = v[~torch.isfinite(v)]
            if bad.numel():
                what = "NaN" if torch.isnan(bad).any() else "inf"
                return f"tensor {k!r} holds {what} ({bad.numel()} of {v.numel()} values)"
    for k, x in _numbers(cfg):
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


def _record(ck: dict, path: Path) -> None:
    rec = ck["config"].get("trained_on") if isinstance(ck["config"], dict) else None
    if not isinstance(rec, dict):
        raise DatasetError(
            f"{path}: the weights do not record what they were trained under (the config's "
            "'trained_on': the loop delay and finger of their data), so they were made before "
            f"strawpush recorded it; train them again (strawpush train {ck['model']} --data ...) "
            "on data made by this strawpush"
        )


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


def _build(task: Any, cfg: dict, path: Path | str) -> torch.nn.Module:
    """``task.build_model(cfg)`` (the config checked by the task's first:
    :func:`~strawpush.models.tasks.check_run_config`); DatasetError naming the file when the
    checkpoint's config does not describe a model (a missing key, a size out of bounds)."""
    try:
        check_run_config(task, cfg)
        return task.build_model(cfg)
    except ConfigError as e:
        raise DatasetError(f"{path}: its config does not describe a model: {e}") from None
    except (KeyError, TypeError, ValueError) as e:
        what = f"lacks the key {e}" if isinstance(e, KeyError) else f"is malformed ({e})"
        raise DatasetError(f"{path}: its config {what}") from None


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
    (slim checkpoints) are cast to the model's dtype. The config's sizes are checked before
    the model is built, and the weights' shapes against it before they are loaded
    (DatasetError naming the file and the first misfit); weights without a ``trained_on``
    record are refused (:func:`read_trained_on`)."""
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
    model = _build(task, cfg, path)
    ref = model.state_dict()
    if not isinstance(ck["state_dict"], dict):
        raise DatasetError(f"{path}: its state_dict is not a dict of tensors")
    misfit = _misfit(ck["state_dict"], ref)
    if misfit is not None:
        keys = getattr(task, "size_keys", ())
        sizes = ", ".join(f"{k}={cfg.get(k)}" for k in keys)
        raise DatasetError(
            f"{path}: the weights do not fit the config: {misfit}"
            + (f" (the config says {sizes})" if sizes else "")
        )
    state = {}
    for k, v in ck["state_dict"].items():
        state[k] = v.to(ref[k].dtype) if k in ref and v.is_floating_point() else v
    model.load_state_dict(state)  # they fit: _misfit compared every name and shape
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
            p.copy_(state_dict[n].to(p.dtype))


def full_checkpoint(
    model: torch.nn.Module, opt: Any, cfg: dict, state: dict, name: str, rng: dict
) -> dict:
    """A run folder's checkpoint: tags, config, weights (CPU copies), optimizer and RNG states
    (``rng``) and the trainer's ``state`` (epoch, best validation loss, ...)."""
    return {
        "format": CHECKPOINT_FORMAT,
        "format_version": CHECKPOINT_VERSION,
        "model": name,
        "config": cfg,
        "state_dict": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
        "optimizer": opt.state_dict(),
        "rng": rng,
        "strawpush_version": __version__,
        **state,
    }


def export_checkpoint(
    src: Path | str,
    dst: Path | str,
    expected_model: str,
    half: bool = True,
    extra: dict | None = None,
) -> int:
    """Write a slim checkpoint (tags, config, ``state_dict`` - float16 when ``half`` - and
    ``extra`` fields) of ``src`` (run folder or ``.pt``) to ``dst``; returns its size in bytes.
    Optimizer and RNG states are left out: a slim checkpoint is for inference, not resuming."""
    ck = read_checkpoint(src, expected_model)
    sd: dict[str, torch.Tensor] = {
        k: (v.half() if half and v.is_floating_point() else v).clone()
        for k, v in ck["state_dict"].items()
    }
    slim = {
        "format": CHECKPOINT_FORMAT,
        "format_version": CHECKPOINT_VERSION,
        "model": ck["model"],
        "config": ck["config"],
        "state_dict": sd,
        "epoch": ck.get("epoch"),
        "best_val": ck.get("best_val"),
        "strawpush_version": ck.get("strawpush_version"),
        **(plain(extra) if extra else {}),
    }
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    save_atomic(slim, dst)
    return dst.stat().st_size
