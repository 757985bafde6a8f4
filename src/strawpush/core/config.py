"""The one validated-config mechanism: frozen dataclasses whose fields carry their rules.

A config subclasses :class:`Config` and declares each field with :func:`setting` (default,
inclusive range ``lo``/``hi``, ``unit``, ``choices``). Construction checks every field's type and
range and then the subclass's cross-field ``_check``; every error is a
:class:`~strawpush.core.errors.ConfigError` that names the key (``franka.limits.max_linear_speed``),
what was given and what is allowed. ``from_dict`` refuses unknown keys and lists the allowed ones.
The rules of a value are written once, next to the field.

:func:`parse_assignment` is the one ``KEY=VALUE`` grammar of the command line (``bench --set``,
``train --set``, ``sweep --grid/--fix``): the value is JSON, else a bare word or a path kept as
text; text that starts like JSON but does not parse (``[1,``) is an error, never a string.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import types
import typing
from dataclasses import field
from typing import Any, ClassVar, TypeVar, Union

import numpy as np

from strawpush.core.errors import ConfigError

__all__ = [
    "Config",
    "check_int",
    "check_number",
    "check_value",
    "parse_assignment",
    "parse_set",
    "parse_value",
    "profile_spec",
    "setting",
]

T = TypeVar("T", bound="Config")


def setting(
    default: Any = dataclasses.MISSING,
    *,
    lo: float | None = None,
    hi: float | None = None,
    unit: str = "",
    choices: tuple | None = None,
    factory: Any = None,
    lo_open: bool = False,
    doc: str = "",
    check: Any = None,
) -> Any:
    """A dataclass field with its allowed range (inclusive; ``lo_open``: ``lo`` itself is
    excluded, for quantities that must be positive) or choices, its unit and ``doc``, the one
    line the command line shows as the flag's help (``strawpush.cli.common.add_config_flags``);
    ``check``: a function of the value that raises ConfigError when it is not allowed (a profile
    spec: ``delay_from``, ``camera_from``)."""
    meta = dict(lo=lo, hi=hi, unit=unit, choices=choices, lo_open=lo_open, doc=doc, check=check)
    if factory is not None:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)


class Config:
    """Base of every validated config: a frozen dataclass whose fields carry their range,
    unit or choices (:func:`setting`); checked on construction, with ``from_dict`` refusing
    unknown keys and ``replace`` / ``to_dict`` for copies and files."""

    #: the key prefix in error messages and the section name in a config file
    SECTION: ClassVar[str] = "config"

    def __post_init__(self) -> None:
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            where = f"{self.SECTION}.{f.name}"
            try:
                v = check_value(where, getattr(self, f.name), hints[f.name], f.metadata)
                if f.metadata.get("check") is not None:
                    f.metadata["check"](v)
            except ConfigError as e:  # the field at fault, for a front end (the CLI's flag)
                e.param = e.param or f.name
                raise
            object.__setattr__(self, f.name, v)
        self._check()

    def _check(self) -> None:
        """Checks across fields (subclasses)."""

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))  # type: ignore[arg-type]

    @classmethod
    def from_dict(cls: type[T], data: dict[str, Any] | None) -> T:
        """The config from a (file) section; unknown keys are an error naming the allowed ones."""
        if data is None:
            return cls()
        if isinstance(data, cls):
            return data
        if not isinstance(data, dict):
            raise ConfigError(f"[{cls.SECTION}] must be a table of keys, got {type(data).__name__}")
        names = cls.field_names()
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ConfigError(
                f"unknown key(s) {', '.join(f'{cls.SECTION}.{k}' for k in unknown)}; allowed in "
                f"[{cls.SECTION}]: {', '.join(names)}"
            )
        return cls(**data)

    @classmethod
    def field_help(cls, name: str, base: Config | None = None) -> str:
        """The field's doc, allowed values and default (``base``'s value, if given) as one
        line (a flag's ``--help``)."""
        f = next(f for f in dataclasses.fields(cls) if f.name == name)  # type: ignore[arg-type]
        default = getattr(base if base is not None else cls(), name)
        if isinstance(default, Config):
            default = default.to_dict()
        elif default is None:
            default = "null"
        elif isinstance(default, tuple) and all(isinstance(x, (int, float)) for x in default):
            default = " ".join(_num(x) for x in default)
        elif isinstance(default, (int, float)) and not isinstance(default, bool):
            default = _num(default)
        choices = f.metadata.get("choices")
        allowed = f"one of {', '.join(map(str, choices))}" if choices else _range_text(f.metadata)
        parts = [p for p in (allowed, f"default: {default}") if p]
        return f"{f.metadata.get('doc', '')} ({'; '.join(parts)})".lstrip()

    def replace(self: T, **changes: Any) -> T:
        """A copy with some fields changed (validated); unknown names are an error."""
        return type(self).from_dict({**self.to_dict(), **changes})

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            if isinstance(v, Config):
                v = v.to_dict()
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out


# --- value checking --------------------------------------------------------------------------
def _describe(tp: Any) -> str:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (Union, types.UnionType):
        return " or ".join(_describe(a) for a in args)
    if tp is type(None):
        return "null"
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_describe(args[0]).split()[-1]}s"
        return f"a list of {len(args)} {_describe(args[0]).split()[-1]}s"
    if dataclasses.is_dataclass(tp):
        return "a table"
    return {float: "a number", int: "an integer", bool: "true/false", str: "a string"}.get(
        tp, str(tp)
    )


