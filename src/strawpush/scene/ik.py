"""Cartesian velocity control of the Panda by differential IK (mink + daqp).

Frames and units: twists are ``[vx, vy, vz, wx, wy, wz]`` in m/s and rad/s, expressed in the
arm's base (= world of the arm-only model) frame and *referred to the origin of the controlled
frame* (by default the TCP site): ``v`` is the velocity of that origin, ``w`` the angular
velocity.  Joint vectors are the 7 Panda joint angles [rad] / rates [rad/s].

The IK runs on an arm-only model (:func:`strawpush.scene.build.arm_model`, derived from the
scene XML, or :func:`strawpush.scene.panda_mjcf.build_arm_model`), so it never sees the DOFs of
the rest of a scene (finger pins, plant stems).
"""

from __future__ import annotations

from collections.abc import Sequence

import mink
import mujoco
import numpy as np

from strawpush.core.config import check_int, check_number
from strawpush.core.constants import ARM_JOINTS, TCP_SITE
from strawpush.core.errors import ConfigError
from strawpush.core.spatial import mat_to_quat
from strawpush.scene import panda
from strawpush.scene.panda import check_array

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


class CartesianVelocityIK:
    """Differential IK: a Cartesian twist of one site → Panda joint velocities.

    One QP per call (mink ``solve_ik`` with daqp): a :class:`mink.FrameTask` whose target is
    the frame's current pose advanced by ``twist * dt``, a weak :class:`mink.PostureTask`
    pulling the redundant DOF towards :data:`panda.Q_HOME`, and :class:`mink.ConfigurationLimit`
    + :class:`mink.VelocityLimit` constraints (the QP's constants are this module's).  All mink
    objects are created once in the constructor and reused.

    Args:
        model: Arm-only model (``nq == 7``): :func:`strawpush.scene.build.arm_model` or
            :func:`strawpush.scene.panda_mjcf.build_arm_model`.
        frame_name: Name of the controlled site (default :data:`TCP_SITE`).
        velocity_scale: Factor (0, 1] applied to :data:`panda.VELOCITY_LIMITS`.
    """

    def __init__(
        self, model: mujoco.MjModel, frame_name: str = TCP_SITE, *, velocity_scale: float = 1.0
    ) -> None:
        self._frame_id = _frame_id(model, frame_name)
        velocity_scale = check_number("velocity_scale", velocity_scale, 0.0, 1.0, lo_open=True)
        self.model = model
        self.frame_name = frame_name
        self.q_nominal = panda.Q_HOME.copy()
        self.velocity_limits = panda.VELOCITY_LIMITS * velocity_scale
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
            model, {j: float(v) for j, v in zip(ARM_JOINTS, self.velocity_limits, strict=True)}
        )
        self._limits: list[mink.Limit] = [self.config_limit, self.velocity_limit]
        self._q_lo = panda.JOINT_LIMITS[:, 0] + LIMIT_MARGIN
        self._q_hi = panda.JOINT_LIMITS[:, 1] - LIMIT_MARGIN
        self._dquat = np.empty(4)  # scratch buffers
        self._target = np.empty(7)  # wxyz_xyz

    # ------------------------------------------------------------------------------------
    def frame_pose(self, q: np.ndarray | Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and rotation matrix (3, 3) of the controlled frame at ``q``."""
        q = check_array("q", q, (7,))
        self.configuration.update(q)
        return self._xpos[self._frame_id].copy(), self._xmat[self._frame_id].reshape(3, 3).copy()

    def joint_velocity(
        self, q: np.ndarray | Sequence[float], twist: np.ndarray | Sequence[float], dt: float
    ) -> np.ndarray:
        """Joint velocities (7,) [rad/s] that realise ``twist`` of the frame over ``dt``.

        Args:
            q: Current joint configuration (7,) [rad].
            twist: ``[vx, vy, vz, wx, wy, wz]`` in the base frame, referred to the frame's
                origin [m/s, rad/s].
            dt: Control period [s] (the twist is applied for ``dt``).

        The QP target is ``p + v dt``, ``exp([w] dt) R``.  Joint rates respect the velocity
        limits and keep the joints within their position limits; when a limit binds, the twist
        is achieved only in the least-squares sense.  ``q`` outside the joint limits (minus
        ``LIMIT_MARGIN``) is clipped into them first, so the QP is always feasible.
        """
        q_arr = check_array("q", q, (7,))
        twist = check_array("twist", twist, (6,))
        dt = check_number("dt", dt, lo=0.0, unit="s", lo_open=True)
        return self.solve(q_arr, twist, dt)

    def solve(self, q: np.ndarray, twist: np.ndarray, dt: float) -> np.ndarray:
        """:meth:`joint_velocity` for inputs already checked where they entered (``q`` (7,) and
        ``twist`` (6,) finite float arrays, ``dt`` > 0): :class:`~strawpush.robots.SimRobot`
        validates a twist once, in ``send_action``, and calls this once per control step."""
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
        self,
        q0: np.ndarray | Sequence[float],
        target_pos: np.ndarray | Sequence[float],
        target_rotmat: np.ndarray | Sequence[Sequence[float]],
        iters: int = 300,
        pos_tol: float = 1e-4,
        rot_tol: float = 1e-3,
        restarts: int = 40,
        seed: int = 0,
        raise_on_failure: bool = True,
    ) -> np.ndarray:
        """Position-level IK: joint angles (7,) putting the frame at a target pose.

        Iterates damped QP steps (frame task with error-dependent LM damping, weak posture
        task towards ``q_nominal``, joint limits with ``LIMIT_MARGIN``) from ``q0``.  If that
        local search fails (Newton-type IK gets stuck on joint limits), it is restarted from up
        to ``restarts`` random configurations (``np.random.default_rng(seed)``, deterministic)
        and the successful solution closest to ``q0`` among the first few found is returned.

        Args:
            q0: Start configuration (7,) [rad]; the solution is the one "near" it.
            target_pos: Target position (3,) [m] in the base frame.
            target_rotmat: Target orientation (3, 3) (columns = frame axes in the base frame).
            iters: Maximum number of iterations per attempt.
            pos_tol: Position tolerance [m].
            rot_tol: Orientation tolerance [rad].
            restarts: Number of random restarts if the attempt from ``q0`` fails (0: none).
            seed: Seed of the restart generator.
            raise_on_failure: Raise :class:`ConfigError` if no attempt meets the tolerances
                (target unreachable); otherwise return the best configuration found.
        """
        q_start = check_array("q0", q0, (7,))
        p_t = check_array("target_pos", target_pos, (3,))
        R_t = check_array("target_rotmat", target_rotmat, (3, 3))
        if not np.allclose(R_t.T @ R_t, np.eye(3), atol=1e-6) or np.linalg.det(R_t) < 0.0:
            raise ConfigError(
                "target_rotmat must be a proper rotation matrix (R^T R = I, det = 1)",
                param="target_rotmat",
            )
        search = _PoseSearch(
            self,
            p_t,
            R_t,
            iters=check_int("iters", iters, 1, 1_000_000),
            pos_tol=check_number("pos_tol", pos_tol, lo=0.0, unit="m", lo_open=True),
            rot_tol=check_number("rot_tol", rot_tol, lo=0.0, unit="rad", lo_open=True),
        )
        restarts = check_int("restarts", restarts, 0, 1_000_000)
        res = search.attempt(q_start)
        if not search.ok(res) and restarts > 0:
            res = search.restart(res, q_start, restarts, seed)
        if raise_on_failure and not search.ok(res):
            raise ConfigError(
                f"solve_pose did not reach the target (position error {res[1] * 1e3:.2f} mm, "
                f"orientation error {res[2]:.4f} rad after {restarts} restarts); the pose is "
                "probably unreachable within the joint limits"
            )
        self.configuration.update(res[0])
        return res[0]


class _PoseSearch:
    """One :meth:`CartesianVelocityIK.solve_pose` call: its QP tasks, tolerances and attempts."""

    def __init__(
        self,
        ik: CartesianVelocityIK,
        p_t: np.ndarray,
        R_t: np.ndarray,
        iters: int,
        pos_tol: float,
        rot_tol: float,
    ) -> None:
        self.ik, self.p_t, self.R_t = ik, p_t, R_t
        self.iters, self.pos_tol, self.rot_tol = iters, pos_tol, rot_tol
        self.lo, self.hi = panda.JOINT_LIMITS[:, 0], panda.JOINT_LIMITS[:, 1]
        task = mink.FrameTask(
            ik.frame_name,
            "site",
            position_cost=1.0,
            orientation_cost=1.0,
            lm_damping=1e-2,
        )
        task.set_target(mink.SE3(wxyz_xyz=np.concatenate([mat_to_quat(R_t), p_t])))
        posture = mink.PostureTask(ik.model, cost=1e-3, gain=0.1)
        posture.set_target(ik.q_nominal)
        self.tasks: list[mink.Task] = [task, posture]
        self.limits: list[mink.Limit] = [ik.config_limit]

    def ok(self, res: _Attempt) -> bool:
        return res[1] < self.pos_tol and res[2] < self.rot_tol

    def score(self, res: _Attempt) -> float:
        return res[1] / self.pos_tol + res[2] / self.rot_tol

    def attempt(self, q: np.ndarray) -> _Attempt:
        """Damped QP steps from ``q``; the best configuration seen (stops on stalling)."""
        ik = self.ik
        cfg = ik.configuration
        cfg.update(np.clip(q, self.lo, self.hi))
        best = (cfg.q, np.inf, np.inf)
        best_score, stall = np.inf, 0
        for _ in range(self.iters):
            e_pos = float(np.linalg.norm(ik._xpos[ik._frame_id] - self.p_t))
            e_rot = _rot_angle(ik._xmat[ik._frame_id].reshape(3, 3).T @ self.R_t)
            score = e_pos / self.pos_tol + e_rot / self.rot_tol
            if score < 0.999 * best_score:
                best, best_score, stall = (cfg.q, e_pos, e_rot), score, 0
            else:
                stall += 1
            if (e_pos < self.pos_tol and e_rot < self.rot_tol) or stall > 30:
                break
            v = mink.solve_ik(cfg, self.tasks, 1.0, solver=SOLVER, damping=1e-6, limits=self.limits)
            cfg.integrate_inplace(v, 1.0)
        return np.clip(best[0], self.lo, self.hi), best[1], best[2]

    def restart(self, first: _Attempt, q_start: np.ndarray, restarts: int, seed: int) -> _Attempt:
        """Up to ``restarts`` attempts from random configurations: the success closest to
        ``q_start`` among the first four, else the best failure (``first`` included)."""
        rng = np.random.default_rng(seed)
        found: list[_Attempt] = []
        best_fail = first
        for _ in range(restarts):
            r = self.attempt(rng.uniform(self.lo, self.hi))
            if self.ok(r):
                found.append(r)
                if len(found) >= 4:
                    break
            elif self.score(r) < self.score(best_fail):
                best_fail = r
        if found:
            return min(found, key=lambda r: float(np.linalg.norm(r[0] - q_start)))
        return best_fail


def _frame_id(model: mujoco.MjModel, frame_name: str) -> int:
    """Id of the controlled site, after checking that ``model`` is an arm-only Panda."""
    if not isinstance(model, mujoco.MjModel):
        raise ConfigError(f"model must be a mujoco.MjModel, got {type(model).__name__}")
    if model.nq != 7 or model.nv != 7:
        raise ConfigError(
            f"model must be an arm-only model with 7 DOFs (see panda_mjcf.build_arm_model), "
            f"got nq={model.nq}, nv={model.nv}"
        )
    for j in ARM_JOINTS:
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) < 0:
            raise ConfigError(f"model has no joint named {j!r}")
    fid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, frame_name)
    if fid < 0:
        raise ConfigError(f"model has no site named {frame_name!r}", param="frame_name")
    return fid


def _rot_angle(R: np.ndarray) -> float:
    """Rotation angle [rad] of a rotation matrix."""
    c = (np.trace(R) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))
