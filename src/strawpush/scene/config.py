"""What a scene variant is made of: membrane, stems, berries and the scene as a whole.

Every config is a :class:`~strawpush.core.config.Config`: a frozen dataclass whose fields carry
their range and unit (:func:`~strawpush.core.config.setting`), checked on construction; an error
is a :class:`~strawpush.core.errors.ConfigError` naming the key (``membrane.stiffness``), what
was given and what is allowed. The same config and seed give the same scene, bit for bit.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from strawpush.core.config import Config, setting
from strawpush.core.errors import ConfigError

__all__ = [
    "DEFAULT_CLUSTER",
    "MAX_BERRIES",
    "MEMBRANE_MODELS",
    "MODEL_FRICTION",
    "SCENE_KINDS",
    "BerrySpec",
    "MembraneConfig",
    "SceneConfig",
    "StemConfig",
]


#: The membrane models :class:`MembraneConfig` offers (``model``).
MEMBRANE_MODELS: tuple[str, ...] = ("pins", "shear")

#: Each model's membrane <-> plant friction (silicone on a wire stem), as it was validated: the
#: pins with 0.12 (their pad rows also hold the stem back), the smooth shell with 0.3 (with 0.12
#: it lets the stem slide 20-21 mm and off the tip in zone 1; see docs/scene.md). A property of
#: the membrane, so :class:`MembraneConfig` and ``TaskOptions(finger=...)`` use it unless
#: a friction is given.
MODEL_FRICTION: dict[str, float] = {"pins": 0.12, "shear": 0.3}


@dataclass(frozen=True)
class MembraneConfig(Config):
    """Soft membrane: a smooth sheared shell (``model="shear"``, the default) or the pin lattice
    (``"pins"``, the old finger's).

    model: "shear" - one smooth collision shell on a compliant mount that friction shears
        (:mod:`strawpush.scene.build`; its marker field: :class:`strawpush.sim.physics.ShellField`);
        "pins" - every marker pin a capsule pad on a spring-loaded slide along its normal.
    stiffness: pin spring stiffness [N/m] (membrane stiffness per pin); the shell's normal
        stiffness is ``SHELL_PINS * stiffness`` (the pins a stem presses, as measured on the
        pin lattice).
    damping: pin damping [N s/m] (the shell's: ``SHELL_PINS * damping``).
    friction: sliding friction coefficient between membrane and plant; not given (None): the
        model's own (:data:`MODEL_FRICTION`: shear 0.3, pins 0.12), filled in on construction.
    travel: maximum inward pin (shell) travel [m].
    pad_radius: radius of each pin's capsule pad [m] ("pins" only).
    shear_stiffness: the shell's tangential (shear) stiffness [N/m] ("shear" only).
    spread: radius (Gaussian sigma) over which one contact moves the markers [m] ("shear" only).
    """

    SECTION: ClassVar[str] = "membrane"

    # above ~400 N/m the pads' spring outruns the 1/180 s step (measured: unstable at 500)
    stiffness: float = setting(60.0, lo=5.0, hi=400.0, unit="N/m")
    damping: float = setting(0.6, lo=0.0, hi=50.0, unit="N s/m")
    #: None: the model's own (MODEL_FRICTION), set in __post_init__ (a float once constructed)
    friction: float = setting(None, lo=0.0, hi=2.0)
    travel: float = setting(0.006, lo=0.001, hi=0.015, unit="m")
    pad_radius: float = setting(0.002, lo=0.0005, hi=0.005, unit="m")
    model: str = setting("shear", choices=MEMBRANE_MODELS)
    # 2000 N/m outran the 1/180 s step undamped (PhysicsError); 1000 held
    shear_stiffness: float = setting(150.0, lo=0.0, hi=1000.0, lo_open=True, unit="N/m")
    spread: float = setting(0.004, lo=0.001, hi=0.02, unit="m")

    def __post_init__(self) -> None:
        if self.friction is None:  # the model's own (an unknown model: its check names it)
            object.__setattr__(self, "friction", MODEL_FRICTION.get(self.model, 0.0))
        super().__post_init__()


@dataclass(frozen=True)
class StemConfig(Config):
    """Elastic wire stem: a chain of capsules, each node two stiff, damped bending hinges.

    stiffness: bending stiffness of each joint [N m/rad]; damping: [N m s/rad];
    segments x segment_length gives the stem length [m]; knots: segment indices that carry a knot.
    """

    SECTION: ClassVar[str] = "stem"

    stiffness: float = setting(0.05, lo=1e-4, hi=5.0, unit="N m/rad")
    damping: float = setting(0.002, lo=0.0, hi=1.0, unit="N m s/rad")
    radius: float = setting(0.0012, lo=0.0003, hi=0.004, unit="m")
    segments: int = setting(8, lo=4, hi=40)
    segment_length: float = setting(0.02, lo=0.004, hi=0.05, unit="m")
    knots: tuple[int, ...] = setting((2, 6), lo=0)

    def _check(self) -> None:
        for k in self.knots:
            if k >= self.segments:
                raise ConfigError(
                    f"stem.knots entries must be segment indices in [0, {self.segments}), got {k}"
                )


@dataclass(frozen=True)
class BerrySpec(Config):
    """One strawberry: anchor offset from the main stem's anchor, in the world frame [m].

    dx is along the cone axis (toward the finger tip), dy along the push direction, dz vertical.
    length_scale scales the stem length; mass in [kg] (20-30 g for real berries).
    """

    SECTION: ClassVar[str] = "berry"

    dx: float = setting(0.0, lo=-0.15, hi=0.15, unit="m")
    dy: float = setting(0.0, lo=-0.15, hi=0.15, unit="m")
    dz: float = setting(0.0, lo=-0.15, hi=0.15, unit="m")
    mass: float = setting(0.025, lo=0.005, hi=0.08, unit="kg")
    length_scale: float = setting(1.0, lo=0.5, hi=1.6)


#: Default cluster: the main berry (touched by the finger) and four neighbours around it.
DEFAULT_CLUSTER: tuple[BerrySpec, ...] = (
    BerrySpec(0.0, 0.0, 0.0, 0.025, 1.0),
    BerrySpec(0.028, 0.032, 0.0, 0.022, 0.85),
    BerrySpec(-0.022, 0.045, 0.0, 0.028, 1.1),
    BerrySpec(0.012, -0.035, 0.0, 0.024, 0.95),
    BerrySpec(0.060, 0.012, 0.0, 0.021, 0.8),
)

SCENE_KINDS: tuple[str, ...] = ("single", "cluster")
#: The most berries a scene may grow.
MAX_BERRIES = 12


@dataclass(frozen=True)
class SceneConfig(Config):
    """Everything that defines a scene variant. Validated on construction.

    kind: "single" (one berry) or "cluster" (``berries``, default five).
    facing: +1 - the membrane faces base +y and pushes go along +y; -1 - the same finger is
        mounted turned 180 degrees about its cone axis, the membrane faces -y and the plants are
        mirrored to that side (pushes along -y). The arm's home pose and the ``tcp`` frame are
        the same for both, so end-effector poses stay continuous.
    zone: initial contact zone of the main stem on the finger (1 tip side, 2 base side, 3 middle).
    berry_mass: when set, the mass of every berry [kg] (overrides the berries' own).
    contact_offset: extra shift of the main stem along the cone axis [m] (added to the zone's
        nominal location); ``jitter`` [m] randomly moves neighbours (seeded).
    seed: seeds the jitter; the same config and seed give the same scene.
    """

    SECTION: ClassVar[str] = "scene"

    kind: str = setting("single", choices=SCENE_KINDS)
    zone: int = setting(3, choices=(1, 2, 3))
    berries: tuple[BerrySpec, ...] = DEFAULT_CLUSTER
    stem: StemConfig = field(default_factory=StemConfig)
    membrane: MembraneConfig = field(default_factory=MembraneConfig)
    berry_mass: float | None = setting(None, lo=0.005, hi=0.08, unit="kg")
    contact_offset: float = setting(0.0, lo=-0.02, hi=0.02, unit="m")
    jitter: float = setting(0.0, lo=0.0, hi=0.02, unit="m")
    seed: int = setting(0, lo=0)
    facing: int = setting(1, choices=(1, -1))

    def _check(self) -> None:
        if not self.berries:
            raise ConfigError("a scene needs at least one berry (scene.berries is empty)")
        if self.kind == "cluster" and len(self.berries) < 2:
            raise ConfigError("a cluster scene needs at least 2 berries")
        if len(self.berries) > MAX_BERRIES:
            raise ConfigError(
                f"at most {MAX_BERRIES} berries are supported, got {len(self.berries)}"
            )

    def plant_berries(self) -> tuple[BerrySpec, ...]:
        """Berries actually grown: the main one only for "single"; jittered neighbours."""
        bs = self.berries[:1] if self.kind == "single" else self.berries
        rng = np.random.default_rng(self.seed)
        out = []
        for i, b in enumerate(bs):
            if self.berry_mass is not None:
                b = dataclasses.replace(b, mass=self.berry_mass)
            if i > 0 and self.jitter > 0:
                j = rng.uniform(-self.jitter, self.jitter, size=2)
                b = dataclasses.replace(b, dx=b.dx + j[0], dy=b.dy + j[1])
            out.append(b)
        return tuple(out)
