"""The one training loop for the learned models (``strawpush train clm|tfm``).

:func:`train` trains a :class:`~strawpush.models.tasks.TrainTask` (the CLM's or the TFM's) into
a run folder: ``last.pt`` (the state after the latest finished epoch: model, optimizer, trainer
state, RNG states, config) and ``best.pt`` (the epoch with the lowest validation loss), each
written atomically (:mod:`strawpush.models.checkpoints`); ``config.json`` (the run config,
:func:`~strawpush.models.tasks.run_config`, with ``trained_on``:
:mod:`strawpush.models.trained_on`) and ``history.json`` (one record per epoch, and why it
stopped). Calling it again on the same folder resumes from ``last.pt`` and trains like an
uninterrupted run (epoch ``e`` shuffles with a generator seeded by ``seed`` and ``e``; the RNG
states are restored); only :data:`~strawpush.models.train_runtime.RESUMABLE_KEYS` may change.
docs/models.md, "The trainer", has the whole contract.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from strawpush import __version__
from strawpush.core import files
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.core.files import config_diff, make_dir, plain, refuse_inside, write_json_atomic
from strawpush.models.checkpoints import checkpoint, copy_parameters, read_checkpoint, save_atomic
from strawpush.models.tasks import TrainConfig, TrainRuntime, TrainTask, run_config
from strawpush.models.train_runtime import (
    RESUMABLE_KEYS,
    default_threads,
    device_of,
    epoch_lr,
    make_loader,
    rng_state,
    seed_all,
    set_rng_state,
)
from strawpush.models.trained_on import training_conditions

__all__ = ["train"]


@dataclass
class _Run:
    """A run being trained: what every epoch needs."""

    task: TrainTask
    cfg: dict
    out: Path
    device: torch.device
    model: torch.nn.Module
    opt: torch.optim.Optimizer
    train_ds: Any
    val_ds: Any
    derived: list[str]
    state: dict[str, Any]
    history: dict[str, Any]


def _pass(run: _Run, epoch: int, training: bool, desc: str, workers: int, progress: bool) -> dict:
    """One pass of epoch ``epoch`` over the training (``training``: and train) or the validation
    split. Returns the batch-size-weighted means of the loss (``loss``) and the task's figures."""
    model, cfg, opt = run.model, run.cfg, run.opt if training else None
    ds = run.train_ds if training else run.val_ds
    model.train(training)
    sums: dict[str, float] = {}
    n_total = 0
    loader = make_loader(ds, cfg, workers, training, epoch, run.device)
    bar = tqdm(loader, desc=desc, leave=False, disable=not progress, dynamic_ncols=True)
    clip = float(cfg["grad_clip"])
    with torch.set_grad_enabled(training):
        for batch in bar:
            # a batch: a dict of tensors (the contract of TrainTask.datasets), to the device
            batch = {k: v.to(run.device, non_blocking=True) for k, v in batch.items()}
            n = len(next(iter(batch.values())))
            loss, figs = run.task.loss(model, batch, cfg)
            if not torch.isfinite(loss):
                raise ConfigError(
                    f"{desc}: the loss became {loss.item()} (diverged); lower lr or check the data",
                    param="lr",
                )
            if opt is not None:
                opt.zero_grad(set_to_none=True)
                loss.backward()
                if clip > 0:
                    torch.nn.utils.clip_grad_norm_(model.parameters(), clip)
                opt.step()
            lv = float(loss.detach())
            sums["loss"] = sums.get("loss", 0.0) + lv * n
            for k, v in figs.items():
                sums[k] = sums.get(k, 0.0) + float(v) * n
            n_total += n
            if progress:
                bar.set_postfix(loss=f"{sums['loss'] / n_total:.4g}")
    bar.close()
    if n_total == 0:
        raise DatasetError(f"{desc}: no samples")
    return {k: v / n_total for k, v in sums.items()}


def _open_run(task: TrainTask, cfg: dict, out: Path) -> tuple[dict | None, list[str]]:
    """(the ``last.pt`` to resume from or None, the derived config keys); refuses a folder that
    holds another run or something else. Derived values are taken from the checkpoint."""
    last_p = out / "last.pt"
    if last_p.exists():
        ck = read_checkpoint(last_p, task.name)
        derived = [str(k) for k in ck.get("derived_keys", [])]
        # keys only the checkpoint has were added by the task's datasets() (derived values such
        # as normalisation statistics): not compared
        diff = config_diff(ck["config"], cfg, set(cfg) - RESUMABLE_KEYS - set(derived))
        if diff:
            raise ConfigError(
                f"{out} holds a run with a different config ({'; '.join(diff)}); use another "
                "out folder, or the same config to resume (only epochs and patience may "
                "change)",
                param="out",
            )
        for k in derived:  # values the task's datasets() filled in (recomputed below)
            cfg[k] = ck["config"].get(k)
        return ck, derived
    if out.exists() and any(p for p in out.iterdir() if not p.name.endswith(".tmp")):
        if (out / "config.json").exists() or (out / "history.json").exists():
            raise ConfigError(
                f"{out} has a config.json/history.json but no last.pt; remove it", param="out"
            )
        raise ConfigError(
            f"{out} exists and is not a strawpush run folder; refusing to write", param="out"
        )
    return None, []


