"""The Franka Panda as an MJCF model: links, joints, position actuators and the flange.

:func:`add_panda` adds the arm to a ``dm_control.mjcf`` model from the numbers of
:mod:`strawpush.scene.panda` (DH table, masses, limits, gains); the asset's generator
(:mod:`strawpush.scene.asset`) calls it. This module never imports dm_control: the caller passes
the element.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from strawpush.core.constants import ARM_ACTUATORS, ARM_JOINTS, FLANGE_SITE
from strawpush.scene.panda import (
    ARMATURE,
    DH_A,
    DH_ALPHA,
    DH_D,
    FLANGE_A,
    FLANGE_D,
    JOINT_DAMPING,
    JOINT_LIMITS,
    KP,
    KV,
    LINK0_MASS,
    LINK_MASSES,
    TORQUE_LIMITS,
)

__all__ = ["add_panda"]

#: A ``dm_control.mjcf`` element (typed loosely: naming the type would import dm_control).
MjcfElement = Any

# --- MJCF builder -----------------------------------------------------------------------------
_WHITE = (0.95, 0.95, 0.95, 1.0)
_GREY = (0.25, 0.25, 0.27, 1.0)


def _body_frame(i: int) -> tuple[np.ndarray, np.ndarray]:
    """pos, quat of link ``i+1`` (0-based ``i``) in its parent's frame (DH, q = 0)."""
    a, d, alpha = DH_A[i], DH_D[i], DH_ALPHA[i]
    pos = np.array([a, -np.sin(alpha) * d, np.cos(alpha) * d])
    quat = np.array([np.cos(alpha / 2), np.sin(alpha / 2), 0.0, 0.0])
    return _clean(pos), _clean(quat)


def _clean(x: np.ndarray) -> np.ndarray:
    """Zero out round-off (e.g. cos(pi/2) ~ 6e-17) so the XML stays readable."""
    x = np.array(x, dtype=float)
    x[np.abs(x) < 1e-12] = 0.0
    return x


def _cyl_inertia(mass: float, radius: float, length: float, axis: int) -> np.ndarray:
    """Diagonal inertia of a solid cylinder with its symmetry axis along ``axis`` (0/1/2)."""
    transverse = mass * (3 * radius**2 + length**2) / 12.0
    diag = np.full(3, transverse)
    diag[axis] = mass * radius**2 / 2.0
    return diag


# Per link: list of capsule segments (fromto in the link frame, radius), joint-housing
# half-length, and (com, inertia-axis, inertia-length) for the inertial element.
_LINK_SHAPES: dict[int, dict] = {
    1: {
        "segments": [((0, 0, -0.19), (0, 0, -0.06), 0.060)],
        "housing": ((0, 0, 0), (0, 1, 0)),  # joint-2 housing (along link-1 y)
        "com": (0.0, -0.005, -0.07),
        "inertia": (0.060, 0.25, 2),
    },
    2: {
        "segments": [((0, 0, 0), (0, -0.20, 0), 0.060)],
        "housing": ((0, 0, 0), (0, 0, 1)),
        "com": (0.0, -0.05, 0.0),
        "inertia": (0.060, 0.20, 1),
    },
    3: {
        "segments": [((0, 0, -0.16), (0, 0, 0), 0.055), ((0, 0, 0), (0.0825, 0, 0), 0.055)],
        "housing": ((0.0825, 0, 0), (0, -1, 0)),  # joint-4 housing (along link-3 -y)
        "com": (0.03, 0.0, -0.06),
        "inertia": (0.055, 0.22, 2),
    },
    4: {
        "segments": [
            ((0, 0, 0), (-0.0825, 0, 0), 0.055),
            ((-0.0825, 0, 0), (-0.0825, 0.12, 0), 0.055),
        ],
        "housing": ((0, 0, 0), (0, 0, 1)),
        "com": (-0.05, 0.05, 0.0),
        "inertia": (0.055, 0.20, 1),
    },
    5: {
        "segments": [((0, 0, -0.26), (0, 0, -0.05), 0.050)],
        "housing": ((0, 0, 0), (0, 1, 0)),  # joint-6 housing (along link-5 y)
        "com": (0.0, 0.0, -0.12),
        "inertia": (0.050, 0.26, 2),
    },
    6: {
        "segments": [((0, 0, 0), (0.088, 0, 0), 0.050)],
        "housing": ((0.088, 0, 0), (0, -1, 0)),  # joint-7 housing (along link-6 -y)
        "com": (0.05, 0.0, 0.0),
        "inertia": (0.050, 0.12, 0),
    },
    7: {
        "segments": [((0, 0, 0), (0, 0, 0.085), 0.045)],
        "housing": None,
        "com": (0.0, 0.0, 0.05),
        "inertia": (0.045, 0.10, 2),
    },
}


