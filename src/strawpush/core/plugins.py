"""A user's own class by name: a ``module:Class`` path, or an entry point of a group.

One resolver for every kind of plug-in (controllers, :mod:`strawpush.control.registry`; d-FPC's
predictors, :mod:`strawpush.control.dfpc`), with the same errors for each: a name that imports
nothing, that is no entry point, or whose object is not a subclass of the kind's base is a
:class:`~strawpush.core.errors.ConfigError` naming it and, when unknown, what exists.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable
from importlib.metadata import entry_points
from typing import Any

from strawpush.core.errors import ConfigError

__all__ = ["checked_class", "load_named"]


def load_named(
    name: str, kind: str, group: str, available: Iterable[str], param: str | None = None
) -> Any:
    """The object ``name`` names: ``module:attr`` imported, else the entry point ``name`` of
    ``group`` loaded. ``kind`` names it in the errors (``"controller"``), ``available`` lists
    the registered names and ``param`` is the unknown name's error's parameter."""
    if ":" in name:  # module:Class
        mod, _, attr = name.partition(":")
        try:
            return getattr(importlib.import_module(mod), attr)
        except (ImportError, AttributeError, ValueError) as e:
            raise ConfigError(f"{kind} {name!r} cannot be imported ({e})") from e
    for ep in entry_points(group=group):
        if ep.name == name:
            return ep.load()
    raise ConfigError(
        f"unknown {kind} {name!r}; available: {', '.join(available)}, a module:Class path, or "
        f"an entry point of {group!r}",
        param=param,
    )


def checked_class(name: str, kind: str, obj: Any, base: type) -> type:
    """``obj`` when it is a subclass of ``base``; else a ConfigError naming what it is."""
    if not (isinstance(obj, type) and issubclass(obj, base)):
        what = type(obj).__name__ if not isinstance(obj, type) else f"class {obj.__name__}"
        raise ConfigError(f"{kind} {name!r} is a {what}, not a {base.__name__} subclass")
    return obj
