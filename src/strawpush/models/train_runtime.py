"""The trainer's runtime (its settings besides the model's config are
:class:`~strawpush.models.tasks.TrainRuntime`): what may change on resume, the
learning-rate schedule; device and threads, batches to the device, seeding, the RNG states a
checkpoint keeps (so a resumed run trains like an uninterrupted one) and the epoch-seeded data
loaders."""

from __future__ import annotations

import math
import random
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader

from strawpush.core.errors import ConfigError
from strawpush.core.files import plain
from strawpush.core.parallel import available_cores

__all__ = [
    "RESUMABLE_KEYS",
    "default_threads",
    "device_of",
    "epoch_lr",
    "make_loader",
    "rng_state",
    "seed_all",
    "seed_worker",
    "set_rng_state",
]


#: Config keys that may differ when a run is resumed.
RESUMABLE_KEYS = frozenset({"epochs", "patience"})


def epoch_lr(cfg: dict, epoch: int) -> float:
    """Learning rate of epoch ``epoch`` (1-based) under ``cfg``'s schedule: constant, or cosine
    ``lr * (f + (1 - f) (1 + cos(pi (e-1) / (epochs-1))) / 2)`` with ``f = lr_final_fraction``."""
    lr = float(cfg["lr"])
    if cfg["lr_schedule"] == "cosine":
        f = float(cfg["lr_final_fraction"])
        n = max(int(cfg["epochs"]) - 1, 1)
        return lr * (f + (1.0 - f) * 0.5 * (1.0 + math.cos(math.pi * min(epoch - 1, n) / n)))
    return lr


def default_threads() -> int:
    """torch CPU threads by default: the cores this process may use, at most 8."""
    return max(1, min(8, available_cores()))


def device_of(name: str) -> torch.device:
    """The torch device of ``name`` ("auto": CUDA when there is one, else the CPU)."""
    if name not in ("auto", "cpu", "cuda"):
        raise ConfigError(f"device must be auto, cpu or cuda, got {name!r}", param="device")
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device cuda: no CUDA device is available", param="device")
    return torch.device(name)


def rng_state() -> dict:
    """The torch, numpy (legacy global) and python RNG states as plain data and tensors."""
    np_state: Any = np.random.get_state()  # noqa: NPY002 - the legacy global RNG, restored
    st = {
        "torch": torch.get_rng_state(),
        "numpy": [np_state[0], np_state[1].tolist(), *[plain(x) for x in np_state[2:]]],
        "python": plain(random.getstate()),
    }
    if torch.cuda.is_available():
        st["cuda"] = torch.cuda.get_rng_state_all()
    return st


def set_rng_state(st: dict) -> None:
    """Restore the states of :func:`rng_state`."""
    torch.set_rng_state(st["torch"])
    n = st["numpy"]
    legacy: Any = (n[0], np.asarray(n[1], dtype=np.uint32), *n[2:])  # (str, keys, pos, ...)
    np.random.set_state(legacy)  # noqa: NPY002
    p = st["python"]
    random.setstate((p[0], tuple(p[1]), p[2]))
    if "cuda" in st and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(st["cuda"])


def seed_all(seed: int) -> None:
    """Seed python, numpy (legacy global) and torch."""
    random.seed(seed)
    np.random.seed(seed % 2**32)  # noqa: NPY002
    torch.manual_seed(seed)


def seed_worker(worker_id: int) -> None:  # pragma: no cover - runs in DataLoader workers
    s = torch.initial_seed() % 2**32
    np.random.seed(s)  # noqa: NPY002
    random.seed(s)


def make_loader(ds: Any, cfg: dict, workers: int, shuffle: bool, epoch: int, device: Any) -> Any:
    """The DataLoader of one epoch, its shuffling seeded by ``seed`` and ``epoch``."""
    g = torch.Generator()
    g.manual_seed(int(cfg["seed"]) * 100_003 + epoch)
    return DataLoader(
        ds,
        batch_size=int(cfg["batch"]),
        shuffle=shuffle,
        num_workers=workers,
        generator=g,
        worker_init_fn=seed_worker if workers else None,
        pin_memory=device.type == "cuda",
        drop_last=False,
    )
