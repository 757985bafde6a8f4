"""Simulated robot and tactile sensor over a shared :class:`~strawpush.sim.physics.Physics`.

The simulation is synchronous: ``SimRobot.send_action`` applies the twist for one control period
(``control_dt``, one 60 Hz tactile frame by default) and advances the physics by that much, so a
control loop written for the real robot (observe -> read -> act) runs unchanged in simulation.
Twists become joint motion through mink differential IK on an arm-only model; the joint targets
are interpolated over the physics substeps and tracked by the arm's position actuators.
"""

from __future__ import annotations

import functools

import numpy as np

from strawpush.core import constants as C
from strawpush.core.errors import ConfigError
from strawpush.robots.base import Observation, Robot, TactileFrame, TactileSensor
from strawpush.scene import panda
from strawpush.scene.build import arm_model
from strawpush.scene.ik import CartesianVelocityIK
from strawpush.sim.camera import TactileCamera
from strawpush.sim.physics import Physics
from strawpush.sim.tactile import TactileRenderer

__all__ = ["SimRobot", "SimTactileSensor"]


@functools.cache
def _ik() -> CartesianVelocityIK:
    """One arm-only IK model per process (derived from the scene XML)."""
    return CartesianVelocityIK(arm_model(), C.TCP_SITE)


class SimRobot(Robot):
    """The simulated Franka over the shared ``physics``: ``send_action`` advances it by
    ``control_dt``, one tactile frame, which must be a whole number of physics steps."""

    def __init__(self, physics: Physics):
        super().__init__()
        self.physics = physics
        self.control_dt = 1.0 / C.TACTILE_FPS
        n = self.control_dt / physics.timestep
        if round(n) < 1 or abs(n - round(n)) > 1e-3:
            raise ConfigError(
                f"a control period ({self.control_dt} s, one tactile frame) must be a whole "
                f"number of physics steps; the timestep is {physics.timestep} s"
            )
        self.substeps = round(n)
        self._q_cmd = physics.arm_qpos
        self._ik = _ik()
        self._lead = np.asarray(panda.KV) / np.asarray(panda.KP)

    def _connect(self) -> None:  # the joint command starts at the simulated joints
        self._q_cmd = self.physics.arm_qpos

    def get_observation(self) -> Observation:
        self._require_connected()
        p = self.physics
        return Observation(p.time, p.ee_pose(), p.arm_qpos, p.arm_qvel)

    def send_action(self, twist: np.ndarray) -> np.ndarray:
        self._require_connected()
        sent = self.clip_twist(twist)  # the one check of a twist (shape, real finite, speed)
        self.drive(sent)
        return sent

    def drive(self, twist: np.ndarray) -> None:
        """Advance the simulation by ``control_dt`` under ``twist``, a (6,) float array already
        checked and clipped (:meth:`send_action`; :class:`~strawpush.robots.delayed.LaggedRobot`
        drives it with its lagged velocity); the IK runs unchecked
        (:meth:`~strawpush.scene.ik.CartesianVelocityIK.solve`)."""
        qdot = self._ik.solve(self._q_cmd, twist, self.control_dt)
        q0 = self._q_cmd
        d = self.physics.data
        # Velocity feed-forward: a position actuator with damping kv settles kv/kp * qdot behind
        # its target, so lead the target by that much and the joints track without lag.
        lead = self._lead * qdot
        for k in range(1, self.substeps + 1):
            d.ctrl[:7] = q0 + qdot * (k * self.physics.timestep) + lead
            self.physics.step(check=False)
        self.physics.check_stable()
        self._q_cmd = q0 + qdot * self.control_dt


class SimTactileSensor(TactileSensor):
    """Synthetic tactile camera: renders the membrane's pin travels of the shared physics."""

    def __init__(
        self,
        physics: Physics,
        renderer: TactileRenderer | None = None,
        rng: np.random.Generator | None = None,
        camera: TactileCamera | None = None,
    ):
        super().__init__()
        self.physics = physics
        self.renderer = renderer or TactileRenderer(physics.geometry)
        self.rng = rng
        #: the camera between the membrane and the image (:mod:`strawpush.sim.camera`; None:
        #: the renderer's images as they are)
        self.camera = camera
        self._reference: np.ndarray | None = None

    def read(self) -> TactileFrame:
        self._require_connected()
        ph = self.physics
        # the shear membrane's markers move along the surface too (its whole displacement
        # field); the pin lattice's move along their normals only
        field = ph.pin_displacement() if ph.membrane_model == "shear" else ph.pin_travel()
        img = self.renderer.render(field, rng=self.rng)
        if self.camera is not None:
            img = self.camera.capture(img)
        return TactileFrame(img, self.physics.time)

    def reference(self) -> np.ndarray:
        """The untouched membrane, as this sensor's camera captures it (captured once)."""
        if self.camera is None:
            return self.renderer.reference
        if self._reference is None:
            self._reference = self.camera.reference(self.renderer.reference)
        return self._reference
