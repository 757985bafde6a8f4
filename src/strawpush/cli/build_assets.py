"""``strawpush build-assets``: regenerate ``assets/franka_cluster.xml``."""

from __future__ import annotations

import argparse
from pathlib import Path

from strawpush.core import constants as C
from strawpush.core.files import check_out_file
from strawpush.scene.asset import write_default_asset

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    a = sub.add_parser("build-assets", help="regenerate assets/franka_cluster.xml")
    a.add_argument("--out", type=Path, default=None, help="write here instead of the asset")
    a.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    check_out_file(args.out, "out")
    path = write_default_asset(args.out or C.DEFAULT_SCENE_XML)
    print(f"wrote {path}")
    return 0
