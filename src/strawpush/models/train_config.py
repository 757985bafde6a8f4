"""The trainer's config: the task's defaults with overrides, checked; what may change on resume;
the learning-rate schedule."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from strawpush.core.config import check_int, check_number
from strawpush.core.errors import ConfigError
from strawpush.core.files import plain
from strawpush.models.tasks import TrainTask

__all__ = [
    "MAX_BATCH",
    "MAX_EPOCHS",
    "MAX_MINUTES",
    "MAX_WORKERS",
    "REQUIRED_KEYS",
    "RESUMABLE_KEYS",
    "SCHEDULES",
    "TRAINER_DEFAULTS",
    "check_arguments",
    "coerce",
    "config_diff",
    "epoch_lr",
    "make_config",
]

#: Trainer hyper-parameters a task's default_config may leave out.
TRAINER_DEFAULTS: dict[str, Any] = {
    "weight_decay": 0.0,
    "grad_clip": 0.0,
    "lr_schedule": "constant",  # or "cosine": lr * (f + (1 - f) (1 + cos(pi (e-1) / epochs)) / 2)
    "lr_final_fraction": 0.05,  # f of the cosine schedule
}
SCHEDULES = ("constant", "cosine")
REQUIRED_KEYS = ("epochs", "batch", "lr", "patience", "seed")
#: Config keys that may differ when a run is resumed.
RESUMABLE_KEYS = frozenset({"epochs", "patience"})
#: upper bounds of the trainer's sizes and durations
MAX_EPOCHS = 100_000
MAX_BATCH = 65_536
MAX_WORKERS = 256  # DataLoader worker processes
MAX_MINUTES = 7 * 24 * 60.0  # the wall-time budget of one call: a week


def check_arguments(data: Sequence[Any], workers: Any, max_minutes: Any) -> None:
    """The trainer's arguments besides the config: at least one dataset folder, DataLoader
    ``workers`` in [0, MAX_WORKERS], ``max_minutes`` in (0, MAX_MINUTES] or None."""
    if not data:
        raise ConfigError("data: give at least one dataset folder", param="data")
    check_int("workers", workers, 0, MAX_WORKERS)
    if max_minutes is not None:
        check_number("max_minutes", max_minutes, 0.0, MAX_MINUTES, "min", lo_open=True)


def coerce(key: str, value: Any, default: Any) -> Any:
    """``value`` as the type of ``default`` (int/float/bool/str/list/None-able)."""
    if default is None or value is None:
        return value
    if isinstance(default, bool):
        if isinstance(value, bool):
            return value
        raise ConfigError(f"{key} must be true or false, got {value!r}")
    if isinstance(default, int):
        if isinstance(value, bool) or not (
            isinstance(value, int) or (isinstance(value, float) and value.is_integer())
        ):
            raise ConfigError(f"{key} must be an integer, got {value!r}")
        return int(value)
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key} must be a number, got {value!r}")
        return float(value)
    if isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key} must be a list like {json.dumps(plain(default))}")
        return list(value)
    if isinstance(default, str) and not isinstance(value, str):
        raise ConfigError(f"{key} must be a string, got {value!r}")
    return value


def make_config(
    task: TrainTask, data: Sequence[Path | str] = (), overrides: dict[str, Any] | None = None
) -> dict:
    """The task's default config with ``overrides`` applied (unknown keys and wrong types are a
    ConfigError), plus ``model`` and ``data`` (absolute folders)."""
    defaults = {**TRAINER_DEFAULTS, **plain(task.default_config())}
    missing = [k for k in REQUIRED_KEYS if k not in defaults]
    if missing:  # pragma: no cover - a task bug
        raise ConfigError(f"task {task.name!r}: default_config lacks {missing}")
    cfg = dict(defaults)
    for k, v in (overrides or {}).items():
        if k in ("model", "data"):
            raise ConfigError(f"{k!r} is not a hyper-parameter (the task and the data set it)")
        if k not in defaults:
            raise ConfigError(
                f"unknown {task.name} hyper-parameter {k!r}; known: {', '.join(sorted(defaults))}"
            )
        cfg[k] = coerce(k, plain(v), defaults[k])
    for k, hi in (("epochs", MAX_EPOCHS), ("batch", MAX_BATCH)):
        if not isinstance(cfg[k], int) or not 1 <= cfg[k] <= hi:
            raise ConfigError(f"{k} must be an integer in [1, {hi}], got {cfg[k]!r}", param=k)
    if not isinstance(cfg["patience"], int) or cfg["patience"] > MAX_EPOCHS:
        raise ConfigError(
            f"patience must be an integer <= {MAX_EPOCHS} (<= 0: off), got {cfg['patience']!r}",
            param="patience",
        )
    if not (isinstance(cfg["lr"], float) and math.isfinite(cfg["lr"]) and cfg["lr"] > 0):
        raise ConfigError(f"lr must be a positive number, got {cfg['lr']!r}", param="lr")
    if cfg["lr_schedule"] not in SCHEDULES:
        raise ConfigError(f"lr_schedule must be one of {SCHEDULES}, got {cfg['lr_schedule']!r}")
    check = getattr(task, "check_config", None)
    if callable(check):  # the model's sizes, before any data is read
        check(cfg)
    cfg["model"] = task.name
    cfg["data"] = [str(Path(d).expanduser().resolve()) for d in data]
    return cfg


def config_diff(old: dict, new: dict, ignore: frozenset = RESUMABLE_KEYS) -> list[str]:
    """Differences in the keys of ``new`` (a fresh config); keys only ``old`` has were added by
    the task's ``datasets()`` (derived values such as normalisation statistics) and are not
    compared."""
    keys = sorted(set(new) - ignore)
    return [
        f"{k}: {json.dumps(old.get(k))} -> {json.dumps(new.get(k))}"
        for k in keys
        if plain(old.get(k)) != plain(new.get(k))
    ]


def epoch_lr(cfg: dict, epoch: int) -> float:
    """Learning rate of epoch ``epoch`` (1-based) under ``cfg``'s schedule."""
    lr = float(cfg["lr"])
    if cfg.get("lr_schedule", "constant") == "cosine":
        f = float(cfg.get("lr_final_fraction", 0.05))
        n = max(int(cfg["epochs"]) - 1, 1)
        return lr * (f + (1.0 - f) * 0.5 * (1.0 + math.cos(math.pi * min(epoch - 1, n) / n)))
    return lr
