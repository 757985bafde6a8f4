"""What a model gives the trainer: its config (a :class:`~strawpush.core.config.Config`), the
:class:`TrainTask` protocol and the registry of tasks (:data:`TASKS`, :func:`get_task`).

One trainer (:func:`strawpush.models.train.train`) serves both models; each plugs in as a task
(the CLM's :class:`strawpush.models.clm_task.CLMTask`, the TFM's
:class:`strawpush.models.tfm_task.TFMTask`). A task's ``config_type`` subclasses
:class:`TrainConfig` and declares every hyper-parameter with its default and bounds; its fields
and ``_check`` bound the network's sizes (:data:`MAX_PARAMETERS`), so a config that would not fit
in memory is a one-line ConfigError before anything is allocated. The same class checks a
checkpoint's config before its model is built
(:func:`~strawpush.models.checkpoints.load_model`). The trainer works on
the config's dict (:func:`run_config`).

This module does not import torch (front ends read :data:`TASKS` and the configs without it).
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable

from strawpush.core.config import Config, check_int, setting
from strawpush.core.errors import ConfigError
from strawpush.data.schema import IMAGE_SHAPE
from strawpush.scene.finger import FingerGeometry

if TYPE_CHECKING:  # pragma: no cover
    import torch

__all__ = [
    "ACTION_DIM",
    "MAX_MINUTES",
    "MAX_PARAMETERS",
    "MAX_THREADS",
    "MAX_WORKERS",
    "POSE_DIM",
    "TASKS",
    "CLMConfig",
    "LocPredConfig",
    "TFMConfig",
    "TrainConfig",
    "TrainRuntime",
    "TrainTask",
    "check_threads",
    "get_task",
    "run_config",
    "trainer_default",
]

#: the most torch CPU threads a command may ask for (``train``, ``latency``, ``record``)
MAX_THREADS = 256
MAX_WORKERS = 256  # DataLoader worker processes
MAX_MINUTES = 7 * 24 * 60.0  # the wall-time budget of one training call: a week
#: upper bounds of the trainer's sizes
MAX_EPOCHS = 100_000
MAX_BATCH = 65_536
#: the most channels of a convolution (CLM ``channels``, TFM ``enc_channels``, ``hidden``, ...)
MAX_CHANNELS = 256
#: the most units of a dense layer (CLM ``hidden``)
MAX_HIDDEN = 4096
#: the most layers of a list of sizes (CLM ``channels`` and ``hidden``, TFM ``hidden``)
MAX_LAYERS = 4
#: the longest image side [pixels] (CLM ``image_shape``)
MAX_IMAGE_SIDE = 512
#: the most frames of a TFM ``context`` or ``horizon``
MAX_STEPS = 64
#: the largest (odd) convolution kernel of a TFM
MAX_KERNEL = 7
#: the most parameters of one network (200 MB of float32 weights)
MAX_PARAMETERS = 50_000_000
#: the TFM's pose (position and rotation vector) and action (past, planned and their change)
POSE_DIM = 6
ACTION_DIM = 3 * POSE_DIM
SCHEDULES = ("constant", "cosine")
_SPLIT = "the split's fractions (train, val, test) of each folder's episodes or samples"


def check_threads(threads: Any) -> int:
    """``threads`` (torch CPU threads) as an int in ``[1, MAX_THREADS]``, else a ConfigError
    naming ``threads``: the one rule of every command that takes a thread count."""
    return check_int("threads", threads, 1, MAX_THREADS)


@dataclass(frozen=True)
class TrainRuntime(Config):
    """Where and how long a training call runs (not part of the run's config: a resumed run may
    change them); ``strawpush train``'s ``--device``, ``--threads``, ``--workers`` and
    ``--max-minutes``."""

    SECTION: ClassVar[str] = "runtime"

    device: str = setting(
        "auto", choices=("auto", "cpu", "cuda"), doc="where torch runs (auto: CUDA when present)"
    )
    threads: int | None = setting(
        None, lo=1, hi=MAX_THREADS, doc="torch CPU threads (null: the cores, at most 8)"
    )
    workers: int = setting(0, lo=0, hi=MAX_WORKERS, doc="DataLoader worker processes")
    max_minutes: float | None = setting(
        None, lo=0.0, hi=MAX_MINUTES, lo_open=True, unit="min", doc="wall-time budget of this call"
    )


@dataclass(frozen=True)
class TrainConfig(Config):
    """The trainer's hyper-parameters, common to every task (a task's config subclasses it and
    sets its own defaults with :func:`trainer_default`)."""

    SECTION: ClassVar[str] = "train"
    #: "module:class" of the task that trains with this config (:func:`get_task`)
    TASK: ClassVar[str] = ""

    epochs: int = setting(10, lo=1, hi=MAX_EPOCHS, doc="epochs to train (raise it to go on)")
    batch: int = setting(16, lo=1, hi=MAX_BATCH, doc="samples per batch")
    lr: float = setting(1e-3, lo=0.0, lo_open=True, doc="Adam learning rate")
    patience: int = setting(
        5, hi=MAX_EPOCHS, doc="early stopping: epochs without a better validation loss; <= 0: off"
    )
    seed: int = setting(0, lo=0, doc="seed of the initialisation and shuffling")
    weight_decay: float = setting(0.0, lo=0.0, doc="Adam weight decay")
    grad_clip: float = setting(0.0, lo=0.0, doc="gradient norm clip; 0: off")
    lr_schedule: str = setting(
        "constant", choices=SCHEDULES, doc="cosine: lr decays to lr * lr_final_fraction"
    )
    lr_final_fraction: float = setting(0.05, lo=0.0, hi=1.0, doc="the cosine schedule's end")


def trainer_default(name: str, default: Any) -> Any:
    """The :class:`TrainConfig` field ``name`` (its rule and doc) with a task's own default."""
    meta = dict(TrainConfig.__dataclass_fields__[name].metadata)
    return dataclasses.field(default=default, metadata=meta)


