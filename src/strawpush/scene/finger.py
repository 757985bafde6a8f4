"""Geometry of the TacTip-like tactile finger: a soft half-cone membrane carried by pins.

Finger frame ``F`` (site ``tcp``): origin at the camera lens on the cone axis; ``+x`` along the cone
axis toward the tip; ``+y`` the direction the membrane faces (the push direction); ``+z`` completes
a right-handed frame. All lengths in metres.

The membrane is the half (``y >= 0``) of a truncated cone: radius ``r_base`` at ``x = lens_offset``
(the membrane base ring, where it meets the rigid housing) tapering linearly to ``r_tip`` at
``x = lens_offset + length`` where a rounded tip closes it. Markers sit on a regular grid
(rows along the axis, columns around the half circumference) - the "linear pattern" of the TacTip.
Each marker is the inner tip of a pin: a soft pad on a spring-loaded slide joint along the local
inward surface normal (the Winkler-foundation picture of a gel-filled membrane). Pads are
capsules lying along the cone generatrix, two row spacings long so that they overlap their
neighbours and the collision surface stays smooth while the stem slides over it.

:func:`add_finger` writes the finger in MJCF - housing, membrane skin, camera, LED and the pins -
with ``dm_control.mjcf`` elements the caller passes in (the default asset's generator,
:mod:`strawpush.scene.asset`), so this module never imports dm_control; the pins' springs come
from :class:`~strawpush.scene.config.MembraneConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

from strawpush.core import constants as C
from strawpush.core.config import Config, setting
from strawpush.core.errors import ConfigError
from strawpush.core.spatial import mat_to_quat
from strawpush.scene.config import MembraneConfig
from strawpush.scene.layout import FINGER_BIT, FINGER_IN_FLANGE, FINGER_MOUNT, PLANT_BIT

__all__ = [
    "PIN_ARMATURE",
    "PIN_MASS",
    "FingerGeometry",
    "PinLayout",
    "Surface",
    "add_finger",
    "membrane_mesh",
    "zone_of",
]


class Surface(NamedTuple):
    """Points of the membrane's rest surface (finger frame) and their frames: arrays of shape
    (..., 3), the shape of the axial positions and angles they were taken at."""

    point: np.ndarray  # on the rest surface [m]
    normal: np.ndarray  # unit outward surface normal
    axial: np.ndarray  # unit generatrix direction (toward the tip)


class PinLayout(NamedTuple):
    """Per-pin geometry in the finger frame; arrays have shape (n_pins, ...)."""

    position: np.ndarray  # (n, 3) rest position of the pad's outer surface point [m]
    normal: np.ndarray  # (n, 3) unit outward surface normal
    axial: np.ndarray  # (n, 3) unit generatrix direction (toward the tip)
    row: np.ndarray  # (n,) row index (0 = base)
    col: np.ndarray  # (n,) column index
    theta: np.ndarray  # (n,) angle around the axis from +y toward +z [rad]


@dataclass(frozen=True)
class FingerGeometry(Config):
    """Dimensions of the finger. Defaults resemble a TacTip-style half-cone fingertip."""

    SECTION: ClassVar[str] = "finger"

    lens_offset: float = setting(0.012, lo=0.0, lo_open=True, unit="m")  # lens to base ring
    length: float = setting(0.050, lo=0.0, lo_open=True, unit="m")  # membrane length (axis)
    r_base: float = setting(0.024, lo=0.0, lo_open=True, unit="m")  # radius at the base ring
    r_tip: float = setting(0.003, lo=0.0, lo_open=True, unit="m")  # radius at the tip
    n_rows: int = setting(10, lo=2)
    n_cols: int = setting(7, lo=2)
    # the half cone covers |theta| <= theta_max
    theta_max: float = setting(
        float(np.deg2rad(80.0)), lo=0.0, hi=np.pi / 2, lo_open=True, unit="rad"
    )

    def _check(self) -> None:
        if self.r_tip >= self.r_base:
            raise ConfigError(
                f"finger.r_tip ({self.r_tip}) must be smaller than finger.r_base ({self.r_base})"
            )

    # --- shape -------------------------------------------------------------------------------
    @property
    def x_base(self) -> float:
        return self.lens_offset

    @property
    def x_tip(self) -> float:
        return self.lens_offset + self.length

    @property
    def slope(self) -> float:
        """dr/dx magnitude of the cone flank."""
        return (self.r_base - self.r_tip) / self.length

    @property
    def half_angle(self) -> float:
        """Cone half-angle [rad]: the angle between the flank and the axis."""
        return float(np.arctan(self.slope))

    def radius(self, x: np.ndarray | float) -> np.ndarray:
        """Membrane radius at axial position(s) ``x`` (finger frame, clipped to the membrane)."""
        xc = np.clip(x, self.x_base, self.x_tip)
        return self.r_base - self.slope * (xc - self.x_base)

    def contact_point(self, x: float, facing: int, stem_radius: float) -> np.ndarray:
        """The point (finger frame [m]) of the contact line - the axis the residual rotation
        turns about - for a stem of ``stem_radius`` touching at ``x`` on the ``facing`` side:
        on the stem's axis, where the membrane meets it."""
        return np.array([x, facing * (float(self.radius(x)) + stem_radius), 0.0])

    @property
    def row_spacing(self) -> float:
        return self.length / self.n_rows

    def row_x(self) -> np.ndarray:
        """Axial positions of the pin rows (centres of equal bins along the membrane)."""
        return self.x_base + (np.arange(self.n_rows) + 0.5) * self.row_spacing

    def col_theta(self) -> np.ndarray:
        return np.linspace(-self.theta_max, self.theta_max, self.n_cols)

    def surface(self, x: np.ndarray | float, theta: np.ndarray | float) -> Surface:
        """The rest surface at axial positions ``x`` [m] and angles ``theta`` [rad] (around the
        axis from +y toward +z; ``theta = 0`` is the ridge facing the push)."""
        r = self.radius(x)
        c, s = np.cos(theta), np.sin(theta)
        k = self.slope
        point = np.stack([x, r * c, r * s], axis=-1)
        normal = np.stack([np.full_like(x, k), c, s], axis=-1) / np.sqrt(1 + k * k)
        axial = np.stack([np.ones_like(x), -k * c, -k * s], axis=-1) / np.sqrt(1 + k * k)
        return Surface(point, normal, axial)

    def pins(self) -> PinLayout:
        xs, ths = np.meshgrid(self.row_x(), self.col_theta(), indexing="ij")
        rows, cols = np.meshgrid(np.arange(self.n_rows), np.arange(self.n_cols), indexing="ij")
        xs, ths = xs.ravel(), ths.ravel()
        return PinLayout(*self.surface(xs, ths), rows.ravel(), cols.ravel(), ths)

    # --- contact zones -----------------------------------------------------------------------
    def zone_location(self, zone: int) -> float:
        """Nominal initial contact location [m from the lens] for contact zone 1, 2 or 3.

        Zone 1: between the middle and the tip; zone 2: between the middle and the base;
        zone 3: near the middle (centre line across the finger).
        """
        return self.x_base + {1: 0.70, 2: 0.30, 3: 0.50}[zone] * self.length


