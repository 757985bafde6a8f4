"""A drag rig: the fixed finger and a rod pressed into its membrane and dragged along it.

The rod stands in for a stem: a capsule named ``stem<plant>_rod`` (so
:meth:`strawpush.sim.physics.Physics.contact_state` counts it as that plant) that collides with
the finger only. A mocap body has no velocity, so MuJoCo's friction (velocity based) would never
act on a rod *being* the mocap body: the rod is a body on three slides, tied to a mocap target by
a stiff connect equality, and the caller moves the target (:func:`rod_target`). Used by the
membrane's tests and by ``experiments/membrane_slide.py`` (marker shear against friction).
"""

from __future__ import annotations

import mujoco
import numpy as np

from strawpush.core import constants as C
from strawpush.scene.build import build_spec, set_home_key
from strawpush.scene.config import MembraneConfig, SceneConfig
from strawpush.scene.finger import FingerGeometry, PinLayout, Surface
from strawpush.scene.layout import FINGER_BIT, HOME_TCP_POS, PLANT_BIT
from strawpush.scene.plants import remove_plants

__all__ = [
    "DRAG_ROD",
    "DRAG_TARGET",
    "add_drag_rod",
    "drag_rig_spec",
    "patch_shear",
    "rod_target",
]

#: Names of the rod's body (its slides are ``drag_rod_0..2``) and of its mocap target.
DRAG_ROD = "drag_rod"
DRAG_TARGET = "drag_target"


def add_drag_rod(
    spec: mujoco.MjSpec,
    pos: np.ndarray,
    radius: float,
    friction: float,
    half_length: float = 0.015,
    plant: int = 0,
) -> None:
    """Add the rod (a capsule along world z on three slides, 10 g, gravity compensated) at
    ``pos`` [m, world] and its mocap target ``DRAG_TARGET`` there, tied by a connect (time
    constant 5 ms); the rod collides with the finger's geoms only, its body never with the
    finger body."""
    spec.worldbody.add_body(name=DRAG_TARGET, mocap=True, pos=list(pos))
    rod = spec.worldbody.add_body(name=DRAG_ROD, pos=list(pos), gravcomp=1)
    for i, axis in enumerate(np.eye(3)):
        rod.add_joint(name=f"{DRAG_ROD}_{i}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
    rod.add_geom(
        name=f"{C.STEM_PREFIX}{plant}_rod",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        size=[radius, half_length, 0.0],
        mass=0.01,
        friction=[friction, 0.005, 0.0001],
        contype=PLANT_BIT,
        conaffinity=FINGER_BIT,
    )
    spec.add_equality(
        type=mujoco.mjtEq.mjEQ_CONNECT,
        name1=DRAG_ROD,
        name2=DRAG_TARGET,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        solref=[0.005, 1.0],
    )
    spec.add_exclude(bodyname1=DRAG_ROD, bodyname2=C.FINGER_BODY)


def rod_target(ridge: Surface, radius: float, depth: float, along: float) -> np.ndarray:
    """World position [m] of the target for a rod of ``radius`` pressed ``depth`` into the rest
    surface at the ``ridge`` point and moved ``along`` the generatrix (the arm at home: the
    finger frame is the world's, shifted to ``HOME_TCP_POS``)."""
    p = ridge.point + (radius - depth) * ridge.normal + along * ridge.axial
    return HOME_TCP_POS + p


def drag_rig_spec(
    mem: MembraneConfig, radius: float = 0.0015, x: float | None = None
) -> tuple[mujoco.MjSpec, Surface]:
    """The single scene with ``mem``, its plants removed and a drag rod parked 1 mm off the
    ridge (``theta = 0``) ``x`` [m] from the lens (default: zone 3's centre); the ``home`` key
    holds the arm. Returns the spec and the ridge point the rod is pressed on, with its frame."""
    geom = FingerGeometry()
    ridge = geom.surface(geom.zone_location(3) if x is None else x, 0.0)
    spec = build_spec(SceneConfig(membrane=mem))
    remove_plants(spec)
    add_drag_rod(spec, rod_target(ridge, radius, -0.001, 0.0), radius, mem.friction)
    set_home_key(spec, spec.compile())
    return spec, ridge


def patch_shear(disp: np.ndarray, pins: PinLayout) -> float:
    """The contact patch's shear along the generatrix [m]: the markers' displacement ``disp``
    (n_pins, 3) along their ``axial`` direction, weighted by their inward travel (0 with no
    indentation)."""
    travel = np.clip(-np.einsum("ij,ij->i", disp, pins.normal), 0.0, None)
    shear = np.einsum("ij,ij->i", disp, pins.axial)
    return float(travel @ shear / travel.sum()) if travel.sum() > 1e-6 else 0.0