def _range_text(meta: Any) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is None and hi is None:
        return ""
    lo = -math.inf if lo is None else lo
    hi = math.inf if hi is None else hi
    return _bounds_text(lo, hi, meta.get("unit") or "", bool(meta.get("lo_open")))


def check_value(where: str, v: Any, tp: Any, meta: Any) -> Any:
    """``v`` checked against type ``tp`` and the field's range/choices; lists become tuples."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (Union, types.UnionType):
        if v is None and type(None) in args:
            return None
        last: ConfigError | None = None
        for a in args:
            if a is type(None):
                continue
            try:
                return check_value(where, v, a, meta)
            except ConfigError as e:
                last = e
                if _type_ok(v, a):  # right type, wrong value: that message is the useful one
                    raise
        rng = _range_text(meta)
        within = f" ({rng})" if rng else ""
        raise ConfigError(f"{where} must be {_describe(tp)}{within}, got {v!r}") from last
    if origin is tuple:
        if not isinstance(v, (list, tuple)):
            raise ConfigError(f"{where} must be {_describe(tp)}, got {v!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            elem = [args[0]] * len(v)
        else:
            if len(v) != len(args):
                raise ConfigError(f"{where} must be {_describe(tp)}, got {len(v)}: {v!r}")
            elem = list(args)
        return tuple(
            check_value(f"{where}[{i}]", x, t, meta)
            for i, (x, t) in enumerate(zip(v, elem, strict=True))
        )
    if isinstance(tp, type) and issubclass(tp, Config):
        if isinstance(v, tp):
            return v
        if isinstance(v, dict):
            return tp.from_dict(v)
        raise ConfigError(f"{where} must be a table of keys, got {v!r}")
    if tp is dict or origin is dict:  # a table of named entries (keys text; values: _check)
        if not isinstance(v, dict) or not all(isinstance(k, str) for k in v):
            raise ConfigError(f"{where} must be a table of keys, got {v!r}")
        return dict(v)
    if tp is bool:
        if not isinstance(v, bool):
            raise ConfigError(f"{where} must be true or false, got {v!r}")
        return v
    if tp in (int, float):
        if not _type_ok(v, tp):
            raise ConfigError(
                f"{where} must be {'an integer' if tp is int else 'a number'}, got {v!r}"
            )
        x: Any = int(v) if tp is int else float(v)
        lo, hi = meta.get("lo"), meta.get("hi")
        below = lo is not None and (x <= lo if meta.get("lo_open") else x < lo)
        if not math.isfinite(x) or below or (hi is not None and x > hi):
            rng = _range_text(meta)
            raise ConfigError(f"{where} must be {rng or 'finite'}, got {v!r}")
    elif tp is str:
        if not isinstance(v, str):
            raise ConfigError(f"{where} must be a string, got {v!r}")
        x = v
    else:  # pragma: no cover - programming error
        raise ConfigError(f"{where}: unsupported type {tp}")
    choices = meta.get("choices")
    if choices and x not in choices:
        raise ConfigError(f"{where} must be one of {', '.join(map(str, choices))}; got {v!r}")
    return x


def _type_ok(v: Any, tp: Any) -> bool:
    # NumPy scalars count as numbers (values read from HDF5 attributes or drawn by a Generator)
    if tp is int:
        return isinstance(v, (int, np.integer)) and not isinstance(v, bool)
    if tp is float:
        return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
    if tp is str:
        return isinstance(v, str)
    if tp is bool:
        return isinstance(v, bool)
    return typing.get_origin(tp) is tuple and isinstance(v, (list, tuple))


def _num(x: float) -> str:
    """``x`` as text: an integer in full (``9223372036854775807``), else ``:g`` (``0.2``)."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 2**64 else f"{x:g}"


def _bounds_text(lo: float, hi: float, unit: str, lo_open: bool = False) -> str:
    u = f" {unit}" if unit else ""
    if math.isfinite(lo) and math.isfinite(hi):
        return f"in {'(' if lo_open else '['}{_num(lo)}, {_num(hi)}]{u}"
    if math.isfinite(lo):
        return f"{'>' if lo_open else '>='} {_num(lo)}{u}"
    if math.isfinite(hi):
        return f"<= {_num(hi)}{u}"
    return "finite"


