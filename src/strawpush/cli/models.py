"""``strawpush models export``: the CLM and the d-FPC step as ``.onnx`` files."""

from __future__ import annotations

import argparse
from pathlib import Path

from strawpush.cli.common import apply_settings
from strawpush.control.dfpc import DFPCConfig
from strawpush.core.delays import delay_from

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("models", help="export the CLM and the d-FPC step as ONNX files")
    verbs = p.add_subparsers(dest="verb", required=True, metavar="VERB")
    e = verbs.add_parser(
        "export",
        help="write clm.onnx, dfpc_step.onnx and models.json",
        description="Write OUT/clm.onnx (the CLM ContactEstimator runs) and OUT/dfpc_step.onnx "
        "(the d-FPC step: TFM and CLM, for d-FPC's horizon and the frames its gains read under "
        "--delay) - the graphs the controllers build from the weights - and OUT/models.json "
        "(each file's inputs and outputs, sha256s, opset; docs/models.md, 'ONNX files'). OUT "
        "is then a weights spec: --clm OUT --tfm OUT runs the controllers from the files.",
    )
    e.add_argument(
        "--clm", default=None, metavar="RUN_OR_PT", help="CLM weights (default: the shipped)"
    )
    e.add_argument(
        "--tfm", default=None, metavar="RUN_OR_PT", help="TFM weights (default: the shipped)"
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
    manifest = export_models(args.clm, args.tfm, args.out, read.tolist(), cfg.horizon, shift)
    for name, entry in manifest["files"].items():
        ins = ", ".join(f"{v['name']}{v['shape']}" for v in entry["inputs"])
        outs = ", ".join(f"{v['name']}{v['shape']}" for v in entry["outputs"])
        print(f"{args.out / name}: ({ins}) -> ({outs})")
    print(f"{args.out / 'models.json'}: opset {entry['opset']}")
    return 0
