"""Physics wrapper: stepping, reset, and named accessors (ground truth for labels and metrics).

:class:`Physics` owns an ``MjModel``/``MjData`` pair of a strawpush scene. It knows which geoms are
the finger and which belong to which plant, so it can report the **ground truth** the controllers
must never see: the main stem's contact location along the cone axis (mm from the camera lens),
the contact zone, the contact force and an in-contact flag. It also gives the pin travels (the
membrane deformation) from which :mod:`strawpush.sim.tactile` renders images, and guards against
unstable physics (:class:`~strawpush.core.errors.PhysicsError`).
"""

from __future__ import annotations

import logging
import re
from typing import NamedTuple

import mujoco
import numpy as np

from strawpush.core import constants as C
from strawpush.core.errors import PhysicsError
from strawpush.core.spatial import mat_to_euler
from strawpush.scene.build import SHELL_BODY, SHELL_JOINTS, SHELL_SPREAD_NUMERIC
from strawpush.scene.finger import FingerGeometry, PinLayout, zone_of

__all__ = ["ContactState", "Physics", "ShellField"]

_log = logging.getLogger("strawpush.mujoco")


# MuJoCo's warnings go to Python logging, not to MUJOCO_LOG.TXT in the working directory (unless
# a handler was installed before); instability is detected from the state (check_stable).
if mujoco.get_mju_user_warning() is None:
    mujoco.set_mju_user_warning(lambda msg: _log.warning("MuJoCo: %s", msg))

#: A contact carrying less normal force than this is ignored [N].
CONTACT_FORCE_MIN = 1e-3
#: Joint speeds above this are treated as a blow-up [rad/s or m/s].
MAX_QVEL = 500.0
NAN = float("nan")


class ContactState(NamedTuple):
    """Ground truth of the finger <-> main stem contact.

    location_mm: force-weighted contact position along the cone axis, mm from the lens
        (NaN when not in contact); zone: 1, 2, 3 or 0 (no contact / off the membrane);
    force: total normal force of the main plant on the finger [N]; in_contact: force above
    threshold; other_force: normal force of every other plant (a cluster's neighbours) on the
    finger [N]; other_location_mm: their force-weighted position along the cone axis, mm from
    the lens (NaN while other_force is not above the threshold).
    """

    location_mm: float
    zone: int
    force: float
    in_contact: bool
    other_force: float
    other_location_mm: float = float("nan")


