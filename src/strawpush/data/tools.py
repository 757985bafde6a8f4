"""(stub) `strawpush dataset validate|info` - being written."""

from __future__ import annotations

import argparse


def add_validate_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir")


def add_info_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir")


def validate_main(args: argparse.Namespace) -> int:
    raise NotImplementedError


def info_main(args: argparse.Namespace) -> int:
    raise NotImplementedError