def check_number(
    name: str,
    v: Any,
    lo: float = -math.inf,
    hi: float = math.inf,
    unit: str = "",
    *,
    lo_open: bool = False,
) -> float:
    """``v`` as a finite float in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``, for quantities
    that must be positive), else a ConfigError naming ``name`` and the range.

    The one range check for plain arguments (config fields use :func:`setting`; both are
    :func:`check_value`). Booleans and complex numbers are refused, as are strings (``"0.1"``):
    a number must be a real number.
    """
    return _checked(name, v, float, {"lo": lo, "hi": hi, "unit": unit, "lo_open": lo_open})


def check_int(name: str, v: Any, lo: int, hi: int) -> int:
    """``v`` as an int in ``[lo, hi]`` (a float with an integer value is refused)."""
    return _checked(name, v, int, {"lo": lo, "hi": hi})


def _checked(name: str, v: Any, tp: type, meta: dict[str, Any]) -> Any:
    try:
        return check_value(name, v, tp, meta)
    except ConfigError as e:
        e.param = name
        raise


def parse_value(text: str, what: str, param: str) -> Any:
    """A command-line value: JSON (a number, a list, true / false / null, a quoted string), else
    the text itself - a bare word or a path (``last``, ``runs/clm``). Empty text, or text that
    starts like JSON (a digit, a sign, a bracket, a quote) and does not parse, is a ConfigError
    naming ``what``."""
    t = text.strip()
    try:
        return json.loads(t)
    except json.JSONDecodeError:
        if not t or t[0] in "[{\"'+-." or t[0].isdigit():
            raise ConfigError(
                f"{what}: the value {text!r} must be JSON (a number or a list) or a bare word",
                param=param,
            ) from None
        return t


def parse_assignment(item: str, param: str, form: str = "KEY=VALUE") -> tuple[str, Any]:
    """``"KEY=VALUE"`` -> ``(KEY, value)`` (:func:`parse_value`); a ConfigError saying the
    ``form`` expected when there is no ``=`` or no key."""
    key, eq, value = str(item).partition("=")
    if not eq or not key.strip():
        raise ConfigError(f"{param} takes {form}, got {item!r}", param=param)
    return key.strip(), parse_value(value, item, param)


def parse_set(
    items: Any, given: Any = (), param: str = "set", form: str = "key=value"
) -> dict[str, Any]:
    """``KEY=VALUE`` items as ``{KEY: value}`` (:func:`parse_assignment`); a key given twice
    (or also otherwise, ``given``) is refused."""
    changes: dict[str, Any] = {}
    for item in items or ():
        key, value = parse_assignment(item, param, form)
        if key in changes or key in given:
            raise ConfigError(f"{param}: {key} is given twice; give each key once", param=param)
        changes[key] = value
    return changes


def _spec_fields(spec: str, param: str, profiles: Any, example: str) -> dict[str, Any]:
    """The fields of a profile spec's text form - ``"lab"``, ``"lab,compute_frames=4"`` or
    ``"sensing_frames=3,jitter_frames=1"``, ``"ideal,shift_px=[1,0]"`` - as a dict, a leading
    profile name under ``"profile"``, the rest read by :func:`parse_set` (a comma inside a
    ``[...]`` list belongs to its value)."""
    parts = [p.strip() for p in re.split(r",(?![^\[]*\])", spec) if p.strip()]
    head = {"profile": parts.pop(0)} if parts and "=" not in parts[0] else {}
    form = f"a profile name ({', '.join(profiles)}) optionally followed by ,key=value overrides "
    return {**head, **parse_set(parts, head, param, f"{form}({example})")}


def profile_spec(spec: Any, cls: type[T], profiles: dict[str, T], param: str, example: str) -> T:
    """A ``cls`` from a profile spec (``--delay``, ``--camera``): None (the first profile), a
    ``cls``, a profile name, its text form with ``,key=value`` overrides
    (``"lab,compute_frames=4"``) or a dict of fields
    (``"profile"``: the base). Overridden fields name the result ``custom``; a ConfigError names
    ``param`` and what is allowed."""
    names = ", ".join(profiles)
    if spec is None:
        return next(iter(profiles.values()))
    if isinstance(spec, cls):
        return spec
    if isinstance(spec, str):
        if spec in profiles:
            return profiles[spec]
        if "," not in spec and "=" not in spec:
            raise ConfigError(f"{param} profile must be one of {names}, got {spec!r}", param=param)
        spec = _spec_fields(spec, param, profiles, example)
    if not isinstance(spec, dict):
        raise ConfigError(
            f"{param} must be a profile name ({names}), a dict of {cls.__name__} fields or a "
            f"{cls.__name__}, got {type(spec).__name__}",
            param=param,
        )
    fields = dict(spec)
    profile = fields.pop("profile", next(iter(profiles)))
    if not isinstance(profile, str) or profile not in profiles:
        raise ConfigError(f"{param} profile must be one of {names}, got {profile!r}", param=param)
    unknown = sorted(set(fields) - set(cls.field_names()))
    if unknown:
        raise ConfigError(
            f"unknown {param} key(s) {unknown}; allowed: profile, {', '.join(cls.field_names())}",
            param=param,
        )
    base = profiles[profile]
    return base.replace(**{"name": "custom", **fields}) if fields else base
