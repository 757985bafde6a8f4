"""``strawpush train clm|tfm`` and ``strawpush evaluate clm|tfm``."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from strawpush.core.config import parse_assignment
from strawpush.core.errors import ConfigError
from strawpush.models.tasks import TASKS, get_task

__all__ = ["parse_set", "register"]


def register(sub: argparse._SubParsersAction) -> None:
    t = sub.add_parser("train", help="train the CLM or the TFM")
    add_train_arguments(t)
    t.set_defaults(handler=main_train)
    e = sub.add_parser("evaluate", help="evaluate a trained CLM or TFM on held-out data")
    add_evaluate_arguments(e)
    e.set_defaults(handler=main_evaluate)


def add_train_arguments(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Train the CLM or the TFM. Re-running the same command resumes from RUN/last.pt; raise "
        "--epochs to train longer. Defaults come from the model's config (see docs/models.md)."
    )
    p.add_argument("model", choices=sorted(TASKS))
    p.add_argument("--data", type=Path, nargs="+", required=True, metavar="DIR")
    p.add_argument("--out", type=Path, required=True, metavar="RUN", help="run folder")
    p.add_argument("--epochs", type=int, default=None)
    p.add_argument("--batch", type=int, default=None)
    p.add_argument("--lr", type=float, default=None)
    p.add_argument("--patience", type=int, default=None, help="early stopping; <= 0: off")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--workers", type=int, default=0, help="DataLoader worker processes")
    p.add_argument(
        "--threads", type=int, default=None, help="torch CPU threads (default: cores, max 8)"
    )
    p.add_argument("--device", choices=["auto", "cpu", "cuda"], default="auto")
    p.add_argument("--max-minutes", type=float, default=None, help="wall-time budget of this call")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="any other hyper-parameter (JSON value), repeatable",
    )
    p.add_argument(
        "--init",
        type=Path,
        default=None,
        metavar="CKPT",
        help="start a new run from this checkpoint's weights (same architecture; fine-tuning)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def add_evaluate_arguments(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Evaluate a trained model (RUN/best.pt or a .pt file) on the held-out test split."
    )
    p.add_argument("model", choices=sorted(TASKS))
    p.add_argument("run", type=Path, metavar="RUN", help="run folder or checkpoint file")
    p.add_argument(
        "--data",
        type=Path,
        nargs="+",
        default=None,
        metavar="DIR",
        help="dataset folders (default: the run's training data)",
    )
    p.add_argument("--json", type=Path, default=None, metavar="FILE", help="write all figures")
    p.add_argument("--out", type=Path, default=None, metavar="DIR", help="write the plots here")
    p.add_argument("--device", choices=["auto", "cpu", "cuda"], default="auto")


def parse_set(items: Sequence[str]) -> dict[str, Any]:
    """``--set key=value`` items as overrides (:func:`~strawpush.core.config.parse_assignment`:
    the value JSON, else a bare word or a path)."""
    return dict(parse_assignment(item, "set", "key=value") for item in items or ())


def _refuse_repeated(data: Sequence[Path]) -> None:
    """ConfigError naming ``data`` when a folder is given twice (symlinks resolved)."""
    seen: dict[Path, Path] = {}
    for d in data:
        r = d.expanduser().resolve()
        if r in seen:
            raise ConfigError(
                f"data {d} is given twice (as {seen[r]} too); give each dataset folder once",
                param="data",
            )
        seen[r] = d


def main_train(args: argparse.Namespace) -> int:
    from strawpush.models.train import train  # the trainer: torch loads with it

    _refuse_repeated(args.data)
    task = get_task(args.model)
    overrides = parse_set(args.set)
    for k in ("epochs", "batch", "lr", "patience", "seed"):
        v = getattr(args, k, None)
        if v is not None:
            overrides[k] = v
    s = train(
        task,
        args.data,
        args.out,
        overrides,
        device=args.device,
        workers=args.workers,
        threads=args.threads,
        max_minutes=args.max_minutes,
        progress=not args.no_progress,
        init=args.init,
    )
    print(
        f"{args.model}: {s['epochs_done']} epochs in {args.out} (best val {s['best_val']:.6g} at "
        f"epoch {s['best_epoch']}); {s['stopped']}; {s['seconds']:.1f} s"
    )
    return 0


def main_evaluate(args: argparse.Namespace) -> int:
    from strawpush.models.evaluate import evaluate_run, figures_table  # torch loads with them

    figures = evaluate_run(
        args.model, args.run, args.data, args.out, args.device, json_out=args.json
    )
    print(figures_table(args.model, figures))
    if args.json is not None:
        print(f"wrote {args.json}")
    return 0