class Physics:
    """A strawpush scene in MuJoCo with named accessors.

    Args:
        model: a compiled strawpush scene (:func:`strawpush.scene.build.build_model`).
        geometry: the finger geometry the scene was built with.
    """

    def __init__(self, model: mujoco.MjModel, geometry: FingerGeometry | None = None):
        self.model = model
        self.data = mujoco.MjData(model)
        self.geometry = geometry or FingerGeometry()
        m = model
        self._arm_qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in C.ARM_JOINTS])
        self._arm_vadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in C.ARM_JOINTS])
        self._pins = self.geometry.pins()
        shell = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, SHELL_BODY) >= 0
        #: the ``"shear"`` membrane's marker field (its contacts and forces); None for pins
        self.shell = ShellField(m, self._pins) if shell else None
        if self.shell is None:
            p = self._pins
            pin = [f"{C.PIN_PREFIX}_{r}_{c}" for r, c in zip(p.row, p.col, strict=True)]
            try:
                self._pin_qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in pin])
            except KeyError as e:
                raise PhysicsError(f"scene lacks pin joint {e}; geometry does not match") from None
        self._tcp = m.site(C.TCP_SITE).id
        self._finger_body = m.body(C.FINGER_BODY).id
        finger_bodies = np.flatnonzero(m.body_parentid == self._finger_body)
        self._is_finger_geom = np.isin(m.geom_bodyid, [self._finger_body, *finger_bodies])
        # plant id per geom: k for stem<k>_* / berry<k>_*, -1 otherwise
        plant = np.full(m.ngeom, -1, dtype=int)
        of_plant = re.compile(rf"(?:{C.STEM_PREFIX}|{C.BERRY_PREFIX})(\d+)")
        for g in range(m.ngeom):
            hit = of_plant.match(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "")
            if hit:
                plant[g] = int(hit.group(1))
        self._plant_of_geom = plant
        self.n_plants = int(plant.max() + 1) if plant.max() >= 0 else 0
        home = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
        self._home_key = home if home >= 0 else None
        self.reset()

    # --- time ---------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    def reset(self) -> None:
        """Reset to the ``home`` keyframe (or ``qpos0``) and recompute derived quantities."""
        mujoco.mj_resetData(self.model, self.data)
        if self._home_key is not None:
            mujoco.mj_resetDataKeyframe(self.model, self.data, self._home_key)
        mujoco.mj_forward(self.model, self.data)

    def step(self, n: int = 1, check: bool = True) -> None:
        """Advance ``n`` physics steps; raise PhysicsError if the state blows up (``check``)."""
        mujoco.mj_step(self.model, self.data, nstep=n)
        if check:
            self.check_stable()

    def check_stable(self) -> None:
        d = self.data
        # MuJoCo's automatic reset on NaN is disabled in strawpush scenes, so a blow-up stays
        # in the state: a non-finite sum or a huge speed catches it cheaply.
        vmax = float(np.abs(d.qvel).max()) if d.qvel.size else 0.0
        if not (np.isfinite(vmax) and np.isfinite(d.qpos.sum())):
            raise PhysicsError(
                f"simulation diverged at t={d.time:.4f}s (NaN/inf state); "
                "try a smaller timestep or stiffer damping"
            )
        if vmax > MAX_QVEL:
            raise PhysicsError(f"simulation unstable at t={d.time:.4f}s: |qvel| = {vmax:.1f}")

    # --- robot state --------------------------------------------------------------------------
    @property
    def arm_qpos(self) -> np.ndarray:
        return self.data.qpos[self._arm_qadr].copy()

    @property
    def arm_qvel(self) -> np.ndarray:
        return self.data.qvel[self._arm_vadr].copy()

    def set_arm_qpos(self, q: np.ndarray) -> None:
        self.data.qpos[self._arm_qadr] = q
        self.data.qvel[self._arm_vadr] = 0
        self.data.ctrl[: len(q)] = q
        mujoco.mj_forward(self.model, self.data)

    def tcp_pos(self) -> np.ndarray:
        return self.data.site_xpos[self._tcp].copy()

    def tcp_mat(self) -> np.ndarray:
        return self.data.site_xmat[self._tcp].reshape(3, 3).copy()

    def ee_pose(self) -> np.ndarray:
        """Finger-frame pose [x, y, z, roll, pitch, yaw] in the base frame [m, rad]."""
        return np.concatenate([self.tcp_pos(), mat_to_euler(self.tcp_mat())])

    def to_finger(self, p_world: np.ndarray) -> np.ndarray:
        return self.tcp_mat().T @ (np.asarray(p_world) - self.tcp_pos())

    def to_world(self, p_finger: np.ndarray) -> np.ndarray:
        return self.tcp_pos() + self.tcp_mat() @ np.asarray(p_finger)

    # --- membrane -----------------------------------------------------------------------------
    @property
    def membrane_model(self) -> str:
        """``"pins"`` (the pin lattice) or ``"shear"`` (the sheared shell)."""
        return "pins" if self.shell is None else "shear"

    def pin_travel(self) -> np.ndarray:
        """Inward travel of every pin [m], in the order of ``FingerGeometry.pins()``.

        The pin lattice's joint positions; for the ``"shear"`` membrane the normal part of
        :meth:`pin_displacement` (positive inward), so the pin renderer works with either."""
        if self.shell is None:
            return self.data.qpos[self._pin_qadr].copy()
        disp = self.shell.displacement(self.data)
        return -np.einsum("ij,ij->i", disp, self._pins.normal)

    def pin_displacement(self) -> np.ndarray:
        """Displacement of every marker from its rest position, (n_pins, 3) [m].

        Expressed in the membrane's own frame - the finger frame of ``FingerGeometry.pins()``
        (the ``tcp`` frame of the default mount; for ``SceneConfig(facing=-1)`` the same
        sensor turned about its axis) - in the order of ``FingerGeometry.pins()``: rows from
        the base to the tip, columns in order within a row (index ``row * n_cols + col``).
        The normal part is ``-pin_travel() * normal`` (inward is negative along the outward
        normal); the tangential part is the membrane's shear: zero for the pin lattice (its pins
        move only along their normals), the superposed friction forces for ``"shear"``.
        """
        if self.shell is None:
            return -self.pin_travel()[:, None] * self._pins.normal
        return self.shell.displacement(self.data)

    # --- ground truth -------------------------------------------------------------------------
    def contact_state(self, plant: int = 0) -> ContactState:
        """Ground-truth contact of plant ``plant`` (0 = the main stem) with the finger.

        Normal forces are read from the constraint solver (``efc_force`` at each contact's first
        row, the normal force for elliptic friction cones).
        """
        d = self.data
        n = d.ncon
        if n == 0:
            return ContactState(NAN, 0, 0.0, False, 0.0)
        con = d.contact
        g = con.geom[:n]
        f1, f2 = self._is_finger_geom[g[:, 0]], self._is_finger_geom[g[:, 1]]
        other_geom = np.where(f1, g[:, 1], g[:, 0])
        pg = np.where(f1 ^ f2, self._plant_of_geom[other_geom], -1)
        adr = con.efc_address[:n]
        fn = np.where(adr >= 0, d.efc_force[np.maximum(adr, 0)], 0.0)
        fn = np.where((pg >= 0) & (fn > 0), fn, 0.0)
        main = pg == plant
        fsum = float(fn[main].sum())
        other = float(fn[~main].sum())
        axis = d.site_xmat[self._tcp].reshape(3, 3)[:, 0]
        x = (con.pos[:n] - d.site_xpos[self._tcp]) @ axis  # [m] along the cone axis
        other_loc = NAN
        if other > CONTACT_FORCE_MIN:
            other_loc = 1000.0 * float(fn[~main] @ x[~main]) / other
        if fsum <= CONTACT_FORCE_MIN:
            return ContactState(NAN, 0, fsum, False, other, other_loc)
        loc = 1000.0 * float(fn[main] @ x[main]) / fsum
        zone = zone_of(self.geometry, loc / 1000.0)
        return ContactState(loc, zone, fsum, True, other, other_loc)

    def plant_anchor(self, plant: int = 0) -> np.ndarray:
        """World position of the anchor (top) of a plant's stem."""
        b = self.model.body(f"{C.STEM_PREFIX}{plant}_seg0").id
        return self.data.xpos[b].copy()