def add_panda(parent: MjcfElement, contype: int = 0, conaffinity: int = 0) -> MjcfElement:
    """Add a Franka Panda arm below ``parent`` (an MJCF ``worldbody`` or body element).

    The arm base (``link0``) sits at the origin of ``parent``.  Link frames are placed
    exactly per the modified DH table, each with a hinge about its local z axis named
    ``joint1`` .. ``joint7`` (limited to :data:`JOINT_LIMITS`, armature 0.1,
    small damping).  Position actuators ``actuator1`` .. ``actuator7`` are
    added to the model's ``<actuator>`` section: ``ctrl`` is the commanded joint position
    [rad] (``ctrlrange`` = joint limits), with gains :data:`KP` / :data:`KV` and
    ``forcerange`` = :data:`TORQUE_LIMITS`.

    The arm bodies have ``gravcomp="1"`` (MuJoCo applies an exact gravity-cancelling passive
    force, like the Franka's internal gravity compensation), so position control tracks
    without steady-state sag and the actuator torques are only the "extra" torques.

    **Collisions:** every arm geom gets ``contype`` / ``conaffinity`` (default 0: the arm
    collides with nothing). The strawpush scene passes
    :data:`~strawpush.scene.layout.ARM_BIT` / :data:`~strawpush.scene.layout.RIG_BIT`, so the
    links collide with the rig (table, posts, gutter) but not with each other or the finger.
    Geoms are primitive capsules and cylinders (white links, grey joint housings) in geom group
    2, massless; masses and diagonal inertias are explicit ``<inertial>`` elements (Franka
    published link masses).

    **Integrator:** the actuator damping ``kv`` is stiff for the explicit Euler integrator at
    strawpush's time step; use ``integrator="implicitfast"`` (or ``implicit``) in the
    ``<option>`` of any model that contains this arm.

    **Angles:** the model's ``<compiler angle>`` is set to radian (the MJCF default is degree).

    Args:
        parent: ``mjcf_root.worldbody`` or a body element of a dm_control ``mjcf`` model.
        contype, conaffinity: MuJoCo contact bits of every arm geom.

    Returns:
        The flange body ``flange`` whose frame is the DH flange frame; it also holds a
        site ``flange`` (:data:`~strawpush.core.constants.FLANGE_SITE`) at its origin.
        Attach end effectors to it.
    """
    col = {"contype": contype, "conaffinity": conaffinity, "group": 2, "mass": 0}  # every geom
    parent.root.compiler.angle = "radian"
    body = _add_link0(parent, col)
    for i in range(7):
        body = _add_link(body, i, col)
    # the flange body (DH frame F) with its plate and the flange site
    flange = body.add("body", name="flange", pos=[FLANGE_A, 0.0, FLANGE_D], gravcomp=1.0)
    flange.add(
        "geom",
        name="flange_plate",
        type="cylinder",
        fromto=[0, 0, -0.022, 0, 0, 0],
        size=[0.0315],
        rgba=_GREY,
        **col,
    )
    flange.add("site", name=FLANGE_SITE, pos=[0, 0, 0], size=[0.005], group=4)
    return flange


def _add_link0(parent: MjcfElement, col: dict) -> MjcfElement:
    """The mounting plate ``link0`` at the origin of ``parent``."""
    link0 = parent.add("body", name="link0")
    link0.add(
        "inertial", pos=[-0.04, 0.0, 0.06], mass=LINK0_MASS, diaginertia=[0.003, 0.004, 0.004]
    )
    link0.add(
        "geom",
        name="link0_base",
        type="cylinder",
        fromto=[0, 0, 0, 0, 0, 0.14],
        size=[0.07],
        rgba=_WHITE,
        **col,
    )
    link0.add(
        "geom",
        name="link0_housing",
        type="cylinder",
        fromto=[0, 0, 0.14, 0, 0, 0.19],
        size=[0.062],
        rgba=_GREY,
        **col,
    )
    return link0


def _add_link(parent: MjcfElement, i: int, col: dict) -> MjcfElement:
    """Link ``i + 1`` below ``parent``: its DH frame, inertial, hinge, visual shapes and the
    hinge's position actuator (ctrl = commanded angle, torque-limited)."""
    n = i + 1
    pos, quat = _body_frame(i)
    body = parent.add("body", name=f"link{n}", pos=pos, quat=quat, gravcomp=1.0)
    shape = _LINK_SHAPES[n]
    radius, length, axis = shape["inertia"]
    body.add(
        "inertial",
        pos=list(shape["com"]),
        mass=float(LINK_MASSES[i]),
        diaginertia=_cyl_inertia(float(LINK_MASSES[i]), radius, length, axis),
    )
    body.add(
        "joint",
        name=ARM_JOINTS[i],
        type="hinge",
        axis=[0, 0, 1],
        limited="true",
        range=JOINT_LIMITS[i],
        armature=ARMATURE,
        damping=JOINT_DAMPING,
    )
    # housing of this link's own joint (along local z)
    body.add(
        "geom",
        name=f"link{n}_joint",
        type="cylinder",
        fromto=[0, 0, -0.06, 0, 0, 0.06],
        size=[0.062],
        rgba=_GREY,
        **col,
    )
    for k, (p0, p1, r) in enumerate(shape["segments"]):
        body.add(
            "geom",
            name=f"link{n}_seg{k}",
            type="capsule",
            fromto=[*p0, *p1],
            size=[r],
            rgba=_WHITE,
            **col,
        )
    if shape["housing"] is not None:
        c, ax = (np.asarray(v, dtype=float) for v in shape["housing"])
        body.add(
            "geom",
            name=f"link{n}_housing",
            type="cylinder",
            fromto=[*(c - 0.055 * ax), *(c + 0.055 * ax)],
            size=[0.058],
            rgba=_WHITE,
            **col,
        )
    parent.root.actuator.add(
        "position",
        name=ARM_ACTUATORS[i],
        joint=ARM_JOINTS[i],
        kp=float(KP[i]),
        kv=float(KV[i]),
        ctrllimited="true",
        ctrlrange=JOINT_LIMITS[i],
        forcelimited="true",
        forcerange=[-float(TORQUE_LIMITS[i]), float(TORQUE_LIMITS[i])],
    )
    return body
