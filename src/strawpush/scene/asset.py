"""The static default scene ``assets/franka_cluster.xml``, and its generator.

The asset (Franka, finger, table, gutter and a five-berry cluster) loads with plain
``mujoco.MjModel.from_xml_path``; its finger has the pin lattice, from which every variant
(the default shear membrane too) is built. :func:`write_default_asset` (``strawpush build-assets``)
generates it: the robot, the finger and the furniture are assembled with ``dm_control.mjcf``
(:func:`base_mjcf_xml`); the plants are added with :func:`~strawpush.scene.plants.add_plants`
through ``mujoco.MjSpec``; the home arm pose is solved by IK and stored in the XML. dm_control is
imported only here, and only when the asset is (re)built.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from strawpush.core import constants as C
from strawpush.core.files import write_atomic
from strawpush.scene import panda, panda_mjcf
from strawpush.scene.build import HOME_NUMERIC, arm_model, set_home_key
from strawpush.scene.config import MembraneConfig, SceneConfig
from strawpush.scene.finger import FingerGeometry, add_finger
from strawpush.scene.ik import CartesianVelocityIK
from strawpush.scene.layout import (
    ANCHOR_ABOVE_AXIS,
    ARM_BIT,
    HOME_TCP_POS,
    RIG_BIT,
)
from strawpush.scene.plants import add_plants

__all__ = ["base_mjcf_xml", "default_xml_text", "solve_home_q", "write_default_asset"]


def _look_at(pos: list[float], target: list[float]) -> dict:
    """MJCF camera attributes for a camera at ``pos`` looking at ``target`` (z up)."""
    p, t = np.asarray(pos, float), np.asarray(target, float)
    f = (t - p) / np.linalg.norm(t - p)
    x = np.cross(f, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, f)
    return {"pos": p.tolist(), "xyaxes": np.round(np.concatenate([x, y]), 6).tolist(), "fovy": 45}


def base_mjcf_xml(geom: FingerGeometry, mem: MembraneConfig) -> str:
    """MJCF of the scene without plants: options, furniture, the arm and the finger."""
    from dm_control import mjcf  # lazy: dm_control is only needed to (re)build the asset

    root = mjcf.RootElement(model="strawpush_franka_cluster")
    _set_options(root)
    _add_furniture(root.worldbody, geom)
    flange = panda_mjcf.add_panda(root.worldbody, contype=ARM_BIT, conaffinity=RIG_BIT)
    add_finger(flange, geom, mem, root)
    return root.to_xml_string(precision=8)


def _set_options(root: Any) -> None:
    """Compiler, solver and rendering options, and the table's checker material."""
    root.compiler.set_attributes(angle="radian", autolimits=True)
    root.option.set_attributes(
        timestep=C.TIMESTEP,
        integrator="implicitfast",
        cone="elliptic",
        solver="Newton",
        iterations=50,
        tolerance=1e-6,
    )
    # Never let MuJoCo silently reset the state on NaN: strawpush reports instability instead.
    root.option.flag.set_attributes(autoreset="disable")
    root.visual.quality.set_attributes(shadowsize=0, offsamples=0, numslices=8, numstacks=4)
    root.visual.headlight.set_attributes(ambient=[0.4, 0.4, 0.4], diffuse=[0.6, 0.6, 0.6])
    root.visual.map.set_attributes(znear=0.01)
    root.visual.__getattr__("global").set_attributes(offwidth=1280, offheight=960)
    root.asset.add(
        "texture",
        name="grid",
        type="2d",
        builtin="checker",
        width=256,
        height=256,
        rgb1=[0.82, 0.82, 0.8],
        rgb2=[0.7, 0.7, 0.68],
    )
    root.asset.add("material", name="grid", texture="grid", texrepeat=[8, 8])


#: The rig (table, posts, gutter) collides with the arm's links only. Its contacts are stiffer
#: than MuJoCo's default (time constant 0.012 s, just over 2 time steps; impedance 0.95-0.99),
#: and its priority makes them the arm-rig contacts' parameters: the arm driven into the gutter
#: (shoulder target 0.1-0.3 rad past it, up to full torque) stops 0.85-3 mm deep (1.7-5 mm with
#: MuJoCo's defaults).
_RIG_CONTACT = {
    "contype": RIG_BIT,
    "conaffinity": ARM_BIT,
    "priority": 1,
    "solref": [0.012, 1.0],
    "solimp": [0.95, 0.99, 0.001],
}