class ShellField:
    """The ``"shear"`` membrane's marker field: elastic superposition of the shell's contacts.

    Each contact of the shell with anything presses the membrane with its force at its point
    ``p`` (read from the constraint solver, ``mj_contactForce``); marker ``i`` moves by
    ``w_i * (-(f_n / k_n) * n_i + f_t / k_t)``, with ``f_n`` the normal force and ``f_t`` the
    friction force (split by the contact's normal; ``f_t`` then projected on the marker's tangent
    plane), ``k_n`` / ``k_t`` the shell mount's normal and shear stiffnesses (so the marker under
    a static contact moves as the shell does) and ``w_i = exp(-|P_i - p|^2 / (2 spread^2))``
    (``P_i`` the marker's rest point; ``p`` in the shell's frame, i.e. on the rest surface).
    Several contacts add up. Its known limits (one rigid body, a round footprint, no dent) are
    docs/scene.md's.
    """

    def __init__(self, m: mujoco.MjModel, pins: PinLayout):
        self._body = m.body(SHELL_BODY).id
        self._geom = m.geom(SHELL_BODY).id
        jnt = [m.joint(n).id for n in SHELL_JOINTS]
        self._k = m.jnt_stiffness[jnt]  # a view: in-place changes of the model are seen
        self._jnt = jnt
        self._model = m
        self._two_s2 = 2.0 * float(m.numeric(SHELL_SPREAD_NUMERIC).data[0]) ** 2
        self._pos, self._normal = pins.position, pins.normal
        self._buf = np.zeros(6)

    def contacts(self, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The shell's contacts in the shell's frame: points (k, 3) on the rest surface, and the
        normal (k, 3) and friction (k, 3) parts of the force on the shell [N], split by the
        contact's own normal (so a frictionless contact has no friction part at all)."""
        n = d.ncon
        g = d.contact.geom[:n]
        idx = np.nonzero((g[:, 0] == self._geom) | (g[:, 1] == self._geom))[0]
        if idx.size == 0:
            return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3))
        rot = d.xmat[self._body].reshape(3, 3)
        org = d.xpos[self._body]
        pts, normal, friction = [], [], []
        for i in idx:
            mujoco.mj_contactForce(self._model, d, int(i), self._buf)
            con = d.contact[int(i)]
            frame = con.frame.reshape(3, 3) @ rot  # rows: normal, tangents (shell frame)
            # the contact force acts along +normal on geom2: flip it when the shell is geom1
            sign = 1.0 if con.geom[1] == self._geom else -1.0
            pts.append(rot.T @ (con.pos - org))
            normal.append(sign * self._buf[0] * frame[0])
            friction.append(sign * (self._buf[1:3] @ frame[1:3]))
        return np.asarray(pts), np.asarray(normal), np.asarray(friction)

    def displacement(self, d: mujoco.MjData) -> np.ndarray:
        """(n_pins, 3) marker displacements [m] in the shell's (the membrane's) frame."""
        out = np.zeros_like(self._pos)
        pts, normal, friction = self.contacts(d)
        k_n, k_t = float(self._k[0]), float(self._k[1])
        nn = self._normal
        for p, f_n, f_t in zip(pts, normal, friction, strict=True):
            w = np.exp(-((self._pos - p) ** 2).sum(axis=1) / self._two_s2)
            press = float(np.linalg.norm(f_n))  # the normal force's magnitude (inward)
            shear = f_t[None, :] - (nn @ f_t)[:, None] * nn  # in each marker's tangent plane
            out += w[:, None] * (-press / k_n * nn + shear / k_t)
        return out
