"""``strawpush`` command line: one module per command or group of commands, argparse only here.

argparse (standard library) parses the command line: the interface is a handful of subcommands
with typed options, which argparse covers without another dependency. Each command module
(``strawpush/cli/<module>.py``, :data:`COMMANDS`) has ``register(subparsers)``, which adds its
commands' parsers and sets each one's ``handler`` (a function of the parsed arguments returning
the exit code). The library raises errors that name its parameters
(:class:`~strawpush.core.errors.ConfigError` ``.param``); :func:`main` prints them with the
command's flag. A :class:`~strawpush.core.errors.TrainingConditionWarning` (weights run under
another loop or finger than they were trained under) is printed as one ``strawpush COMMAND:
warning: ...`` line, each distinct message once.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import sys
import warnings
from importlib.metadata import version
from typing import Any

from strawpush import __version__
from strawpush.core.errors import ConfigError, StrawpushError, TrainingConditionWarning

__all__ = ["COMMANDS", "main"]

#: the command modules, in the order of ``strawpush --help`` (a module registers one command or a
#: few that belong together: ``train`` also ``evaluate`` and ``models``)
COMMANDS = ("bench", "sweep", "record", "perf", "generate", "dataset", "train", "scene")


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose options' help ends with their default (where there is one to
    show: not None, not False, and not already stated in the help text)."""

    def add_argument(self, *args: Any, **kwargs: Any) -> argparse.Action:
        action = super().add_argument(*args, **kwargs)
        d, text = action.default, action.help
        if (
            action.option_strings
            and text is not argparse.SUPPRESS
            and not (d is None or d is False or d is argparse.SUPPRESS)
            and "default" not in (text or "")
        ):
            action.help = f"{text or ''} (default: %(default)s)".lstrip()
        return action


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="strawpush",
        description="Tactile-predictive control of robot pushing: MuJoCo testbed.",
    )
    versions = f"mujoco {version('mujoco')}, Python {sys.version.split()[0]}"
    p.add_argument("--version", action="version", version=f"strawpush {__version__} ({versions})")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"strawpush.cli.{name}").register(sub)
    return p


def _flag_of(parser: argparse.ArgumentParser, args: argparse.Namespace, param: str) -> str | None:
    """The option string of the (sub)command's argument whose destination is ``param``, or a
    config field ``SECTION.param`` (:func:`strawpush.cli.common.add_config_flags`)."""
    actions = list(parser._actions)
    while actions:
        a = actions.pop(0)
        if isinstance(a, argparse._SubParsersAction):
            for name, sp in a.choices.items():
                if name in (getattr(args, "command", None), getattr(args, "what", None)):
                    actions.extend(sp._actions)
        elif a.option_strings and (a.dest == param or a.dest.endswith(f".{param}")):
            return max(a.option_strings, key=len)
    return None


def _condition_printer(command: str) -> Any:
    """A ``warnings.showwarning`` that prints each distinct TrainingConditionWarning once, on
    one line, and hands every other warning to the one it replaces."""
    shown: set[str] = set()
    previous = warnings.showwarning

    def show(message: Any, category: Any, filename: str, lineno: int, *rest: Any) -> None:
        if not issubclass(category, TrainingConditionWarning):
            previous(message, category, filename, lineno, *rest)
        elif str(message) not in shown:
            shown.add(str(message))
            print(f"strawpush {command}: warning: {message}", file=sys.stderr)

    return show


#: filesystem errors :func:`main` prints as one line (what was wrong and what to do), by errno
_FS_ERRORS = {
    errno.ENAMETOOLONG: "a name in this path is too long (a file or folder name has at most "
    "255 bytes)",
    errno.EROFS: "the filesystem is read-only; write the output to a writable folder",
    errno.ENOSPC: "no space left on the disk; free some space or write to another disk",
    errno.EDQUOT: "the disk quota is exceeded; free some space or write to another disk",
    errno.EACCES: "permission denied; use a path you may read (inputs) or write (outputs)",
}


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():  # restores the printer on the way out
            warnings.showwarning = _condition_printer(args.command)
            return int(args.handler(args) or 0)
    except StrawpushError as e:
        where = ""
        if isinstance(e, ConfigError) and e.param:
            flag = _flag_of(parser, args, e.param)
            where = f" ({flag})" if flag else ""
        print(f"strawpush {args.command}: error: {e}{where}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as e:
        if e.name not in ("torch", "h5py"):
            raise
        how = "pip install torch==2.13.0" if e.name == "torch" else f"pip install {e.name}"
        print(
            f"strawpush {args.command}: error: this command needs {e.name}, which is not "
            f"installed; install it with: {how}",
            file=sys.stderr,
        )
        return 2
    except OSError as e:  # a path the checks did not see (inputs too): one line, not a traceback
        why = _FS_ERRORS.get(e.errno or 0)
        if why is None:
            raise
        where = f"{e.filename}: " if e.filename else ""
        print(f"strawpush {args.command}: error: {where}{why}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"strawpush {args.command}: interrupted", file=sys.stderr)
        return 130
