"""Argument types and small helpers shared by the command modules."""

from __future__ import annotations

import argparse
import dataclasses
import functools
import typing
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from strawpush.bench.experiments import controller_list, table_list
from strawpush.core.config import Config, parse_set, parse_value
from strawpush.core.errors import ConfigError
from strawpush.core.files import check_out_file, refuse_inside
from strawpush.core.parallel import RAY_INSTALL_HINT

__all__ = [
    "FINGER_FLAGS",
    "MAX_WORKERS",
    "add_config_flags",
    "add_loop_arguments",
    "add_parallel_arguments",
    "apply_settings",
    "argument_type",
    "backend_of",
    "bounded_float",
    "bounded_int",
    "check_outputs",
    "config_from_args",
    "controllers",
    "positive_int",
    "tables",
    "zones",
]

T = TypeVar("T")


#: the most worker processes (or Ray tasks at once) a command may ask for
MAX_WORKERS = 4096


def bounded_int(hi: int | None = None, name: str = "count") -> Callable[[str], int]:
    """An argparse ``type``: a positive integer, at most ``hi`` (the bound stated in the
    message)."""

    def convert(s: str) -> int:
        v = int(s)
        if v <= 0 or (hi is not None and v > hi):
            what = "a positive integer" if hi is None else f"an integer in [1, {hi}]"
            raise argparse.ArgumentTypeError(f"must be {what}, got {s}")
        return v

    convert.__name__ = name
    return convert


#: an argparse ``type``: an integer >= 1
positive_int = bounded_int(name="positive_int")


def bounded_float(lo: float, hi: float, unit: str, name: str = "number") -> Callable[[str], float]:
    """An argparse ``type``: a finite number in [``lo``, ``hi``] ``unit``."""

    def convert(s: str) -> float:
        v = float(s)
        if not lo <= v <= hi:  # NaN fails too
            raise argparse.ArgumentTypeError(f"must be in [{lo:g}, {hi:g}] {unit}, got {s}")
        return v

    convert.__name__ = name
    return convert


def zones(s: str) -> list[int]:
    try:
        zs = [int(z) for z in s.split(",") if z.strip()]
    except ValueError:
        zs = []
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


def check_outputs(data: Path, **outputs: Path | None) -> None:
    """Before reading ``data``: every output (parameter name -> path) is a file path outside
    it (an output written into it would overwrite what is read)."""
    for param, path in outputs.items():
        refuse_inside(path, data, param=param)
        check_out_file(path, param)


def add_loop_arguments(p: argparse.ArgumentParser) -> None:
    """``--delay`` and ``--camera`` of every trial (``bench``, ``sweep``): profile specs read by
    :func:`~strawpush.core.delays.delay_from` and :func:`~strawpush.sim.camera.camera_from`."""
    p.add_argument(
        "--delay",
        default=None,
        metavar="PROFILE|KEY=VALUE,...",
        help="loop delay of every trial: a profile (ideal, lab) or fields, e.g. "
        "sensing_frames=3,compute_frames=2 (default: ideal)",
    )
    p.add_argument(
        "--camera",
        default=None,
        metavar="PROFILE[,KEY=VALUE,...]",
        help="the tactile camera between the membrane and the image: ideal (none) or real (the "
        "authors' rig: 480 px MJPEG, noise, optics; docs/tactile.md), optionally with "
        "CameraModel fields, e.g. real,jpeg_quality=50 (default: ideal)",
    )


def add_parallel_arguments(p: argparse.ArgumentParser, what: str = "tasks") -> None:
    """``--workers N`` (positive; None = 1 locally, the cluster's CPUs with Ray) and
    ``--ray [ADDRESS]`` (``args.ray``: None, "" without ADDRESS, or ADDRESS: :func:`backend_of`)."""
    p.add_argument(
        "--workers",
        type=bounded_int(MAX_WORKERS, "workers"),
        default=None,
        help="local worker processes (default 1); with --ray: tasks at once (default: all CPUs)",
    )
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


def backend_of(args: argparse.Namespace) -> tuple[str, str | None]:
    """``(backend, address)`` from arguments parsed with :func:`add_parallel_arguments`."""
    ray = getattr(args, "ray", None)
    if ray is None:
        return "local", None
    return "ray", (ray or None)


# --- flags generated from a config's fields ---------------------------------------------------
C = TypeVar("C", bound=Config)


def _dest(cls: type[Config], name: str) -> str:
    return f"{cls.SECTION}.{name}"


