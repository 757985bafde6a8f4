"""Argument types and small helpers shared by the command modules."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from strawpush.bench.trials import controller_list, table_list
from strawpush.core.config import check_int
from strawpush.core.errors import ConfigError
from strawpush.core.files import write_json_atomic
from strawpush.core.ray_backend import RAY_INSTALL_HINT
from strawpush.task.finger import Finger

__all__ = [
    "MAX_SEED",
    "MAX_WORKERS",
    "add_finger_arguments",
    "add_parallel_arguments",
    "add_ray_argument",
    "argument_type",
    "backend_of",
    "bounded_float",
    "bounded_int",
    "check_seed",
    "controllers",
    "finger_of_args",
    "positive_int",
    "tables",
    "worker_count",
    "write_json",
    "zones",
]

T = TypeVar("T")


#: the most worker processes (or Ray tasks at once) a command may ask for
MAX_WORKERS = 4096
#: the largest ``--seed`` (NumPy's legacy seeds end there; a negative one is refused)
MAX_SEED = 2**32 - 1


def check_seed(seed: int) -> int:
    """``--seed``: an integer in [0, MAX_SEED], else a ConfigError naming ``seed``."""
    return check_int("seed", seed, 0, MAX_SEED)


def positive_int(s: str) -> int:
    v = int(s)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {s}")
    return v


def bounded_int(hi: int, name: str = "count") -> Callable[[str], int]:
    """An argparse ``type``: an integer in [1, ``hi``] (the bound stated in the message)."""

    def convert(s: str) -> int:
        v = positive_int(s)
        if v > hi:
            raise argparse.ArgumentTypeError(f"must be an integer in [1, {hi}], got {s}")
        return v

    convert.__name__ = name
    return convert


def bounded_float(lo: float, hi: float, unit: str, name: str = "number") -> Callable[[str], float]:
    """An argparse ``type``: a finite number in [``lo``, ``hi``] ``unit``."""

    def convert(s: str) -> float:
        v = float(s)
        if not lo <= v <= hi:  # NaN fails too
            raise argparse.ArgumentTypeError(f"must be in [{lo:g}, {hi:g}] {unit}, got {s}")
        return v

    convert.__name__ = name
    return convert


def worker_count(s: str) -> int:
    """``--workers``: an integer in [1, MAX_WORKERS]."""
    v = positive_int(s)
    if v > MAX_WORKERS:
        raise argparse.ArgumentTypeError(f"must be an integer in [1, {MAX_WORKERS}], got {s}")
    return v


def zones(s: str) -> list[int]:
    try:
        zs = [int(z) for z in s.split(",") if z.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"zones must be a comma list of 1, 2, 3; got {s!r}"
        ) from None
    if not zs or any(z not in (1, 2, 3) for z in zs):
        raise argparse.ArgumentTypeError(f"zones must be a comma list of 1, 2, 3; got {s!r}")
    return zs


def argument_type(parse: Callable[[str], T], name: str) -> Callable[[str], T]:
    """An argparse ``type`` from a library parser: its ConfigError becomes argparse's usage
    error (``argument --flag: <message>``, exit code 2)."""

    def convert(s: str) -> T:
        try:
            return parse(s)
        except ConfigError as e:
            raise argparse.ArgumentTypeError(str(e)) from None

    convert.__name__ = name  # argparse names the type in some of its messages
    return convert


#: ``--tables I,II,III`` and ``--controllers open_loop,pd,dfpc``
tables = argument_type(table_list, "tables")
controllers = argument_type(controller_list, "controllers")


def write_json(path: Path, obj: object) -> None:
    write_json_atomic(path, obj)
    print(f"wrote {path}")


def add_ray_argument(p: argparse.ArgumentParser, what: str = "tasks") -> None:
    """Add ``--ray [ADDRESS]`` to a parser (``args.ray``: None, "" without ADDRESS, or ADDRESS)."""
    p.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help=f"run {what} as Ray tasks on the cluster at ADDRESS (HOST:PORT of `ray start "
        "--head`, 'auto' on a node of a running cluster, ray://HOST:10001 for Ray Client); "
        "without ADDRESS: $RAY_ADDRESS if set, else a local Ray started in this process. "
        "--workers then caps the tasks running at once (default: the cluster's CPUs). The "
        "output folder must be on a filesystem shared by all nodes. Needs: "
        f"{RAY_INSTALL_HINT}; see docs/scale.md",
    )


def add_parallel_arguments(p: argparse.ArgumentParser, what: str = "tasks") -> None:
    """``--workers N`` (positive; None = 1 locally, the cluster's CPUs with Ray) and
    ``--ray [ADDRESS]``."""
    p.add_argument(
        "--workers",
        type=worker_count,
        default=None,
        help="local worker processes (default 1); with --ray: tasks at once (default: all CPUs)",
    )
    add_ray_argument(p, what)


def backend_of(args: argparse.Namespace) -> tuple[str, str | None]:
    """``(backend, address)`` from arguments parsed with :func:`add_ray_argument`."""
    ray = getattr(args, "ray", None)
    if ray is None:
        return "local", None
    return "ray", (ray or None)


def add_finger_arguments(p: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--membrane``, ``--dots``, ``--renderer``: the finger (strawpush.task.finger), checked
    by the command's config (an unknown value names the allowed ones). The defaults are the
    new finger (``Finger()``); the old one is ``--membrane pins --dots pins``."""
    d = Finger().to_dict()
    p.add_argument(
        "--membrane",
        default=d["membrane"],
        metavar="shear|pins",
        help=f"membrane model: the sheared shell or the pin lattice (docs/scene.md; default "
        f"{d['membrane']})",
    )
    p.add_argument(
        "--dots",
        default=d["dots"],
        metavar="dense|pins",
        help=f"dot pattern: the dense 144-dot pattern or a dot per pin (docs/tactile.md; default "
        f"{d['dots']})",
    )
    p.add_argument(
        "--renderer",
        default=d["renderer"],
        metavar="analytic|offscreen",
        help="tactile image backend: NumPy or MuJoCo OpenGL (MUJOCO_GL=egl; default "
        f"{d['renderer']})",
    )


def finger_of_args(args: argparse.Namespace) -> Finger:
    """The :class:`~strawpush.task.finger.Finger` of :func:`add_finger_arguments`' options."""
    return Finger(membrane=args.membrane, dots=args.dots, renderer=args.renderer)
