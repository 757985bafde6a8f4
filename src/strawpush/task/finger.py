"""The tactile finger a dataset or a task runs on: membrane model, dot pattern, renderer backend.

One config, :class:`Finger`, spelled the same everywhere (a task's options, the generators, the
rigs, ``--membrane/--dots/--renderer``, a dataset's record); the defaults are the realistic
finger, the sheared shell with the dense dots:

* ``membrane``: ``shear`` (the sheared shell, docs/scene.md) | ``pins`` (the pin lattice);
* ``dots``: ``dense`` (``TactileStyle()``, the 144-dot pattern and its optics,
  docs/tactile.md) | ``pins`` (:meth:`TactileStyle.pins`, a dot on every pin tip);
* ``renderer``: ``analytic`` (NumPy) | ``offscreen`` (MuJoCo OpenGL,
  :class:`~strawpush.sim.render_offscreen.OffscreenTactileRenderer`).

A dataset records all three, always (:meth:`Finger.to_dict`); :meth:`Finger.recorded` reads them
back and refuses a record without them.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from strawpush.core.config import Config, setting
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.scene.config import MEMBRANE_MODELS
from strawpush.scene.finger import FingerGeometry
from strawpush.sim.dots import PATTERNS
from strawpush.sim.render_offscreen import RENDER_BACKENDS, OffscreenTactileRenderer
from strawpush.sim.tactile import TactileRenderer, TactileStyle

__all__ = ["Finger"]

_RENDERERS: OrderedDict = OrderedDict()  # the renderers made, by (backend, geometry, style)


@dataclass(frozen=True)
class Finger(Config):
    """The simulated tactile finger: membrane model, dot pattern and image backend."""

    SECTION: ClassVar[str] = "finger"

    membrane: str = setting(
        "shear",
        choices=MEMBRANE_MODELS,
        doc="membrane model: the sheared shell (its own friction, 0.3) or the pin lattice (0.12; "
        "docs/scene.md)",
    )
    dots: str = setting(
        "dense",
        choices=PATTERNS,
        doc="dot pattern: the dense 144-dot pattern or a dot per pin (docs/tactile.md)",
    )
    renderer: str = setting(
        "analytic",
        choices=RENDER_BACKENDS,
        doc="tactile image backend: NumPy or MuJoCo OpenGL (MUJOCO_GL=egl)",
    )

    @classmethod
    def recorded(cls, record: Mapping[str, Any], what: str = "the record") -> Finger:
        """The finger a record (a dataset's config, an item's ``finger`` attributes) was made
        on; a DatasetError naming ``what`` when it lacks a choice (made before strawpush
        recorded the finger: regenerate it) or holds an unknown one."""
        missing = [k for k in cls.field_names() if k not in record]
        if missing:
            raise DatasetError(
                f"{what} does not record its finger ({', '.join(missing)} missing): it was made "
                "before strawpush recorded the finger; regenerate it with this strawpush"
            )
        try:
            return cls(**{k: str(record[k]) for k in cls.field_names()})
        except ConfigError as e:
            raise DatasetError(f"{what}: {e}") from None

    def style(self, **overrides: Any) -> TactileStyle:
        """The image style of the dot pattern (``dense``: ``TactileStyle()``; ``pins``:
        ``TactileStyle.pins()``) with ``overrides`` (e.g. ``noise_std``)."""
        return TactileStyle(**overrides) if self.dots == "dense" else TactileStyle.pins(**overrides)

    def make_renderer(self, geometry: FingerGeometry, style: TactileStyle | None = None) -> Any:
        """The tactile renderer of the backend (``analytic``: :class:`TactileRenderer`;
        ``offscreen``: MuJoCo OpenGL) for ``geometry`` and ``style`` (default: the dot
        pattern's, :meth:`style`).

        One renderer per (backend, geometry, style) and process, reused by every task and
        sample (its set-up - an OpenGL context, the reference image - would cost more than an
        episode's images); a renderer holds no per-episode state."""
        style = self.style() if style is None else style
        key = (self.renderer, geometry, style)
        r = _RENDERERS.get(key)
        if r is None:
            if self.renderer == "analytic":
                r = TactileRenderer(geometry, style)
            else:
                r = OffscreenTactileRenderer(geometry, style)
            _RENDERERS[key] = r
            while len(_RENDERERS) > 8:
                _RENDERERS.popitem(last=False)  # closed when no longer used (garbage-collected)
        else:
            _RENDERERS.move_to_end(key)
        return r