def _add_furniture(wb: Any, geom: FingerGeometry) -> None:
    """Light, table, cameras and the growing rig (posts, gutter, the plants' rig body); the
    table, posts and gutter collide with the arm's links (not with the finger or the plants)."""
    wb.add("light", name="sun", pos=[0.5, -0.5, 1.5], dir=[0, 0.3, -1], castshadow=False)
    wb.add(
        "geom",
        name="table",
        type="plane",
        size=[1.2, 1.2, 0.05],
        material="grid",
        **_RIG_CONTACT,
    )
    wb.add(
        "camera", name="overview", pos=[1.05, -0.75, 0.75], xyaxes=[0.6, 0.8, 0, -0.3, 0.2, 0.93]
    )
    wb.add("camera", name="closeup", **_look_at([0.60, -0.16, 0.47], [0.49, 0.02, 0.39]))
    # Growing rig: two posts and a gutter; the plants hang from body "rig" (added via MjSpec).
    grey = [0.55, 0.57, 0.6, 1]
    anchor_z = float(HOME_TCP_POS[2] + ANCHOR_ABOVE_AXIS)
    gx = float(HOME_TCP_POS[0] + geom.x_base + 0.5 * geom.length)
    for s in (-1, 1):
        wb.add(
            "geom",
            name=f"rig_post{'_l' if s < 0 else '_r'}",
            type="box",
            size=[0.01, 0.01, 0.5 * (anchor_z + 0.02)],
            pos=[gx + 0.12, s * 0.35, 0.5 * (anchor_z + 0.02)],
            rgba=grey,
            **_RIG_CONTACT,
        )
    # The gutter is 30 mm high: its top stays below the wrist's joint-7 housing (which hangs to
    # 37 mm above the anchors at home), so the pushes that only graze it at 40 mm stay clear.
    wb.add(
        "geom",
        name="gutter",
        type="box",
        size=[0.06, 0.36, 0.015],
        pos=[gx + 0.08, 0, anchor_z + 0.015],
        rgba=[0.2, 0.35, 0.25, 1],
        **_RIG_CONTACT,
    )
    wb.add("body", name=C.RIG_BODY, pos=[gx, 0.0, anchor_z])


def solve_home_q(base_xml: str) -> np.ndarray:
    """Arm configuration that puts the finger frame at ``HOME_TCP_POS`` aligned with the world,
    solved on the arm of ``base_xml`` (:func:`base_mjcf_xml`)."""
    ik = CartesianVelocityIK(arm_model(mujoco.MjSpec.from_string(base_xml)), C.TCP_SITE)
    return np.asarray(ik.solve_pose(panda.Q_HOME, HOME_TCP_POS, np.eye(3)), dtype=float)


def default_xml_text(geom: FingerGeometry | None = None) -> str:
    """XML of the asset (cluster of five, zone 3), as written to the asset file.

    The asset's finger carries the pin lattice (``MembraneConfig(model="pins")``): the base
    every variant is built from (:func:`~strawpush.scene.build.build_spec` sets the pins' springs
    or, for the default ``"shear"`` membrane, replaces them by the shell)."""
    geom = geom or FingerGeometry()
    cfg = SceneConfig(kind="cluster", zone=3, membrane=MembraneConfig(model="pins"))
    base = base_mjcf_xml(geom, cfg.membrane)
    spec = mujoco.MjSpec.from_string(base)
    spec.add_numeric(name=HOME_NUMERIC, data=np.round(solve_home_q(base), 10).tolist())
    add_plants(spec, cfg, geom)
    set_home_key(spec, spec.compile())
    spec.compile()
    return spec.to_xml()


def write_default_asset(path: Path | str = C.DEFAULT_SCENE_XML) -> Path:
    """(Re)generate ``assets/franka_cluster.xml`` atomically."""
    path = Path(path)
    write_atomic(path, default_xml_text())
    return path