@dataclass(frozen=True)
class CLMConfig(TrainConfig):
    """The CLM's hyper-parameters (the authors' sizes) and those of its data."""

    SECTION: ClassVar[str] = "clm"
    TASK: ClassVar[str] = "strawpush.models.clm_task:CLMTask"

    epochs: int = trainer_default("epochs", 14)
    batch: int = trainer_default("batch", 64)
    patience: int = trainer_default("patience", 4)
    lr_schedule: str = trainer_default("lr_schedule", "cosine")
    channels: tuple[int, ...] = setting(
        (8, 16), lo=1, hi=MAX_CHANNELS, doc="channels of each conv layer"
    )
    hidden: tuple[int, ...] = setting((512, 32), lo=1, hi=MAX_HIDDEN, doc="dense layer units")
    input_scale: float = setting(1.0, lo=0.0, lo_open=True, doc="gain on the difference image")
    image_shape: tuple[int, int, int] = setting(
        IMAGE_SHAPE, lo=1, hi=MAX_IMAGE_SIDE, doc="tactile image (height, width, colours)"
    )
    x_base_mm: float = setting(FingerGeometry().x_base * 1000.0, unit="mm", doc="label 0")
    x_tip_mm: float = setting(FingerGeometry().x_tip * 1000.0, unit="mm", doc="label 1")
    split_seed: int = setting(0, lo=0, doc="seed of the train/val/test split")
    fractions: tuple[float, float, float] = setting((0.8, 0.1, 0.1), lo=0.0, hi=1.0, doc=_SPLIT)
    push_stride: int = setting(
        4, lo=1, doc="every n-th in-contact push frame (60 Hz frames are near copies)"
    )
    clm_repeat: int = setting(
        10, lo=1, doc="calibration samples repeated per epoch (150 vs ~10^4 frames)"
    )
    push_labels: str = setting(
        "image",
        choices=("image", "frame"),
        doc="push frames under a sensing delay: labelled with the moment their image shows "
        "(image) or with their own row (frame, what the shipped CLM was trained on)",
    )
    noise_grey: float = setting(
        1.0, lo=0.0, unit="grey levels", doc="augmentation: Gaussian pixel noise in training"
    )

    def _check(self) -> None:
        """The layer counts, the image halvable once per conv layer, at most 4 colours and
        :data:`MAX_PARAMETERS`."""
        ch, hid, (h, w, c) = self.channels, self.hidden, self.image_shape
        _layers("clm.channels", ch, 1)
        _layers("clm.hidden", hid, 0)
        if c > 4:
            raise ConfigError(f"clm: image_shape has {c} colour channels; at most 4")
        if h % (2 ** len(ch)) or w % (2 ** len(ch)):
            raise ConfigError(f"image {h}x{w} cannot be halved {len(ch)} times")
        n_params, cin = 0, c
        for cout in ch:
            n_params += cin * cout * 9 + cout
            cin = cout
        n = cin * (h // 2 ** len(ch)) * (w // 2 ** len(ch))
        for k in [*hid, 1]:
            n_params += n * k + k
            n = k
        _parameters("clm", n_params)


@dataclass(frozen=True)
class TFMConfig(TrainConfig):
    """The TFM's hyper-parameters and those of its training and evaluation."""

    SECTION: ClassVar[str] = "tfm"
    TASK: ClassVar[str] = "strawpush.models.tfm_task:TFMTask"

    epochs: int = trainer_default("epochs", 20)
    lr: float = trainer_default("lr", 1e-4)
    lr_schedule: str = trainer_default("lr_schedule", "cosine")
    lr_final_fraction: float = trainer_default("lr_final_fraction", 0.01)
    grad_clip: float = trainer_default("grad_clip", 1.0)
    context: int = setting(5, lo=1, hi=MAX_STEPS, doc="past frames the model sees")
    horizon: int = setting(10, lo=1, hi=MAX_STEPS, doc="future frames it predicts")
    enc_channels: tuple[int, int] = setting((8, 16), lo=1, hi=MAX_CHANNELS, doc="encoder")
    hidden: tuple[int, ...] = setting((16,), lo=1, hi=MAX_CHANNELS, doc="ConvLSTM cells")
    dec_channels: tuple[int, int] = setting((16, 8), lo=1, hi=MAX_CHANNELS, doc="decoder")
    kernel: int = setting(3, lo=1, hi=MAX_KERNEL, doc="convolution kernel (odd)")
    out_scale: float = setting(
        0.02, lo=0.0, hi=1.0, lo_open=True, doc="bound of the learned residual per pixel"
    )
    skip_frames: int | None = setting(
        None,
        lo=1,
        hi=MAX_STEPS,
        doc="the decoder's change skip: the mean change over this many frames (null: the "
        "whole context)",
    )
    split_seed: int = setting(0, lo=0, doc="seed of the train/val/test split")
    fractions: tuple[float, float, float] = setting((0.8, 0.1, 0.1), lo=0.0, hi=1.0, doc=_SPLIT)
    stride: int = setting(4, lo=1, doc="window stride for training and validation")
    preload: bool = setting(True, doc="keep the split's images in memory (uint8)")
    out_lr_factor: float = setting(
        0.01, lo=0.0, doc="learning-rate factor of the residual output conv (docs/models.md)"
    )
    clm_loss_weight: float = setting(
        0.0, lo=0.0, doc="> 0: add w * |CLM(pred) - CLM(true)| at the clm_loss_steps"
    )
    clm_loss_steps: tuple[int, ...] = setting(
        (4, 9), lo=0, hi=MAX_STEPS, doc="horizon steps (0-based) of the CLM loss"
    )
    eval_stride: int = setting(5, lo=1, doc="window stride on the test split")
    eval_max_windows: int = setting(2000, lo=1, doc="the most test windows evaluated")
    eval_batch_size: int = setting(32, lo=1, doc="windows per evaluation batch")
    strip_windows: int = setting(3, lo=0, doc="windows drawn in the evaluation's strip figure")
    clm: str | None = setting(
        None, doc="CLM run folder or checkpoint of the CLM loss (null: the shipped CLM)"
    )

    def _check(self) -> None:
        """The ConvLSTM's layer count, ``skip_frames`` within the context, an odd kernel and
        :data:`MAX_PARAMETERS`."""
        _layers("tfm.hidden", self.hidden, 1)
        most = max(self.context - 1, 1)
        if self.skip_frames is not None and self.skip_frames > most:
            raise ConfigError(
                f"tfm.skip_frames must be null or in [1, max(context - 1, 1) = {most}], got "
                f"{self.skip_frames}",
                param="skip_frames",
            )
        k, enc, hid, dec = self.kernel, self.enc_channels, self.hidden, self.dec_channels
        if k % 2 == 0:
            raise ConfigError(f"TFM: kernel must be odd, got {k}")
        kk = k * k
        n = 6 * enc[0] * kk + enc[0] + enc[0] * enc[1] * kk + enc[1]
        cin = enc[1]
        for j, u in enumerate(hid):
            n += (cin + u) * 4 * u * kk + 4 * u + (ACTION_DIM * 4 * u if j == 0 else 0)
            cin = u
        n += hid[-1] * enc[1] + enc[1] + hid[-1] * dec[0] * kk + dec[0] + dec[0] * dec[1] * kk
        n += dec[1] + (dec[1] + 24) * 12 * kk + 12 + self.horizon + hid[-1] + ACTION_DIM + 1
        _parameters("TFM", n)


@dataclass(frozen=True)
class LocPredConfig(TrainConfig):
    """The location predictor's sizes and data (:mod:`strawpush.models.locpred`)."""

    SECTION: ClassVar[str] = "locpred"
    TASK: ClassVar[str] = "strawpush.models.locpred:LocPredTask"

    epochs: int = trainer_default("epochs", 60)
    batch: int = trainer_default("batch", 256)
    patience: int = trainer_default("patience", 8)
    lr_schedule: str = trainer_default("lr_schedule", "cosine")
    context: int = setting(5, lo=1, hi=MAX_STEPS, doc="past readings and poses it sees")
    horizon: int = setting(10, lo=1, hi=MAX_STEPS, doc="future frames it predicts")
    hidden: tuple[int, ...] = setting((64, 64), lo=1, hi=MAX_HIDDEN, doc="dense layer units")
    split_seed: int = setting(0, lo=0, doc="seed of the train/val/test split")
    fractions: tuple[float, float, float] = setting((0.8, 0.1, 0.1), lo=0.0, hi=1.0, doc=_SPLIT)
    stride: int = setting(1, lo=1, doc="window stride for training and validation")
    target: str = setting(
        "reading",
        choices=("truth", "reading"),
        doc="what it learns to predict: the true locations or the CLM's readings of the frames",
    )
    eval_stride: int = setting(5, lo=1, doc="every n-th test window the TFM is compared on")
    clm: str | None = setting(None, doc="CLM whose readings are the inputs (null: the shipped)")
    tfm: str | None = setting(None, doc="TFM the evaluation compares with (null: the shipped)")

    def _check(self) -> None:
        _layers("locpred.hidden", self.hidden, 0)


def _layers(key: str, v: tuple, lo: int) -> None:
    if not lo <= len(v) <= MAX_LAYERS:
        raise ConfigError(f"{key} must be a list of {lo} to {MAX_LAYERS} sizes, got {list(v)}")


def _parameters(model: str, n: int) -> None:
    if n > MAX_PARAMETERS:
        raise ConfigError(
            f"{model}: the config describes a network of {n:,} parameters; at most "
            f"{MAX_PARAMETERS:,} are allowed (smaller channels or hidden sizes)"
        )


def run_config(config: TrainConfig, model: str, data: Sequence[Path | str]) -> dict:
    """The dict the trainer, the checkpoints and ``config.json`` hold: the config's fields plus
    ``model`` and ``data`` (absolute folders); the trainer adds ``trained_on`` and the task's
    derived keys."""
    return {
        **config.to_dict(),
        "model": model,
        "data": [str(Path(d).expanduser().resolve()) for d in data],
    }


#: model name -> its config, which names its task (no torch needed: front ends build flags
#: from the configs; :func:`get_task` imports the task)
TASKS: dict[str, type[TrainConfig]] = {
    "clm": CLMConfig,
    "tfm": TFMConfig,
    "locpred": LocPredConfig,
}


@runtime_checkable
class TrainTask(Protocol):
    """What a model provides to the trainer.

    ``name`` is the checkpoint's model tag, ``model_type`` the class ``build_model(cfg)`` makes.
    ``datasets(data, cfg)`` returns the (train, val) map-style torch datasets, whose items are
    dicts of tensors (the trainer moves every tensor of a batch to the device); it is called
    before the model is built (not when a resumed run has nothing left to do) and may add
    *derived* entries to ``cfg`` (normalisation statistics of the training split) that
    ``build_model`` or ``evaluate`` need: they are saved with the run and not compared on
    resume. ``loss(model, batch, cfg)`` runs in train mode with gradients and in eval mode under
    ``no_grad`` (augmentation goes behind ``model.training``) and returns the loss and extra
    per-batch figures (floats, averaged over the epoch by batch size). ``evaluate`` computes
    every figure on the held-out **test** split of ``data``, writes its PNGs to ``out_dir``
    (when given) and returns a JSON-able dict; ``table`` is its text. ``check_data`` raises a
    DatasetError when a folder does not fit the model (before training and evaluation). An
    optional ``param_groups(model, cfg)`` gives Adam's groups (with an ``lr_factor`` each).
    """

    name: str
    model_type: type
    config_type: type[TrainConfig]

    def build_model(self, cfg: dict) -> torch.nn.Module: ...

    def datasets(self, data: list[Path], cfg: dict) -> tuple[Any, Any]: ...

    def loss(self, model: Any, batch: dict, cfg: dict) -> tuple[Any, dict[str, float]]: ...

    def evaluate(self, model: Any, data: list[Path], cfg: dict, out_dir: Path | None) -> dict: ...

    def check_data(self, data: list[Path], cfg: dict) -> None: ...

    def table(self, figures: dict) -> str: ...


def get_task(name: str) -> TrainTask:
    """The task object of model ``name`` ("clm" or "tfm"), its module imported when asked for
    (the task modules load torch and use the checkpoints, which use this registry)."""
    if name not in TASKS:
        raise ConfigError(f"model must be one of {sorted(TASKS)}, got {name!r}", param="model")
    mod_name, cls_name = TASKS[name].TASK.split(":")
    return getattr(importlib.import_module(mod_name), cls_name)()
