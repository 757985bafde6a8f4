"""Cartesian velocity control of the Panda by differential IK (mink + daqp).

Frames and units: twists are ``[vx, vy, vz, wx, wy, wz]`` in m/s and rad/s, expressed in the
arm's base (= world of the arm-only model) frame and *referred to the origin of the controlled
frame* (by default the TCP site): ``v`` is the velocity of that origin, ``w`` the angular
velocity.  Joint vectors are the 7 Panda joint angles [rad] / rates [rad/s].

The IK runs on an arm-only model (:func:`strawpush.scene.build.arm_model`, derived from the
scene XML), so it never sees the DOFs of the rest of a scene (finger pins, plant stems).
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np

from strawpush.core.constants import ARM_JOINTS, TCP_SITE
from strawpush.core.errors import ConfigError
from strawpush.core.spatial import mat_to_quat
from strawpush.scene import panda

__all__ = ["CartesianVelocityIK"]


#: (configuration, position error [m], orientation error [rad]) of one position-IK attempt
_Attempt = tuple[np.ndarray, float, float]


#: The velocity QP: Levenberg-Marquardt damping (regularises near singularities), the frame
#: task's costs [1/m, 1/rad], the posture task's cost [1/rad] and time constant [s] (its mink gain
#: is ``min(1, dt / POSTURE_TIME_CONSTANT)``), the margin [rad] kept inside the joint limits and
#: the qpsolvers back-end. The posture cost is small: the twist is integrated open-loop, so any
#: competition with the frame task shows up as Cartesian drift.
DAMPING = 1e-5
POSITION_COST = ORIENTATION_COST = 1.0
POSTURE_COST = 1e-2
POSTURE_TIME_CONSTANT = 1.0
LIMIT_MARGIN = 0.01
SOLVER = "daqp"
#: Position IK (:meth:`CartesianVelocityIK.solve_pose`): iterations per attempt, the position
#: [m] and orientation [rad] tolerances, and the successes among the restarts it compares.
POSE_ITERS = 300
POSE_TOL = (1e-4, 1e-3)
POSE_FOUND = 4


class CartesianVelocityIK:
    """Differential IK: a Cartesian twist of one site → Panda joint velocities.

    One QP per call (mink ``solve_ik`` with daqp): a :class:`mink.FrameTask` whose target is
    the frame's current pose advanced by ``twist * dt``, a weak :class:`mink.PostureTask`
    pulling the redundant DOF towards :data:`panda.Q_HOME`, and :class:`mink.ConfigurationLimit`
    + :class:`mink.VelocityLimit` constraints (the QP's constants are this module's; the joint
    rates stay within :data:`panda.VELOCITY_LIMITS`).  All mink objects are created once in the
    constructor and reused.

    Args:
        model: Arm-only model (``nq == 7``): :func:`strawpush.scene.build.arm_model`.
        frame_name: Name of the controlled site (default :data:`TCP_SITE`).
    """

    def __init__(self, model: mujoco.MjModel, frame_name: str = TCP_SITE) -> None:
        if model.nq != 7 or model.nv != 7:
            raise ConfigError(
                f"model must be an arm-only model with 7 DOFs (see scene.build.arm_model), "
                f"got nq={model.nq}, nv={model.nv}"
            )
        self._frame_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, frame_name)
        if self._frame_id < 0:
            raise ConfigError(f"model has no site named {frame_name!r}", param="frame_name")
        self.model = model
        self.frame_name = frame_name
        self.q_nominal = panda.Q_HOME.copy()
        self.configuration = mink.Configuration(model)
        data = self.configuration.data
        self._xpos, self._xmat = data.site_xpos, data.site_xmat
        self.frame_task = mink.FrameTask(
            frame_name,
            "site",
            position_cost=POSITION_COST,
            orientation_cost=ORIENTATION_COST,
            gain=1.0,
        )
        self.posture_task = mink.PostureTask(model, cost=POSTURE_COST)
        self.posture_task.set_target(self.q_nominal)
        self._vel_tasks: list[mink.Task] = [self.frame_task, self.posture_task]
        self.config_limit = mink.ConfigurationLimit(
            model, gain=0.95, min_distance_from_limits=LIMIT_MARGIN
        )
        self.velocity_limit = mink.VelocityLimit(
            model, {j: float(v) for j, v in zip(ARM_JOINTS, panda.VELOCITY_LIMITS, strict=True)}
        )
        self._limits: list[mink.Limit] = [self.config_limit, self.velocity_limit]
        self._q_lo = panda.JOINT_LIMITS[:, 0] + LIMIT_MARGIN
        self._q_hi = panda.JOINT_LIMITS[:, 1] - LIMIT_MARGIN
        self._dquat = np.empty(4)  # scratch buffers
        self._target = np.empty(7)  # wxyz_xyz

    def solve(self, q: np.ndarray, twist: np.ndarray, dt: float) -> np.ndarray:
        """Joint velocities (7,) [rad/s] that realise ``twist`` of the frame over ``dt``.

        Args:
            q: Current joint configuration (7,) [rad].
            twist: ``[vx, vy, vz, wx, wy, wz]`` in the base frame, referred to the frame's
                origin [m/s, rad/s].
            dt: Control period [s] (the twist is applied for ``dt``).

        The QP target is ``p + v dt``, ``exp([w] dt) R``.  Joint rates respect the velocity
        limits and keep the joints within their position limits; when a limit binds, the twist
        is achieved only in the least-squares sense.  ``q`` outside the joint limits (minus
        ``LIMIT_MARGIN``) is clipped into them first, so the QP is always feasible.  The inputs
        are checked where they enter: :class:`~strawpush.robots.SimRobot` validates a twist
        once, in ``send_action``, and calls this once per control step.
        """
        # Clip into the (margin-shrunk) limits: a simulated joint slightly past its limit would
        # otherwise make the ConfigurationLimit infeasible.  dq = 0 is then always feasible.
        cfg = self.configuration
        cfg.update(np.clip(q, self._q_lo, self._q_hi))
        fid = self._frame_id
        # target rotation: exp([w] dt) · R (world-frame angular velocity)
        wdt = twist[3:] * dt
        ang = float(np.linalg.norm(wdt))
        quat = mat_to_quat(self._xmat[fid])
        if ang > 0.0:
            dquat = self._dquat
            mujoco.mju_axisAngle2Quat(dquat, wdt / ang, ang)
            tq = self._target[:4]
            mujoco.mju_mulQuat(tq, dquat, quat)
        else:
            self._target[:4] = quat
        self._target[4:] = self._xpos[fid] + twist[:3] * dt
        self.frame_task.set_target(mink.SE3(wxyz_xyz=self._target))
        self.posture_task.gain = min(1.0, dt / POSTURE_TIME_CONSTANT)
        v = mink.solve_ik(
            cfg, self._vel_tasks, dt, solver=SOLVER, damping=DAMPING, limits=self._limits
        )
        return np.asarray(v, dtype=float)

    def solve_pose(
        self, q0: np.ndarray, target_pos: np.ndarray, target_rotmat: np.ndarray, restarts: int = 40
    ) -> np.ndarray:
        """Position-level IK: joint angles (7,) putting the frame at a target pose.

        Iterates damped QP steps (frame task with error-dependent LM damping, weak posture
        task towards ``q_nominal``, joint limits with ``LIMIT_MARGIN``) from ``q0`` until the
        errors are within :data:`POSE_TOL`.  If that local search fails (Newton-type IK gets
        stuck on joint limits), it is restarted from up to ``restarts`` random configurations
        (``np.random.default_rng(0)``, deterministic) and the successful solution closest to
        ``q0`` among the first :data:`POSE_FOUND` found is returned; if none succeeds, a
        :class:`ConfigError` (the target is unreachable).

        Args:
            q0: Start configuration (7,) [rad]; the solution is the one "near" it.
            target_pos: Target position (3,) [m] in the base frame.
            target_rotmat: Target orientation (3, 3) (columns = frame axes in the base frame).
            restarts: Number of random restarts if the attempt from ``q0`` fails (0: none).
        """
        task = mink.FrameTask(
            self.frame_name, "site", position_cost=1.0, orientation_cost=1.0, lm_damping=1e-2
        )
        task.set_target(mink.SE3(wxyz_xyz=np.concatenate([mat_to_quat(target_rotmat), target_pos])))
        posture = mink.PostureTask(self.model, cost=1e-3, gain=0.1)
        posture.set_target(self.q_nominal)
        tasks: list[mink.Task] = [task, posture]
        res = self._attempt(tasks, target_pos, target_rotmat, q0)
        if not _ok(res):
            rng, lo, hi = (
                np.random.default_rng(0),
                panda.JOINT_LIMITS[:, 0],
                panda.JOINT_LIMITS[:, 1],
            )
            found: list[_Attempt] = []
            for _ in range(restarts):
                r = self._attempt(tasks, target_pos, target_rotmat, rng.uniform(lo, hi))
                if _ok(r):
                    found.append(r)
                    if len(found) >= POSE_FOUND:
                        break
                elif _score(r) < _score(res):
                    res = r
            if found:
                res = min(found, key=lambda r: float(np.linalg.norm(r[0] - q0)))
        if not _ok(res):
            raise ConfigError(
                f"solve_pose did not reach the target (position error {res[1] * 1e3:.2f} mm, "
                f"orientation error {res[2]:.4f} rad after {restarts} restarts); the pose is "
                "probably unreachable within the joint limits"
            )
        self.configuration.update(res[0])
        return res[0]

    def _attempt(
        self, tasks: list[mink.Task], p_t: np.ndarray, R_t: np.ndarray, q: np.ndarray
    ) -> _Attempt:
        """Damped QP steps of :meth:`solve_pose` from ``q``: the best configuration seen (stops
        on stalling)."""
        lo, hi = panda.JOINT_LIMITS[:, 0], panda.JOINT_LIMITS[:, 1]
        cfg = self.configuration
        cfg.update(np.clip(q, lo, hi))
        best: _Attempt = (cfg.q, np.inf, np.inf)
        stall, limits = 0, [self.config_limit]
        for _ in range(POSE_ITERS):
            e_pos = float(np.linalg.norm(self._xpos[self._frame_id] - p_t))
            r = (cfg.q, e_pos, _rot_angle(self._xmat[self._frame_id].reshape(3, 3).T @ R_t))
            if _score(r) < 0.999 * _score(best):
                best, stall = r, 0
            else:
                stall += 1
            if _ok(r) or stall > 30:
                break
            v = mink.solve_ik(cfg, tasks, 1.0, solver=SOLVER, damping=1e-6, limits=limits)
            cfg.integrate_inplace(v, 1.0)
        return np.clip(best[0], lo, hi), best[1], best[2]


def _score(r: _Attempt) -> float:
    return r[1] / POSE_TOL[0] + r[2] / POSE_TOL[1]


def _ok(r: _Attempt) -> bool:
    return r[1] < POSE_TOL[0] and r[2] < POSE_TOL[1]


def _rot_angle(R: np.ndarray) -> float:
    """Rotation angle [rad] of a rotation matrix."""
    c = (np.trace(R) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))
