"""The tactile finger a dataset or a task runs on: membrane model, dot pattern, renderer backend.

Three choices; the defaults (:data:`FINGER_DEFAULTS`) are the realistic finger, the sheared
shell with the dense dots:

* ``membrane``: ``shear`` (the sheared shell, docs/scene.md) | ``pins`` (the pin lattice);
* ``dots``: ``dense`` (``TactileStyle()``, the 144-dot pattern and its optics,
  docs/tactile.md) | ``pins`` (:meth:`TactileStyle.pins`, a dot on every pin tip);
* ``renderer``: ``analytic`` (NumPy) | ``offscreen`` (MuJoCo OpenGL,
  :class:`~strawpush.sim.render_offscreen.OffscreenTactileRenderer`).

:func:`finger_record` is what a dataset records, all three choices, always;
:func:`recorded_finger` reads them back and refuses a record without them.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from typing import Any

from strawpush.core.errors import ConfigError, DatasetError
from strawpush.scene.config import MEMBRANE_MODELS
from strawpush.scene.finger import FingerGeometry
from strawpush.sim.dots import PATTERNS
from strawpush.sim.render_offscreen import RENDER_BACKENDS, OffscreenTactileRenderer
from strawpush.sim.tactile import TactileRenderer, TactileStyle

__all__ = [
    "FINGER_CHOICES",
    "FINGER_DEFAULTS",
    "check_finger",
    "finger_record",
    "finger_renderer",
    "finger_style",
    "recorded_finger",
]

#: the allowed values of each choice
FINGER_CHOICES: dict[str, tuple[str, ...]] = {
    "membrane": MEMBRANE_MODELS,
    "dots": PATTERNS,
    "renderer": RENDER_BACKENDS,
}
#: the finger a task or a new dataset gets unless told otherwise: the sheared shell (its own
#: friction, 0.3) with the dense dots
FINGER_DEFAULTS: dict[str, str] = {"membrane": "shear", "dots": "dense", "renderer": "analytic"}

_OFFSCREEN: OrderedDict = OrderedDict()  # OpenGL renderers, one per (geometry, style)


def check_finger(kind: str, value: Any, param: str) -> str:
    """``value`` if it is one of the ``kind`` choices, else a ConfigError naming ``param`` and
    the allowed values."""
    allowed = FINGER_CHOICES[kind]
    if not isinstance(value, str) or value not in allowed:
        raise ConfigError(
            f"{param} must be one of {', '.join(allowed)}; got {value!r}", param=param
        )
    return value


def finger_record(membrane: str, dots: str, renderer: str) -> dict[str, str]:
    """What a dataset records of its finger: all three choices (checked)."""
    given = {"membrane": membrane, "dots": dots, "renderer": renderer}
    return {k: check_finger(k, v, k) for k, v in given.items()}


def recorded_finger(record: Mapping[str, Any], what: str = "the record") -> dict[str, str]:
    """The finger a record (a dataset's config, an item's ``finger`` attributes) was made on:
    its ``membrane`` / ``dots`` / ``renderer`` keys; a DatasetError naming ``what`` when it
    lacks one (made before strawpush recorded the finger: regenerate it)."""
    missing = [k for k in FINGER_DEFAULTS if k not in record]
    if missing:
        raise DatasetError(
            f"{what} does not record its finger ({', '.join(missing)} missing): it was made "
            "before strawpush recorded the finger; regenerate it with this strawpush"
        )
    return {k: str(record[k]) for k in FINGER_DEFAULTS}


def finger_style(dots: str = FINGER_DEFAULTS["dots"], **overrides: Any) -> TactileStyle:
    """The image style of dot pattern ``dots`` (``dense``: ``TactileStyle()``; ``pins``:
    ``TactileStyle.pins()``) with ``overrides`` (e.g. ``noise_std``)."""
    check_finger("dots", dots, "dots")
    return TactileStyle(**overrides) if dots == "dense" else TactileStyle.pins(**overrides)


def finger_renderer(backend: str, geometry: FingerGeometry, style: TactileStyle) -> Any:
    """A tactile renderer of ``backend`` for ``geometry`` and ``style``.

    ``analytic``: a new :class:`TactileRenderer` (as before). ``offscreen``: one OpenGL renderer
    per (geometry, style) and process, reused (an OpenGL context per episode would cost more
    than the episode's images); a renderer holds no per-episode state."""
    check_finger("renderer", backend, "renderer")
    if backend == "analytic":
        return TactileRenderer(geometry, style)
    key = (geometry, style)
    r = _OFFSCREEN.get(key)
    if r is None:
        r = OffscreenTactileRenderer(geometry, style)
        _OFFSCREEN[key] = r
        while len(_OFFSCREEN) > 4:
            _OFFSCREEN.popitem(last=False)  # closed when no longer used (garbage-collected)
    else:
        _OFFSCREEN.move_to_end(key)
    return r