def zone_of(geom: FingerGeometry, location: float) -> int:
    """Contact zone (1, 2, 3) of a contact location [m from the lens]; 0 if NaN (no contact).

    Contacts just beyond the membrane's ends (on the rounded tip, or at the base ring) belong to
    the zone on that side: 1 beyond the tip, 2 behind the base.
    """
    u = (location - geom.x_base) / geom.length
    if not np.isfinite(u):
        return 0
    if abs(u - 0.5) <= 0.1:
        return 3
    return 1 if u > 0.5 else 2


# --- the finger in MJCF ---------------------------------------------------------------------
#: A ``dm_control.mjcf`` element (typed loosely: naming the type would import dm_control).
MjcfElement = Any

#: Pads are nearly massless (the membrane's inertia is the joint armature), so gravity sags them
#: by mass * g / stiffness = 1.6 um only, whatever the finger's orientation.
PIN_MASS = 1e-5
PIN_ARMATURE = 0.002

_DARK = [0.15, 0.15, 0.17, 1]


def membrane_mesh(
    geom: FingerGeometry, n_ax: int = 12, n_th: int = 16
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of the visual half-cone membrane surface (finger frame)."""
    xs, ths = np.meshgrid(
        np.linspace(geom.x_base, geom.x_tip, n_ax), np.linspace(-np.pi / 2, np.pi / 2, n_th)
    )
    verts = geom.surface(xs.T, ths.T).point.reshape(-1, 3)
    a = (np.arange(n_ax - 1)[:, None] * n_th + np.arange(n_th - 1)).ravel()  # quad corners
    b, c, d = a + 1, a + n_th, a + n_th + 1
    faces = np.stack([np.stack([a, c, b], 1), np.stack([b, c, d], 1)], 1).reshape(-1, 3)
    return verts, faces


def add_finger(
    flange: MjcfElement, geom: FingerGeometry, mem: MembraneConfig, mjcf_root: MjcfElement
) -> None:
    """Attach the tactile finger (housing, pins, camera, LED) to the flange body."""
    finger = flange.add(
        "body",
        name=C.FINGER_BODY,
        pos=FINGER_MOUNT,
        quat=mat_to_quat(FINGER_IN_FLANGE),
        gravcomp=1,
    )
    # The finger frame origin is the camera lens (site "tcp").
    finger.add("site", name=C.TCP_SITE, pos=[0, 0, 0], size=[0.002], rgba=[1, 0, 0, 1])
    finger.add("inertial", pos=[-0.015, 0, 0], mass=0.15, diaginertia=[8e-5, 8e-5, 8e-5])
    _add_housing(finger, geom, mjcf_root)
    _add_skin_and_optics(finger, geom, mjcf_root)
    _add_pins(finger, geom, mem)


def _add_housing(finger: MjcfElement, geom: FingerGeometry, mjcf_root: MjcfElement) -> None:
    """Bracket, camera housing and the rigid flat back of the half cone (collision shells)."""
    # Bracket from the flange down to the camera housing, and the housing itself (camera, LED),
    # from behind the lens to the membrane base ring.
    flange_in_finger = -FINGER_IN_FLANGE.T @ FINGER_MOUNT
    rigid = {"rgba": _DARK, "contype": FINGER_BIT, "conaffinity": PLANT_BIT, "group": 1, "mass": 0}
    finger.add(
        "geom",
        name="finger_bracket",
        type="box",
        size=[0.012, 0.02, 0.5 * flange_in_finger[2]],
        pos=[flange_in_finger[0] + 0.005, 0, 0.5 * flange_in_finger[2]],
        **{**rigid, "contype": 0, "conaffinity": 0},
    )
    finger.add(
        "geom",
        name="finger_housing",
        type="cylinder",
        size=[geom.r_base + 0.003, 0.5 * (geom.x_base + 0.02)],
        pos=[0.5 * (geom.x_base - 0.02), 0, 0],
        zaxis=[1, 0, 0],
        **rigid,
    )
    # Rigid flat back of the half cone (the cut plane, a trapezoid following the cone's radius),
    # so plants behind the finger cannot pass through it.
    ends = ((geom.x_base, geom.r_base), (geom.x_tip, geom.r_tip))
    back = [[x, y, z] for x, r in ends for z in (-r, r) for y in (-0.003, -0.0003)]
    mjcf_root.asset.add("mesh", name="finger_back_mesh", vertex=np.asarray(back).ravel())
    finger.add(
        "geom",
        name="finger_back",
        type="mesh",
        mesh="finger_back_mesh",
        **rigid,
    )


def _add_skin_and_optics(finger: MjcfElement, geom: FingerGeometry, mjcf_root: MjcfElement) -> None:
    """The visual membrane skin, the internal camera at the lens and the LED beside it."""
    verts, faces = membrane_mesh(geom)
    mjcf_root.asset.add(
        "mesh",
        name="membrane_mesh",
        vertex=np.asarray(verts).ravel(),
        face=np.asarray(faces).ravel(),
    )
    finger.add(
        "geom",
        name="membrane_skin",
        type="mesh",
        mesh="membrane_mesh",
        rgba=[0.05, 0.05, 0.05, 0.35],
        contype=0,
        conaffinity=0,
        group=2,
        mass=0,
    )
    # Camera at the lens, looking along +x (MuJoCo cameras look along their -z).
    finger.add(
        "camera",
        name=C.FINGER_CAMERA,
        pos=[0, 0, 0],
        xyaxes=[0, -1, 0, 0, 0, 1],
        fovy=130,
    )
    finger.add(
        "light",
        name=C.FINGER_LIGHT,
        pos=[0.004, 0, 0],
        dir=[1, 0, 0],
        directional=False,
        castshadow=False,
        diffuse=[0.9, 0.9, 0.85],
        cutoff=80,
        attenuation=[0.2, 10, 0],
    )


def _add_pins(finger: MjcfElement, geom: FingerGeometry, mem: MembraneConfig) -> None:
    """One body per marker pin: a spring-loaded slide joint, a capsule pad and the marker."""
    pins = geom.pins()
    half_len = geom.row_spacing  # capsules overlap their neighbours by one row
    for i in range(len(pins.position)):
        rr, cc = int(pins.row[i]), int(pins.col[i])
        n, ax = pins.normal[i], pins.axial[i]
        t = np.cross(n, ax)
        R = np.stack([ax, t, n], axis=1)  # pin frame: x along generatrix, z outward normal
        centre = pins.position[i] - n * mem.pad_radius
        body = finger.add("body", name=f"{C.PIN_PREFIX}_{rr}_{cc}", pos=centre, quat=mat_to_quat(R))
        body.add(
            "joint",
            name=f"{C.PIN_PREFIX}_{rr}_{cc}",
            type="slide",
            axis=[0, 0, -1],
            stiffness=mem.stiffness,
            damping=mem.damping,
            armature=PIN_ARMATURE,
            range=[-0.0005, mem.travel],
            limited=True,
        )
        # Capsule pad along the generatrix, twice the row spacing long, so that each point of
        # the surface is covered by two pads and the stem slides without catching on pad ends.
        body.add(
            "geom",
            name=f"{C.PIN_PREFIX}_{rr}_{cc}",
            type="capsule",
            size=[mem.pad_radius, half_len],
            zaxis=[1, 0, 0],
            mass=PIN_MASS,
            friction=[mem.friction, 0.005, 0.0001],
            condim=3,
            contype=FINGER_BIT,
            conaffinity=PLANT_BIT,
            rgba=[0.85, 0.85, 0.8, 1],
            group=2,
        )
        # The marker: a white dot on the inner surface (what the internal camera sees).
        body.add(
            "site",
            name=f"marker_{rr}_{cc}",
            pos=[0, 0, -mem.pad_radius],
            size=[0.0008],
            rgba=[1, 1, 1, 1],
            group=3,
        )