def _start_state(ck: dict | None, out: Path, name: str) -> tuple[dict, dict]:
    """(trainer state, history) of a new run, or of the run ``ck`` resumes."""
    history: dict[str, Any] = {"model": name, "epochs": [], "stopped": None}
    state: dict[str, Any] = {
        "epoch": 0,
        "best_val": math.inf,
        "best_epoch": 0,
        "epochs_since_best": 0,
    }
    if ck is not None:
        state = {k: ck[k] for k in state}
        hp = out / "history.json"
        if hp.exists():
            try:
                history = json.loads(hp.read_text())
            except ValueError:
                pass
        history["epochs"] = [e for e in history.get("epochs", []) if e["epoch"] <= state["epoch"]]
    return state, history


def _stop_reason(cfg: dict, state: dict) -> str | None:
    if state["epoch"] >= cfg["epochs"]:
        return f"finished {cfg['epochs']} epochs"
    if cfg["patience"] > 0 and state["epochs_since_best"] >= cfg["patience"]:
        return (
            f"early stop: validation loss did not improve for {cfg['patience']} epochs "
            f"(best {state['best_val']:.6g} at epoch {state['best_epoch']})"
        )
    return None


def _prepare(
    task: TrainTask,
    cfg: dict,
    ck: dict | None,
    init: tuple[Path | str, dict] | None,
    derived: list[str],
    dev: torch.device,
    out: Path,
    history: dict,
) -> tuple[torch.nn.Module, torch.optim.Optimizer, Any, Any, list[str]]:
    """(model, optimizer, train and val datasets, derived config keys): the datasets fill the
    derived keys; the weights come from ``ck`` when resuming, from ``init`` (path, checkpoint)
    for a new run that names one."""
    seed_all(int(cfg["seed"]))
    given = set(cfg)
    train_ds, val_ds = task.datasets([Path(d) for d in cfg["data"]], cfg)
    cfg.update(plain(cfg))
    derived = sorted(set(derived) | (set(cfg) - given))  # the keys datasets() added
    if len(train_ds) == 0 or len(val_ds) == 0:
        raise DatasetError(
            f"{task.name}: the train split has {len(train_ds)} and the validation split "
            f"{len(val_ds)} samples; both need some (more data?)"
        )
    seed_all(int(cfg["seed"]))
    model = task.build_model(cfg).to(dev)
    if ck is None and init is not None:
        copy_parameters(model, init[1]["state_dict"], init[0])
        history["init"] = str(init[0])
    write_json_atomic(out / "config.json", cfg)
    groups = (
        task.param_groups(model, cfg)
        if hasattr(task, "param_groups")
        else [{"params": list(model.parameters()), "lr_factor": 1.0}]
    )
    opt = torch.optim.Adam(groups, lr=float(cfg["lr"]), weight_decay=float(cfg["weight_decay"]))
    if ck is not None:
        model.load_state_dict(ck["state_dict"])
        opt.load_state_dict(ck["optimizer"])
        set_rng_state(ck["rng"])
    return model, opt, train_ds, val_ds, derived


def _one_epoch(run: _Run, workers: int, progress: bool, log: Any) -> float:
    """Train and validate the next epoch, write the checkpoints and the history; its seconds."""
    cfg, state = run.cfg, run.state
    e = state["epoch"] + 1
    lr_e = epoch_lr(cfg, e)
    for g in run.opt.param_groups:
        g["lr"] = lr_e * g.get("lr_factor", 1.0)
    t0, started = time.monotonic(), time.time()
    desc = f"{run.task.name} epoch {e}/{cfg['epochs']}"
    tr = _pass(run, e, True, desc, workers, progress)
    va = _pass(run, e, False, desc + " val", workers, progress)
    seconds = time.monotonic() - t0
    improved = va["loss"] < state["best_val"]
    state["epoch"] = e
    if improved:
        state.update(best_val=va["loss"], best_epoch=e, epochs_since_best=0)
    else:
        state["epochs_since_best"] += 1
    rec = {
        "epoch": e,
        "train_loss": tr["loss"],
        "val_loss": va["loss"],
        "train": tr,
        "val": va,
        "best": improved,
        "lr": lr_e,
        "seconds": seconds,
        "started_at": started,
        "finished_at": time.time(),
    }
    weights = {k: v.detach().cpu().clone() for k, v in run.model.state_dict().items()}
    ckd = checkpoint(
        run.task.name,
        cfg,
        weights,
        optimizer=run.opt.state_dict(),
        rng=rng_state(),
        strawpush_version=__version__,
        **state,
        derived_keys=run.derived,
    )
    if improved:
        save_atomic(ckd, run.out / "best.pt")
    save_atomic(ckd, run.out / "last.pt")
    run.history["epochs"].append(rec)
    run.history["stopped"] = None
    write_json_atomic(run.out / "history.json", run.history)
    extra = " ".join(f"{k} {v:.4g}" for k, v in va.items() if k != "loss")
    log(
        f"{desc}: train {tr['loss']:.5g}  val {va['loss']:.5g}  {extra}  "
        f"({seconds:.1f} s){'  *best' if improved else ''}"
    )
    return seconds


