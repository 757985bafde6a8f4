"""The tactile finger a dataset or a task runs on: membrane model, dot pattern, renderer backend.

One config, :class:`Finger`, spelled the same everywhere (a task's options, the generators, the
rigs, ``--membrane/--dots/--renderer``, a dataset's record); the defaults are the realistic
finger, the sheared shell with the dense dots:

* ``membrane``: ``shear`` (the sheared shell, docs/scene.md) | ``pins`` (the pin lattice);
* ``dots``: ``dense`` (``TactileStyle()``, the 144-dot pattern and its optics,
  docs/tactile.md) | ``pins`` (:meth:`TactileStyle.pins`, a dot on every pin tip);
* ``renderer``: ``analytic`` (NumPy) | ``offscreen`` (MuJoCo OpenGL,
  :class:`~strawpush.sim.render_offscreen.OffscreenTactileRenderer`);
* ``unit``: which one of the fingers built to that design (:data:`UNITS`, :class:`FingerUnit`):
  ``nominal`` (the design itself) | ``pseudo_real`` (a held-out unit no shipped model was
  trained on, the simulator's stand-in for a real finger: a softer, grippier membrane, its own
  dot printing, camera mounting and LEDs, seen through the ``real`` camera; docs/tactile.md).

A dataset records the first three, always (:meth:`Finger.to_dict`), and the unit when it is not
``nominal``; :meth:`Finger.recorded` reads them back and refuses a record without the three.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from strawpush.core.config import Config, setting
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.scene.config import MEMBRANE_MODELS, MembraneConfig
from strawpush.scene.finger import FingerGeometry
from strawpush.sim.camera import CameraModel, camera_from
from strawpush.sim.dots import PATTERNS
from strawpush.sim.render_offscreen import RENDER_BACKENDS, OffscreenTactileRenderer
from strawpush.sim.tactile import TactileRenderer, TactileStyle

__all__ = ["UNITS", "Finger", "FingerUnit"]


@dataclass(frozen=True)
class FingerUnit(Config):
    """How one built finger differs from the design: its membrane (stiffness and friction, in
    the simulated physics), its printed dots, its camera's mounting, its LEDs, and the camera
    it is seen through (all 1 / 0 / ``ideal``: the design itself, ``nominal``)."""

    SECTION: ClassVar[str] = "finger_unit"

    name: str = "nominal"
    #: the membrane's normal and shear stiffness over the design's (the physics)
    stiffness_scale: float = setting(1.0, lo=0.5, hi=2.0)
    #: the membrane <-> plant friction over the model's own (the physics)
    friction_scale: float = setting(1.0, lo=0.5, hi=2.0)
    #: the dots' printing: position std [m], radius std (fraction), the unit's draw
    dot_jitter: float = setting(0.0, lo=0.0, hi=0.002, unit="m")
    dot_size_jitter: float = setting(0.0, lo=0.0, hi=0.3)
    dot_seed: int = setting(0, lo=0, hi=2**32 - 1)
    #: the LEDs: their gain on the dots and their glow on the interior, over the design's
    led_scale: float = setting(1.0, lo=0.3, hi=3.0)
    glow_scale: float = setting(1.0, lo=0.0, hi=3.0)
    #: the camera's mounting: its principal point off the design's [tactile px] (u right, v
    #: down; a camera turned ~0.5 deg per px)
    camera_offset_px: tuple[float, float] = setting((0.0, 0.0), lo=-4.0, hi=4.0, unit="px")
    #: the camera the unit is seen through when the task asks for ``ideal`` (the default)
    camera: str = setting("ideal", check=camera_from)


#: the finger units (``Finger.unit``): ``nominal`` is the design; ``pseudo_real`` the held-out
#: stand-in for a real finger (docs/tactile.md gives each value and why)
UNITS: dict[str, FingerUnit] = {
    "nominal": FingerUnit(),
    "pseudo_real": FingerUnit(
        name="pseudo_real",
        stiffness_scale=0.75,
        friction_scale=1.25,
        dot_jitter=0.0003,
        dot_size_jitter=0.15,
        dot_seed=22,
        led_scale=0.8,
        glow_scale=1.3,
        camera_offset_px=(0.8, -0.6),
        camera="real",
    ),
}


@functools.lru_cache(maxsize=8)  # dropped ones close when no longer used (garbage-collected)
def _renderer(backend: str, geometry: FingerGeometry, style: TactileStyle) -> Any:
    return (TactileRenderer if backend == "analytic" else OffscreenTactileRenderer)(geometry, style)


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
    unit: str = setting(
        "nominal",
        choices=tuple(UNITS),
        doc="which finger of the design: nominal, or pseudo_real (a held-out unit: membrane "
        "0.75x as stiff, friction 1.25x, jittered dots, camera offset, dimmer LEDs, the real "
        "camera; docs/tactile.md)",
    )

    #: the fields every record holds (``unit`` only when not nominal)
    RECORDED: ClassVar[tuple[str, ...]] = ("membrane", "dots", "renderer")

    @property
    def spec(self) -> FingerUnit:
        """The unit's :class:`FingerUnit`."""
        return UNITS[self.unit]

    def to_dict(self) -> dict[str, Any]:
        """The finger as records hold it: the three choices, and ``unit`` when not nominal."""
        d = super().to_dict()
        if self.unit == "nominal":
            del d["unit"]
        return d

    @classmethod
    def recorded(cls, record: Mapping[str, Any], what: str = "the record") -> Finger:
        """The finger a record (a dataset's config, an item's ``finger`` attributes) was made
        on; a DatasetError naming ``what`` when it lacks a choice (made before strawpush
        recorded the finger: regenerate it) or holds an unknown one."""
        missing = [k for k in cls.RECORDED if k not in record]
        if missing:
            raise DatasetError(
                f"{what} does not record its finger ({', '.join(missing)} missing): it was made "
                "before strawpush recorded the finger; regenerate it with this strawpush"
            )
        try:
            return cls(**{k: str(record[k]) for k in cls.field_names() if k in record})
        except ConfigError as e:
            raise DatasetError(f"{what}: {e}") from None

    def style(self, **overrides: Any) -> TactileStyle:
        """The image style of the dot pattern (``dense``: ``TactileStyle()``; ``pins``:
        ``TactileStyle.pins()``) as this unit shows it (its dots, LEDs and camera mounting),
        with ``overrides`` (e.g. ``noise_std``)."""
        st = TactileStyle(**overrides) if self.dots == "dense" else TactileStyle.pins(**overrides)
        u = self.spec
        if u == UNITS["nominal"]:
            return st
        du, dv = u.camera_offset_px
        return st.replace(
            dot_jitter=u.dot_jitter,
            dot_size_jitter=u.dot_size_jitter,
            dot_seed=u.dot_seed,
            led_gain=st.led_gain * u.led_scale,
            vignette=tuple(c * u.glow_scale for c in st.vignette),
            principal_u=st.principal_u + du / st.size,
            principal_v=min(st.principal_v + dv / st.size, 1.0),
        )

    def membrane_config(
        self, stiffness: float | None = None, friction: float | None = None
    ) -> MembraneConfig:
        """The simulated membrane of this finger: the model with ``stiffness`` [N/m] (None: the
        design's) and ``friction`` (None: the model's own), times the unit's scales (the shear
        stiffness too)."""
        u = self.spec
        base = MembraneConfig(model=self.membrane)
        k = base.stiffness if stiffness is None else float(stiffness)
        mu = base.friction if friction is None else float(friction)
        return base.replace(
            stiffness=k * u.stiffness_scale,
            friction=mu * u.friction_scale,
            shear_stiffness=base.shear_stiffness * u.stiffness_scale,
        )

    def camera(self, spec: Any = None) -> CameraModel:
        """The tactile camera a task on this finger sees through: ``spec``
        (:func:`~strawpush.sim.camera.camera_from`), or the unit's own camera when ``spec`` is
        ``ideal`` (the default; the ``pseudo_real`` unit: ``real``)."""
        cam = camera_from(spec)
        return camera_from(self.spec.camera) if cam.is_ideal else cam

    def make_renderer(self, geometry: FingerGeometry, style: TactileStyle | None = None) -> Any:
        """The tactile renderer of the backend (``analytic``: :class:`TactileRenderer`;
        ``offscreen``: MuJoCo OpenGL) for ``geometry`` and ``style`` (default: the dot
        pattern's, :meth:`style`).

        One renderer per (backend, geometry, style) and process, reused by every task and
        sample (its set-up - an OpenGL context, the reference image - would cost more than an
        episode's images); a renderer holds no per-episode state."""
        return _renderer(self.renderer, geometry, self.style() if style is None else style)
