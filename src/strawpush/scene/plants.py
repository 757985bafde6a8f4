"""The plants: elastic stems with knots, a calyx and a berry, grown under the rig through MjSpec.

Each plant hangs from the rig body (the gutter): a chain of ``stem.segments`` capsules, each
node two damped, stiff bending hinges, optional knots, then the calyx with its sepals and the
berry. The main stem (plant 0) crosses the finger's cone axis at the configured contact zone;
the others are offset by their :class:`~strawpush.scene.config.BerrySpec`.

Contacts (:func:`~strawpush.scene.layout.plant_contact_bits`): every collision geom of a plant -
stem capsules, knots, the calyx's leaf ring and the berry - collides with the finger and with
the geoms of every other plant, never with its own plant's (MuJoCo would already skip a body and
its parent; the bits also keep a bent stem from catching on itself or its own berry).
Plant <-> plant contacts are as stiff as the step resolves (:data:`PLANT_SOLREF`); a plant geom
has priority -1, below every other geom's 0, so its contacts with anything else (the finger)
take that part's parameters.
"""

from __future__ import annotations

import mujoco
import numpy as np

from strawpush.core import constants as C
from strawpush.scene.config import BerrySpec, SceneConfig
from strawpush.scene.finger import FingerGeometry
from strawpush.scene.layout import (
    ANCHOR_ABOVE_AXIS,
    BERRY_BIT,
    HOME_TCP_POS,
    plant_contact_bits,
)

__all__ = ["PLANT_PRIORITY", "PLANT_SOLREF", "add_plants", "main_anchor_in_rig", "remove_plants"]

_GREEN = [0.25, 0.55, 0.2, 1]

#: ``solref`` of plant <-> plant contacts: a 12 ms time constant, about 2 steps of 1/180 s (the
#: stiffest the step resolves; the rig's too), against MuJoCo's default 20 ms. With the default,
#: the main berry swinging free off the finger tip drove its leaf ring 1.2 mm (zone-1 circular
#: push) to 2.7 mm (zone-1 linear) into berry 1 on the smooth shell with friction 0.12; now
#: 0.41 / 0.17 mm, and 0.2 mm or less in the shipped pushes (docs/scene.md, Contact groups).
PLANT_SOLREF = (0.012, 1.0)
#: Priority of every colliding plant geom. MuJoCo gives a contact between geoms of different
#: priority the higher one's solref, solimp, friction and condim, and averages those of equal
#: priority: a plant geom (-1) meeting a non-plant geom (the finger, a test rod: 0) takes that
#: geom's parameters exactly, and two plant geoms keep their own (:data:`PLANT_SOLREF`).
PLANT_PRIORITY = -1
_CONTACT = {"solref": list(PLANT_SOLREF), "priority": PLANT_PRIORITY}


def remove_plants(spec: mujoco.MjSpec) -> None:
    """Delete every plant (stem, knots, calyx, berry) below the rig body."""
    for b in list(spec.body(C.RIG_BODY).bodies):
        spec.delete(b)


def main_anchor_in_rig(cfg: SceneConfig, geom: FingerGeometry, rig_world: np.ndarray) -> np.ndarray:
    """Position of the main stem's anchor in the rig frame for the configured contact zone."""
    x_c = geom.zone_location(cfg.zone) + cfg.contact_offset
    r_c = float(geom.radius(x_c))
    side = cfg.facing * (r_c + cfg.stem.radius + 2e-4)
    world = HOME_TCP_POS + np.array([x_c, side, ANCHOR_ABOVE_AXIS])
    return world - rig_world


def add_plants(spec: mujoco.MjSpec, cfg: SceneConfig, geom: FingerGeometry | None = None) -> None:
    """Grow the configured berries under the rig body of ``spec``."""
    geom = geom or FingerGeometry()
    rig = spec.body(C.RIG_BODY)
    rig_world = np.asarray(rig.pos, dtype=float)
    base = main_anchor_in_rig(cfg, geom, rig_world)
    fr = [cfg.membrane.friction, 0.005, 0.0001]
    for k, b in enumerate(cfg.plant_berries()):
        seg_len = cfg.stem.segment_length * b.length_scale
        anchor = base + np.array([b.dx, cfg.facing * b.dy, b.dz])
        contype, conaffinity = plant_contact_bits(k)
        hit = {"friction": fr, "contype": contype, "conaffinity": conaffinity, **_CONTACT}
        end = _add_stem(rig, k, anchor, seg_len, cfg, hit)
        _add_fruit(end, k, b, seg_len, hit)


