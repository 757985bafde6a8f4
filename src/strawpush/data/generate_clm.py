"""(stub) `strawpush generate clm` - being written."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True)


def main(args: argparse.Namespace) -> int:
    raise NotImplementedError
