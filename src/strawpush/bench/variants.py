"""Scene variants of the benchmark: the same cases on a scene nobody tuned on.

A variant is a comma list of named variants (:data:`VARIANTS`) and ``KEY=VALUE`` settings of the
scene keys in :data:`KEYS` (TaskOptions fields), applied in order, each key once:

* ``KEY=0.04``: the value itself (``berry_mass=0.04``: 40 g berries);
* ``KEY=x0.5``: a factor on the benchmark's value (its ``scene`` setting, else the TaskOptions
  default: ``stem_stiffness=x0.5`` halves the default stem stiffness);
* ``KEY=+0.003`` / ``KEY=-0.003``: added to it (``contact_offset=+0.003``: the contact 3 mm
  toward the tip, the cone axis pointing from the lens to the tip).

The result (:meth:`Variant.resolve`) is a value per key. ``stem_stiffness`` and
``contact_offset`` are the *centres* of the per-trial variation
(:func:`strawpush.bench.experiments.trial_options`: +-10 % stiffness, +-1 mm offset), so a variant's
trials vary about it as the nominal ones do; the other keys are set on every trial. A benchmark
folder records the variant and its resolved values (``bench_config.json``), so resuming it with
another variant - or after a default it was resolved from changed - is refused.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from strawpush.core.errors import ConfigError
from strawpush.scene.config import MembraneConfig, StemConfig

__all__ = ["KEYS", "VARIANTS", "Variant", "parse_variant"]

#: the named variants (issue 15: the generalisation table)
VARIANTS: dict[str, str] = {
    "stem_soft": "stem_stiffness=x0.5",
    "stem_stiff": "stem_stiffness=x2",
    "berry_40g": "berry_mass=0.04",
    "membrane_soft": "membrane_stiffness=x0.67",
    "membrane_stiff": "membrane_stiffness=x1.5",
    "contact_tip": "contact_offset=+0.003",
}

#: the scene keys a variant may set, with the value a factor or a shift applies to when the
#: benchmark sets none (None: no single default - berries keep their own masses)
KEYS: dict[str, float | None] = {
    "stem_stiffness": StemConfig.stiffness,
    "stem_damping": StemConfig.damping,
    "berry_mass": None,
    "membrane_stiffness": MembraneConfig.stiffness,
    "contact_offset": 0.0,
    "jitter": 0.0,
}


@dataclass(frozen=True)
class Variant:
    """A parsed variant: its canonical spec and its ``(key, op, value)`` settings, op one of
    ``=`` (the value), ``x`` (a factor), ``+`` (a shift)."""

    spec: str
    settings: tuple[tuple[str, str, float], ...]

    def resolve(self, scene: Mapping[str, Any] | None = None) -> dict[str, float]:
        """The value of every key the variant sets, over the benchmark's ``scene`` settings."""
        scene = scene or {}
        out: dict[str, float] = {}
        for key, op, v in self.settings:
            if op == "=":
                out[key] = v
                continue
            base = scene.get(key, KEYS[key])
            if base is None:
                raise ConfigError(
                    f"variant {key}={op}{v:g}: {key} has no single default to scale or shift "
                    "(the berries keep their own masses); give the value itself, e.g. "
                    f"{key}=0.04",
                    param="variant",
                )
            out[key] = float(base) * v if op == "x" else float(base) + v
        return out


def _setting(item: str) -> tuple[str, str, float]:
    key, _, val = (p.strip() for p in item.partition("="))
    if key not in KEYS:
        raise ConfigError(
            f"variant {item!r}: unknown scene key {key!r}; choose from {', '.join(KEYS)} or a "
            f"named variant ({', '.join(VARIANTS)})",
            param="variant",
        )
    op = "x" if val[:1] in ("x", "*") else ("+" if val[:1] in ("+", "-") else "=")
    num = val[1:] if op == "x" else val
    try:
        v = float(num)
    except ValueError:
        raise ConfigError(
            f"variant {item!r}: the value must be a number, xFACTOR or +SHIFT/-SHIFT "
            "(e.g. stem_stiffness=x0.5, berry_mass=0.04, contact_offset=+0.003)",
            param="variant",
        ) from None
    if op == "x" and not v > 0:
        raise ConfigError(f"variant {item!r}: the factor must be > 0", param="variant")
    return key, op, v


def parse_variant(spec: str | None) -> Variant | None:
    """``stem_soft``, ``stem_stiffness=x0.5,berry_mass=0.04``, ``stem_soft,berry_40g`` ... ->
    :class:`Variant` (None for None or an empty spec); ConfigError(param="variant") when bad."""
    items = [p.strip() for p in ("" if spec is None else str(spec)).split(",") if p.strip()]
    if not items:
        return None
    settings: list[tuple[str, str, float]] = []
    for item in items:
        if "=" in item:
            settings.append(_setting(item))
        elif item in VARIANTS:
            settings += [_setting(p) for p in VARIANTS[item].split(",")]
        else:
            raise ConfigError(
                f"unknown variant {item!r}; choose from {', '.join(VARIANTS)} or give "
                "KEY=VALUE settings",
                param="variant",
            )
    keys = [k for k, _, _ in settings]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:
        raise ConfigError(f"variant {spec!r} sets {twice} more than once", param="variant")
    return Variant(",".join(items), tuple(settings))
