"""``strawpush train clm|tfm``, ``strawpush evaluate clm|tfm`` and ``strawpush models export``
(the CLM, the d-FPC step and the location predictor as ``.onnx`` files)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import TypeVar

from strawpush.cli.common import add_config_flags, apply_settings, config_from_args
from strawpush.control.dfpc import DFPCConfig
from strawpush.core.config import parse_set
from strawpush.core.delays import delay_from
from strawpush.core.errors import ConfigError
from strawpush.models.tasks import TASKS, TrainConfig, TrainRuntime, get_task

__all__ = ["FLAGS", "main_export", "register", "train_config"]

C = TypeVar("C", bound=TrainConfig)


def register(sub: argparse._SubParsersAction) -> None:
    t = sub.add_parser(
        "train",
        help="train the CLM, the TFM or the location predictor",
        description="Train the CLM, the TFM or the location predictor (locpred). Re-running "
        "the same command resumes from RUN/last.pt; raise --epochs to train longer. `strawpush "
        "train MODEL --help` lists its flags and their defaults; docs/models.md every key.",
    )
    models = t.add_subparsers(dest="what", required=True, metavar="MODEL")
    for name, cls in TASKS.items():
        m = models.add_parser(name, help=f"train the {name.upper()}")
        add_train_arguments(m, cls)
        m.set_defaults(handler=main_train)
    e = sub.add_parser("evaluate", help="evaluate a trained CLM or TFM on held-out data")
    add_evaluate_arguments(e)
    e.set_defaults(handler=main_evaluate)
    _register_models(sub)


#: the config fields that have a flag of their own (any field: ``--set KEY=VALUE``)
FLAGS = ("epochs", "batch", "lr", "patience", "seed")


def add_train_arguments(p: argparse.ArgumentParser, cls: type[TrainConfig]) -> None:
    """The flags of ``train MODEL``: the data, the run folder, the runtime, and the config's
    :data:`FLAGS` (generated from ``cls``'s fields: their defaults and help) and ``--set``."""
    p.description = (
        f"Train the {cls.SECTION.upper()}. Re-running the same command resumes from "
        "RUN/last.pt; raise --epochs to train longer. Every config key is listed under --set."
    )
    p.add_argument(
        "--data", type=Path, nargs="+", required=True, metavar="DIR", help="dataset folders"
    )
    p.add_argument("--out", type=Path, required=True, metavar="RUN", help="run folder")
    add_config_flags(p, cls, names=FLAGS)
    add_config_flags(p, TrainRuntime, names=("workers", "threads", "device", "max_minutes"))
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="any config key (JSON value), repeatable; keys: "
        + ", ".join(k for k in cls.field_names() if k not in FLAGS),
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
    add_config_flags(p, TrainRuntime, names=("device",))


def train_config(cls: type[C], args: argparse.Namespace) -> C:
    """The config of ``train MODEL``'s flags and ``--set`` items (unknown keys: the config's
    error listing the allowed ones)."""
    flags = config_from_args(cls, args)
    given = [k for k in FLAGS if hasattr(args, f"{cls.SECTION}.{k}")]
    return flags.replace(**parse_set(args.set, given))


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
    config = train_config(TASKS[args.what], args)
    s = train(
        get_task(args.what),
        args.data,
        args.out,
        config,
        **config_from_args(TrainRuntime, args).to_dict(),
        progress=not args.no_progress,
        init=args.init,
    )
    print(
        f"{args.what}: {s['epochs_done']} epochs in {args.out} (best val {s['best_val']:.6g} at "
        f"epoch {s['best_epoch']}); {s['stopped']}; {s['seconds']:.1f} s"
    )
    return 0


def main_evaluate(args: argparse.Namespace) -> int:
    from strawpush.models.evaluate import evaluate_run  # torch loads with it

    device = config_from_args(TrainRuntime, args).device
    figures = evaluate_run(args.model, args.run, args.data, args.out, device, json_out=args.json)
    print(get_task(args.model).table(figures))
    if args.json is not None:
        print(f"wrote {args.json}")
    return 0


def _register_models(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "models", help="export the CLM, the d-FPC step and the location predictor as ONNX files"
    )
    verbs = p.add_subparsers(dest="verb", required=True, metavar="VERB")
    e = verbs.add_parser(
        "export",
        help="write clm.onnx, dfpc_step.onnx, locpred.onnx and models.json",
        description="Write OUT/clm.onnx (the CLM ContactEstimator runs) and OUT/dfpc_step.onnx "
        "(the d-FPC step: TFM and CLM, for d-FPC's horizon and the frames its gains read under "
        "--delay) - the graphs the controllers build from the weights -, OUT/locpred.onnx (the "
        "location predictor with its features, for other runtimes: d-FPC runs it in numpy) and "
        "OUT/models.json (each file's inputs and outputs, sha256s, opset; docs/models.md, 'ONNX "
        "files'). OUT is then a weights spec: --clm OUT --tfm OUT runs the controllers from the "
        "files.",
    )
    e.add_argument(
        "--clm", default=None, metavar="RUN_OR_PT", help="CLM weights (default: the shipped)"
    )
    e.add_argument(
        "--tfm", default=None, metavar="RUN_OR_PT", help="TFM weights (default: the shipped)"
    )
    e.add_argument(
        "--locpred",
        default=None,
        metavar="RUN_OR_PT",
        help="location predictor weights (default: the shipped)",
    )
    e.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder to write")
    e.add_argument(
        "--delay",
        default=None,
        metavar="PROFILE|KEY=VALUE,...",
        help="the loop delay the step decodes its frames for: a profile (ideal, lab) or fields "
        "(default: ideal)",
    )
    e.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="dfpc.KEY=VALUE",
        help="a d-FPC setting the step is made for (horizon, kp, kd, ...), repeatable",
    )
    e.set_defaults(handler=main_export)


def main_export(args: argparse.Namespace) -> int:
    from strawpush.models.onnx_export import export_models  # loads torch and onnx

    cfg = apply_settings({"dfpc": DFPCConfig()}, args.settings)["dfpc"]
    assert isinstance(cfg, DFPCConfig)
    shift = delay_from(args.delay).total_frames
    read = cfg.read_frames(shift)
    manifest = export_models(
        args.clm, args.tfm, args.out, read.tolist(), cfg.horizon, shift, args.locpred
    )
    for name, entry in manifest["files"].items():
        ins = ", ".join(f"{v['name']}{v['shape']}" for v in entry["inputs"])
        outs = ", ".join(f"{v['name']}{v['shape']}" for v in entry["outputs"])
        print(f"{args.out / name}: ({ins}) -> ({outs})")
    print(f"{args.out / 'models.json'}: opset {entry['opset']}")
    return 0
