"""The CLM calibration rig: the fixed finger and a rod on a mocap body, pressed into the membrane.

The rig is the default scene built with ``MjSpec`` (:func:`strawpush.scene.build.build_spec`)
with the plants removed and a rod added: a capsule on a mocap body whose only geom is named like
plant 0's (``stem0_rod``) and carries the plant contact bits, so it collides with the membrane
pads exactly as a stem does and :meth:`Physics.contact_state` reports its ground truth. Contacts
between the rod and the rigid finger body (housing and flat back) are excluded: at the outer
faces near the narrow tip a straight rod tangent to the cone would otherwise dig into the back
plate's edge (tens of newtons) and the sample would measure the fixture, not the membrane. The
arm is held kinematically at its home configuration (the finger is fixed, like the sensor on the
paper's calibration stand). :meth:`CalibrationRig.press` is one sample's physics (see
:mod:`strawpush.collect.generate_clm`).

``membrane.model``: ``"shear"`` (the default, ``Finger.membrane``) builds the sheared shell
(docs/scene.md), ``"pins"`` the pin lattice, each with its own friction
(``MembraneConfig(model=...)``). On the shell the rod presses the shell, whose mount's normal
springs carry the stiffness (``SHELL_PINS`` x it, as in the scene), the settling is judged on
the mount's joints and the recorded field is the markers' whole displacement
(:meth:`Physics.pin_displacement`, (n_pins, 3)); on the pin lattice, the pins' travels.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from strawpush.collect.clm_plan import MAX_SETTLE_S
from strawpush.core import constants as C
from strawpush.core.errors import PhysicsError, SceneError
from strawpush.scene import build as scene
from strawpush.scene.config import MembraneConfig, SceneConfig
from strawpush.scene.finger import FingerGeometry
from strawpush.scene.layout import FINGER_BIT, HOME_TCP_POS, PLANT_BIT
from strawpush.scene.plants import remove_plants
from strawpush.sim.physics import Physics

__all__ = ["ROD_BODY", "ROD_GAP", "ROD_GEOM", "SETTLE_SPEED", "CalibrationRig", "PressResult"]

#: Name of the rod's mocap body and of its geom (plant 0's prefix: ground truth via Physics).
ROD_BODY = "clm_rod"
ROD_GEOM = "stem0_rod"
#: Start the approach this far off the undeformed surface [m].
ROD_GAP = 0.001
#: The membrane has settled when every pin moves slower than this [m/s] (8 um per 60 Hz frame,
#: ~0.03 px: invisible in the image).
SETTLE_SPEED = 5e-4


class PressResult(NamedTuple):
    travel: np.ndarray  # (n_pins,) pin travels after settling [m]; shear: (n_pins, 3)
    location_mm: float  # ground truth, NaN without contact
    force: float  # total normal force of the rod on the finger [N]
    in_contact: bool
    settle_time: float  # simulated time held at depth [s]
    pin_speed: float  # max pin speed at the end [m/s]


class CalibrationRig:
    """The fixed finger and a rod on a mocap body (see the module docstring).

    Membrane stiffness is changed in place (:meth:`set_stiffness`) on the membrane's joints, and
    its friction (:meth:`set_friction`) on the membrane's geoms and the rod's; that is all that
    ``build_spec(SceneConfig(membrane=...))`` and the rod's construction change for a stiffness
    or a friction (the tests check the two give identical models), and it costs nothing, whereas
    a rebuild per drawn value would cost more than the sample itself.
    """

    def __init__(
        self,
        rod_radius: float = 0.0015,
        rod_length: float = 0.030,
        geometry: FingerGeometry | None = None,
        membrane: MembraneConfig | None = None,
    ):
        self.geometry = geometry or FingerGeometry()
        membrane = membrane or MembraneConfig()  # a finger's: Finger.membrane_config()
        spec = scene.build_spec(SceneConfig(membrane=membrane))
        remove_plants(spec)
        home_q = scene.home_q_of(spec)
        # Park the rod well in front of the membrane at the home pose.
        park = HOME_TCP_POS + np.array(
            [self.geometry.x_base + 0.5 * self.geometry.length, 0.1, 0.0]
        )
        rod = spec.worldbody.add_body(name=ROD_BODY, mocap=True, pos=park.tolist())
        rod.add_geom(
            name=ROD_GEOM,
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            size=[rod_radius, 0.5 * rod_length, 0.0],
            friction=[membrane.friction, 0.005, 0.0001],
            condim=3,
            contype=PLANT_BIT,
            conaffinity=FINGER_BIT,
            density=1500,
            rgba=[0.6, 0.6, 0.65, 1.0],
        )
        spec.add_exclude(bodyname1=ROD_BODY, bodyname2=C.FINGER_BODY)
        for k in list(spec.keys):
            spec.delete(k)
        model = spec.compile()
        qpos = model.qpos0.copy()
        for i, name in enumerate(C.ARM_JOINTS):
            qpos[model.jnt_qposadr[model.joint(name).id]] = home_q[i]
        ctrl = np.zeros(model.nu)
        ctrl[: len(home_q)] = home_q
        spec.add_key(
            name="home",
            qpos=qpos.tolist(),
            ctrl=ctrl.tolist(),
            mpos=park.tolist(),
            mquat=[1.0, 0.0, 0.0, 0.0],
        )
        try:
            model = spec.compile()
        except Exception as e:  # pragma: no cover - the default scene compiles
            raise SceneError(f"CLM calibration rig failed to compile: {e}") from e
        self.spec = spec
        self.model = model
        self.physics = Physics(model, self.geometry)
        self.rod_radius = float(rod_radius)
        self.rod_length = float(rod_length)
        self.membrane_model = membrane.model
        self.n_pins = len(self.geometry.pins().row)
        self._pin_jnt, self._stiff_scale, self._speed_scale = self._membrane_joints(model)
        self._pin_dof = model.jnt_dofadr[self._pin_jnt]
        self._arm_qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in C.ARM_JOINTS])
        self._arm_vadr = np.array([model.jnt_dofadr[model.joint(n).id] for n in C.ARM_JOINTS])
        self._home_q = np.asarray(home_q, dtype=float)
        self.stiffness = float(membrane.stiffness)
        self._friction_geoms = self._contact_geoms(model)
        self.friction = float(membrane.friction)

    def _contact_geoms(self, model: mujoco.MjModel) -> np.ndarray:
        """The geoms whose sliding friction is the membrane's: the rod, and the shell or every
        pin's pad (the contact takes the larger of the two geoms' frictions)."""
        names = [model.geom(i).name for i in range(model.ngeom)]
        if self.membrane_model == "shear":
            ids = [i for i, n in enumerate(names) if n in (ROD_GEOM, scene.SHELL_BODY)]
        else:  # every pin's pad, as the scene sets the membrane's friction
            ids = [
                i for i, n in enumerate(names) if n == ROD_GEOM or n.startswith(C.PIN_PREFIX + "_")
            ]
        return np.array(ids)

    def _membrane_joints(self, model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The membrane's joints, their stiffness per unit of membrane stiffness (0: not set by
        it) and the scale of their speeds to [m/s] (the pins: 1; the shell's twist: its radius).
        """
        if self.membrane_model == "shear":
            jnt = np.array([model.joint(n).id for n in scene.SHELL_JOINTS])
            normal = {"shell_normal", "shell_z"}
            stiff = np.array([scene.SHELL_PINS if n in normal else 0 for n in scene.SHELL_JOINTS])
            r_c = float(self.geometry.radius(self.geometry.zone_location(3)))
            is_hinge = model.jnt_type[jnt] == mujoco.mjtJoint.mjJNT_HINGE
            return jnt, stiff.astype(float), np.where(is_hinge, r_c, 1.0)
        pins = self.geometry.pins()
        names = [f"{C.PIN_PREFIX}_{r}_{c}" for r, c in zip(pins.row, pins.col, strict=True)]
        jnt = np.array([model.joint(n).id for n in names])
        return jnt, np.ones(len(jnt)), np.ones(len(jnt))

    def set_stiffness(self, stiffness: float) -> None:
        """Membrane (pin) stiffness [N/m], validated like ``MembraneConfig.stiffness`` (the
        shell: its mount's normal springs, ``SHELL_PINS`` x it, as the scene builds them)."""
        s = MembraneConfig(stiffness=float(stiffness)).stiffness
        if self.membrane_model == "shear":
            on = self._stiff_scale > 0
            self.model.jnt_stiffness[self._pin_jnt[on]] = self._stiff_scale[on] * s
        else:
            self.model.jnt_stiffness[self._pin_jnt] = s
        self.stiffness = s

    def set_friction(self, friction: float) -> None:
        """Membrane <-> rod sliding friction, validated like ``MembraneConfig.friction`` (set
        on the rod and the membrane's geoms, as the rig builds them)."""
        mu = MembraneConfig(model=self.membrane_model, friction=float(friction)).friction
        self.model.geom_friction[self._friction_geoms, 0] = mu
        self.friction = mu

    def rod_pose(
        self, location: float, face: float, depth: float, rod_angle: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rod pose in the finger frame for a contact at ``location`` [m] on ``face`` [rad].

        Returns (surface point, outward normal, rotation matrix of the rod frame whose z axis is
        the rod). The rod centre at penetration ``depth`` is ``point + normal * (r_rod - depth)``.
        """
        g = self.geometry
        k = g.slope
        c, s = math.cos(face), math.sin(face)
        r = float(g.radius(location))
        point = np.array([location, r * c, r * s])
        normal = np.array([k, c, s]) / math.sqrt(1.0 + k * k)
        tangent = np.array([0.0, -s, c])  # circumferential: across the cone, like a stem
        axial = np.array([1.0, -k * c, -k * s]) / math.sqrt(1.0 + k * k)
        direction = math.cos(rod_angle) * tangent + math.sin(rod_angle) * axial
        R = np.stack([normal, np.cross(direction, normal), direction], axis=1)
        return point, normal, R

    def press(
        self,
        location: float,
        face: float,
        depth: float,
        rod_angle: float = 0.0,
        approach_s: float = 0.15,
        settle_s: float = 0.3,
    ) -> PressResult:
        """Press the rod ``depth`` [m] into the membrane and let it settle (SI units, radians).

        From the reset state the rod starts ``ROD_GAP`` off the undeformed surface at
        ``location`` on ``face`` (along the face's circumferential tangent, tilted by
        ``rod_angle`` toward the generatrix: :meth:`rod_pose`), moves along the inward normal to
        ``depth`` in ``approach_s`` and is held ``settle_s``, longer until every pin moves slower
        than ``SETTLE_SPEED``. Raises PhysicsError if the simulation blows up or the membrane does
        not settle within ``MAX_SETTLE_S``.
        """
        ph = self.physics
        d = ph.data
        ph.reset()
        point, normal, R = self.rod_pose(location, face, depth, rod_angle)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (ph.tcp_mat() @ R).ravel())
        d.mocap_quat[0] = quat
        dt = ph.timestep
        n_approach = max(1, round(approach_s / dt))
        start = self.rod_radius + ROD_GAP
        travel_dist = ROD_GAP + depth

        def hold_and_step() -> None:
            # The finger is fixed: hold the arm exactly at home (its pins move freely).
            d.qpos[self._arm_qadr] = self._home_q
            d.qvel[self._arm_vadr] = 0.0
            ph.step()

        for i in range(n_approach):
            off = start - travel_dist * (i + 1) / n_approach
            d.mocap_pos[0] = ph.to_world(point + normal * off)
            hold_and_step()
        n_settle = max(1, round(settle_s / dt))
        n_extra = round(0.05 / dt)
        for _ in range(n_settle):
            hold_and_step()
        held = n_settle
        speed = self._speed()
        while speed > SETTLE_SPEED:
            if held * dt >= MAX_SETTLE_S - 1e-9:
                raise PhysicsError(
                    f"membrane did not settle within {MAX_SETTLE_S:g} s (pins still move at "
                    f"{1000 * speed:.2f} mm/s)"
                )
            for _ in range(n_extra):
                hold_and_step()
            held += n_extra
            speed = self._speed()
        cs = ph.contact_state(0)
        field = ph.pin_displacement() if self.membrane_model == "shear" else ph.pin_travel()
        return PressResult(field, cs.location_mm, cs.force, cs.in_contact, held * dt, speed)

    def _speed(self) -> float:
        """The membrane's fastest joint speed [m/s]."""
        return float(np.abs(self.physics.data.qvel[self._pin_dof] * self._speed_scale).max())