def _epochs(
    run: _Run, workers: int, progress: bool, log: Any, max_minutes: float | None, t_start: float
) -> str:
    """Train epochs until a stop reason; returns it."""
    last_epoch_s = None
    while True:
        if max_minutes is not None and last_epoch_s is not None:
            if time.monotonic() - t_start + last_epoch_s > max_minutes * 60.0:
                return (
                    f"time limit: another epoch would end past max_minutes {max_minutes:g} "
                    "(re-run to continue)"
                )
        last_epoch_s = _one_epoch(run, workers, progress, log)
        reason = _stop_reason(run.cfg, run.state)
        if reason is not None:
            return reason


def train(
    task: TrainTask,
    data: Sequence[Path | str],
    out: Path | str,
    config: TrainConfig | dict | None = None,
    *,
    device: str = "auto",
    workers: int = 0,
    threads: int | None = None,
    max_minutes: float | None = None,
    progress: bool = True,
    log: Any = None,
    init: Path | str | None = None,
) -> dict:
    """Train ``task`` on ``data`` into run folder ``out`` (created, or resumed from last.pt).

    ``config``: the task's :class:`~strawpush.models.tasks.TrainConfig` (``task.config_type``),
    or a dict of some of its fields (the others their defaults); ``workers``: DataLoader
    worker processes; ``threads``: torch CPU threads (default: the cores, at most 8);
    ``max_minutes``: wall-time budget of this call; ``init``: a checkpoint (or run folder) whose
    weights a new run starts from (the same architecture; ignored when resuming).
    Returns a summary: ``epochs_done``, ``best_epoch``, ``best_val``, ``stopped`` (why),
    ``seconds`` (this call), ``resumed_from`` (epoch, 0 for a fresh run).
    """
    t_start = time.monotonic()
    log = log if log is not None else (lambda s: print(s, file=sys.stderr))
    if not data:
        raise ConfigError("data: give at least one dataset folder", param="data")
    rt = TrainRuntime(device=device, threads=threads, workers=workers, max_minutes=max_minutes)
    torch.set_num_threads(rt.threads if rt.threads is not None else default_threads())
    fields = config.to_dict() if isinstance(config, TrainConfig) else config
    cfg = run_config(task.config_type.from_dict(fields), task.name, data)
    cfg["trained_on"] = training_conditions(cfg["data"])  # in every checkpoint and export
    out = Path(out)
    # not in a dataset folder (a run written there would change the data it reads)
    refuse_inside(out, *[d for d in data if Path(d, "meta", "info.json").is_file()], param="out")
    if out.exists() and not out.is_dir():
        raise ConfigError(f"out {out} is a file, not a run folder", param="out")
    ck, derived = _open_run(task, cfg, out)
    start = (init, read_checkpoint(init, task.name)) if init is not None and ck is None else None
    task.check_data([Path(d) for d in cfg["data"]], cfg)
    dev = device_of(rt.device)
    for p in out.glob("*.tmp") if out.exists() else ():
        files.remove_temp(p)
    make_dir(out, "out")
    state, history = _start_state(ck, out, task.name)
    resumed_from = state["epoch"]
    reason = _stop_reason(cfg, state)
    if reason is not None:  # nothing left to do
        write_json_atomic(out / "config.json", cfg)
    else:
        model, opt, train_ds, val_ds, derived = _prepare(
            task, cfg, ck, start, derived, dev, out, history
        )
        run = _Run(task, cfg, out, dev, model, opt, train_ds, val_ds, derived, state, history)
        log(
            f"{task.name}: {len(run.train_ds)} train / {len(run.val_ds)} val samples on {dev}, "
            f"{torch.get_num_threads()} thread(s)"
            + (f"; resuming after epoch {resumed_from}" if resumed_from else "")
            + (f"; starting from the weights of {init}" if init is not None and ck is None else "")
            + ("; init ignored (resuming)" if init is not None and ck is not None else "")
        )
        reason = _epochs(run, workers, progress, log, max_minutes, t_start)
    history["stopped"] = reason
    write_json_atomic(out / "history.json", history)
    log(f"{task.name}: {reason}")
    return {
        "epochs_done": state["epoch"],
        "best_epoch": state["best_epoch"],
        "best_val": state["best_val"],
        "stopped": reason,
        "seconds": time.monotonic() - t_start,
        "resumed_from": resumed_from,
    }
