"""(stub) training/evaluation entry points - being written."""

from __future__ import annotations

import argparse


def add_train_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", choices=["clm", "tfm"])


def add_evaluate_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", choices=["clm", "tfm"])


def main_train(args: argparse.Namespace) -> int:
    raise NotImplementedError


def main_evaluate(args: argparse.Namespace) -> int:
    raise NotImplementedError