def _is_list(tp: Any) -> bool:
    return any(typing.get_origin(t) is tuple for t in (tp, *typing.get_args(tp)))


def _metavar(tp: Any) -> str:
    """``N``, ``X`` or ``TEXT``: what a flag of type ``tp`` takes."""
    kinds = [a for a in typing.get_args(tp) if a is not type(None)] or [tp]
    return {int: "N", float: "X", str: "TEXT"}.get(kinds[0], "VALUE")


def _values(text: str, what: str, param: str) -> list[Any]:
    """One token of a list flag: ``-60``, ``-60,0,60`` or ``[-60, 0, 60]``, as a list."""
    if text.lstrip().startswith("["):
        v = parse_value(text, what, param)
        return v if isinstance(v, list) else [v]
    return [parse_value(t, what, param) for t in text.split(",") if t.strip()]


#: the spelling of Finger's flags where it is not the field's: ``--finger pseudo_real`` (the unit)
FINGER_FLAGS = {"unit": "--finger"}


def add_config_flags(
    p: argparse.ArgumentParser | argparse._ArgumentGroup,
    config: type[Config] | Config,
    names: Iterable[str] | None = None,
    *,
    flags: Mapping[str, str] | None = None,
    skip: Iterable[str] = (),
) -> None:
    """One flag per field of ``config``, a Config class or an instance whose values are the
    command's defaults (``names``: only those fields, in that order; ``skip``: not these). The
    flag is
    ``--field-name`` (``flags``: another spelling for some fields, ``{"noise_std":
    "--noise"}``); a true/false field gets ``--x`` / ``--no-x``, a list field takes values
    (``--faces -60 0 60``, ``--faces=-60,0,60``), any other a
    :func:`~strawpush.core.config.parse_value` value (a number, a word). The help is the field's
    ``doc``, allowed values and default (:meth:`Config.field_help`): the default is declared
    once, on the field (or the instance); a flag not given leaves it
    (:func:`config_from_args`), and the config checks the value."""
    cls = config if isinstance(config, type) else type(config)
    base = config() if isinstance(config, type) else config
    hints = typing.get_type_hints(cls)
    meta = {f.name: f.metadata for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    for name in [n for n in names or cls.field_names() if n not in skip]:
        flag = (flags or {}).get(name, f"--{name.replace('_', '-')}")
        kw: dict[str, Any] = {
            # SECTION.name: no clash with the command's other options; main() prints this flag
            # for the field's errors (their param is the field's name, Config.__post_init__)
            "dest": _dest(cls, name),
            "default": argparse.SUPPRESS,
            "help": cls.field_help(name, base),
        }
        tp = hints[name]
        if tp is bool:
            kw["action"] = argparse.BooleanOptionalAction
        elif _is_list(tp):
            parse = functools.partial(_values, what=flag, param=name)
            kw.update(type=argument_type(parse, name), nargs="+", metavar="X")
        else:
            parse = functools.partial(parse_value, what=flag, param=name)
            choices = meta[name].get("choices")
            metavar = "|".join(map(str, choices)) if choices else _metavar(tp)
            kw.update(type=argument_type(parse, name), metavar=metavar)
        p.add_argument(flag, **kw)


def config_from_args(cls: type[C], args: argparse.Namespace, base: C | None = None) -> C:
    """``cls`` from the flags :func:`add_config_flags` added that were given, over ``base``
    (default: the config's defaults)."""
    hints = typing.get_type_hints(cls)
    given = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        if hasattr(args, _dest(cls, f.name)):
            v = getattr(args, _dest(cls, f.name))
            given[f.name] = [x for token in v for x in token] if _is_list(hints[f.name]) else v
    return base.replace(**given) if base is not None else cls.from_dict(given)


def apply_settings(
    configs: Mapping[str, Config], items: Iterable[str], param: str = "set"
) -> dict[str, Config]:
    """``--set SECTION.KEY=VALUE`` items (:func:`~strawpush.core.config.parse_set`) applied
    to ``configs`` (by section name); an unknown section or key is a ConfigError naming the
    allowed ones."""
    changes: dict[str, dict[str, Any]] = {}
    for key, value in parse_set(items, param=param, form="SECTION.KEY=VALUE").items():
        section, dot, name = key.rpartition(".")
        if not dot or section not in configs:
            raise ConfigError(
                f"{param}: {key!r} must be SECTION.KEY with SECTION one of {', '.join(configs)}",
                param=param,
            )
        changes.setdefault(section, {})[name] = value
    return {s: c.replace(**changes[s]) if s in changes else c for s, c in configs.items()}