def _add_stem(
    rig: mujoco.MjsBody,
    k: int,
    anchor: np.ndarray,
    seg_len: float,
    cfg: SceneConfig,
    hit: dict,
) -> mujoco.MjsBody:
    """Stem ``k``: its chain of segments (hinges, capsule, knots), colliding as ``hit`` says
    (friction, contact bits, priority); returns the last segment."""
    st = cfg.stem
    body = rig.add_body(name=f"{C.STEM_PREFIX}{k}_seg0", pos=anchor.tolist())
    for j in range(st.segments):
        if j > 0:
            body = body.add_body(name=f"{C.STEM_PREFIX}{k}_seg{j}", pos=[0, 0, -seg_len])
        # Two orthogonal bending hinges per node (a wire bends; its twist does not matter
        # here and a ball joint would cost a third DOF and quaternion integration).
        for ax_name, axis in (("x", [1, 0, 0]), ("y", [0, 1, 0])):
            jt = body.add_joint(
                name=f"{C.STEM_PREFIX}{k}_j{j}{ax_name}",
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=axis,
            )
            jt.stiffness = [st.stiffness, 0, 0]
            jt.damping = [st.damping, 0, 0]
            jt.armature = 1e-5
        body.add_geom(
            name=f"{C.STEM_PREFIX}{k}_g{j}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0, 0, 0, -seg_len],
            size=[st.radius, 0, 0],
            density=1500,
            **hit,
            rgba=_GREEN,
        )
        if j in st.knots:
            body.add_geom(
                name=f"{C.STEM_PREFIX}{k}_knot{j}",
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                pos=[0, 0, -0.5 * seg_len],
                size=[1.6 * st.radius, 0, 0],
                mass=1e-4,
                **hit,
                rgba=[0.4, 0.3, 0.15, 1],
            )
    return body


def _add_fruit(stem_end: mujoco.MjsBody, k: int, b: BerrySpec, seg_len: float, hit: dict) -> None:
    """Calyx with sepals (leaves) and the berry at the end of stem ``k``.

    The sepals are drawn one by one; for contacts the leaf ring is one thin disk spanning them
    (one collision geom instead of five keeps the cluster's broad phase cheap).
    """
    fruit = stem_end.add_body(name=f"{C.BERRY_PREFIX}{k}", pos=[0, 0, -seg_len])
    fruit.add_geom(
        name=f"{C.BERRY_PREFIX}{k}_calyx",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        pos=[0, 0, -0.004],
        size=[0.017, 0.0012, 0],
        mass=5e-4,
        rgba=[0.25, 0.55, 0.2, 0.0],
        group=3,
        **hit,
    )
    fruit.add_geom(
        name=f"{C.BERRY_PREFIX}{k}_calyx_visual",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        pos=[0, 0, -0.002],
        size=[0.006, 0.002, 0],
        mass=0,
        rgba=_GREEN,
        contype=0,
        conaffinity=0,
    )
    for s in range(5):
        a = 2 * np.pi * s / 5 + 0.3 * k
        fruit.add_geom(
            name=f"{C.BERRY_PREFIX}{k}_sepal{s}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[0.011 * np.cos(a), 0.011 * np.sin(a), -0.004],
            euler=[0, 0.5, a],
            size=[0.008, 0.003, 0.0004],
            mass=1e-4,
            rgba=[0.2, 0.5, 0.15, 1],
            contype=0,
            conaffinity=0,
        )
    fruit.add_geom(
        name=f"{C.BERRY_PREFIX}{k}_fruit",
        type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
        pos=[0, 0, -0.019],
        size=[0.013, 0.013, 0.017],
        mass=b.mass,
        rgba=[0.8, 0.08, 0.1, 1],
        **{**hit, "contype": hit["contype"] | BERRY_BIT},
    )
