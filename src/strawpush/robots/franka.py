"""The real Franka Panda over franky-control, with the safety a lab needs.

``FrankaRobot`` implements :class:`~strawpush.robots.base.Robot`: a controller written for
:class:`~strawpush.robots.sim.SimRobot` runs on it unchanged. The SDK (``pip install
"strawpush[franka]"``, i.e. ``franky-control``) is imported in :meth:`FrankaRobot.connect`, never
at import time; a dry run passes :mod:`strawpush.robots.dryrun`'s simulated one as ``backend``.

Poses and twists are :mod:`strawpush.robots.base`'s, of the finger frame: franky's
``end_effector_pose`` times the fixed ``FrankaConfig.tcp`` transform; franky is sent the twist
referred to its end-effector origin (``v_ee = v_f + w x (p_ee - p_f)``).

Every command passes :class:`~strawpush.robots.safety.SafetyFilter` (its module docstring
gives the limits) before it reaches franky. The robot state franky reports (the end-effector
pose, the joint positions and velocities) is checked on every read
(:func:`~strawpush.robots.safety.check_pose_matrix`, ``check_finite``): a bad one stops the
robot and raises :class:`SafetyStopError` naming the field, so no command is computed from it.

A watchdog thread stops the robot when no command arrived for ``watchdog_timeout`` (about two
control periods) or, with a sensor attached (:meth:`FrankaRobot.attach_sensor`), when the
tactile image is older than ``max_frame_age``; franky itself holds each velocity command for
``watchdog_timeout`` only and then brakes, so the robot stops even if this process dies. After
such a safety stop every command raises :class:`SafetyStopError` until :meth:`clear_fault`
(a timeout after a zero command, the end of a push, only brakes: no fault).
``disconnect()`` (and leaving the ``with`` block, by an exception or Ctrl-C) always stops; a
stop whose planned and hard stops both fail raises :class:`SafetyStopError` naming both causes.

Not verified without the robot: franky's exact signatures across versions (the calls used are
``Robot(host)``, ``recover_from_errors()``, ``relative_dynamics_factor``,
``move(motion, asynchronous=True)``, ``join_motion()``, ``stop()``,
``CartesianVelocityMotion(Twist(linear, angular), Duration(ms))``,
``CartesianVelocityStopMotion()``, ``CartesianMotion(Affine(translation, quaternion_xyzw))``,
``current_cartesian_state.pose.end_effector_pose.matrix``, ``current_joint_state.position /
.velocity``), the real braking distances, and the timing on a real-time kernel.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from strawpush.core.errors import ConfigError
from strawpush.core.spatial import finger_to_ee_twist, mat_to_quat, matrix_to_pose, pose_to_matrix
from strawpush.robots.base import Observation, Robot, check_vector
from strawpush.robots.config import FrankaConfig
from strawpush.robots.safety import (
    FilterResult,
    RobotError,
    SafetyFilter,
    SafetyStopError,
    check_finite,
    check_pose_matrix,
)

__all__ = ["FrankaRobot", "StopEvent"]

#: Largest |roll|, |pitch|, |yaw| move_to accepts [rad]: one full turn either way.
MAX_ANGLE = 2.0 * math.pi


# --- the robot -------------------------------------------------------------------------------
@dataclass
class StopEvent:
    """A stop the robot was sent: monotonic time [s] and why."""

    t: float
    reason: str


class FrankaRobot(Robot):
    """The real arm over franky-control. Use as a context manager so it always stops.

    Args:
        config: :class:`~strawpush.robots.config.FrankaConfig` (host, limits, workspace, tcp,
            watchdog, ...).
        backend: the franky module (default: ``import franky`` at connect); the dry run and
            the tests pass :func:`~strawpush.robots.dryrun.simulated_franky`'s.
    """

    def __init__(self, config: FrankaConfig | None = None, backend: Any = None):
        super().__init__()
        self.config = cfg = config or FrankaConfig()
        self.max_linear_speed = cfg.limits.max_linear_speed
        self.max_angular_speed = cfg.limits.max_angular_speed
        self.control_dt = cfg.control_dt
        self.filter = SafetyFilter(cfg.limits, cfg.workspace, cfg.control_dt)
        self._backend = backend
        self._tcp = pose_to_matrix(cfg.tcp)
        self._tcp_inv = np.linalg.inv(self._tcp)
        self._sdk: Any = None
        self._robot: Any = None
        self._lock = threading.RLock()  # one franky call at a time (main + watchdog threads)
        self._armed = False  # a velocity command is active: the watchdog watches
        self._last_cmd_t = -math.inf
        self._fault: str | None = None
        self._sensor_age: Callable[[], float] | None = None
        self._stop_evt = threading.Event()
        self._watchdog: threading.Thread | None = None
        self.stops: list[StopEvent] = []
        self.commands_sent = 0
        self.last_filter: FilterResult | None = None

    # --- connection --------------------------------------------------------------------------
    def _connect(self) -> None:
        self._sdk = self._backend
        if self._sdk is None:
            try:
                import franky  # type: ignore[import-not-found]  # the SDK: only at connect
            except ImportError as e:
                raise RobotError(
                    f"FrankaRobot needs franky-control, which is not installed ({e}); install "
                    'it with: pip install "strawpush[franka]"  (or: pip install franky-control)'
                ) from e
            self._sdk = franky
        host = self.config.host
        try:
            self._robot = self._sdk.Robot(host)
            self._robot.recover_from_errors()
            self._robot.relative_dynamics_factor = self.config.dynamics_factor
        except Exception as e:
            self._robot = None
            raise RobotError(
                f"could not connect to the Franka at {host!r} ({e}); check the network cable, "
                "that FCI is enabled in Desk, the brakes are open and the user stop is released"
            ) from e
        self._fault = None
        self._armed = False
        self.filter.reset()
        self._stop_evt.clear()
        self._watchdog = threading.Thread(target=self._watch, name="franka-watchdog", daemon=True)
        self._watchdog.start()

    def _disconnect(self) -> None:
        try:
            self.stop("disconnect", wait=True)
        finally:
            self._stop_evt.set()
            if self._watchdog is not None:
                self._watchdog.join(timeout=1.0)
                self._watchdog = None
            self._robot = None

    # --- sensor guard ------------------------------------------------------------------------
    def attach_sensor(self, sensor: Any) -> None:
        """Watch a tactile stream: refuse to move, and stop, when its newest frame is older
        than ``max_frame_age``. ``sensor`` has ``frame_age()`` [s] (CameraTactileSensor)."""
        age = getattr(sensor, "frame_age", None)
        if not callable(age):
            raise ConfigError(
                f"attach_sensor needs a sensor with frame_age() (CameraTactileSensor), got "
                f"{type(sensor).__name__}"
            )
        self._sensor_age = age

    def _stale(self) -> str | None:
        if self._sensor_age is None:
            return None
        try:
            age = float(self._sensor_age())
        except Exception as e:  # a broken sensor (a camera fault) is a stale sensor
            return f"tactile stream failed: {e}"
        if not age <= self.config.max_frame_age:  # NaN/inf too
            return (
                f"tactile stream stale: newest frame {age:.3f} s old (allowed: "
                f"franka.max_frame_age = {self.config.max_frame_age} s)"
            )
        return None

    def _refuse_if_stopped(self) -> None:
        if self._fault is not None:
            raise SafetyStopError(f"robot stopped: {self._fault}; call clear_fault() to go on")

    def require_ready(self) -> None:
        """Raise unless the robot may start moving: connected, no fault, fresh tactile frames."""
        self._require_connected()
        self._refuse_if_stopped()
        stale = self._stale()
        if stale is not None:
            raise SafetyStopError(f"refusing to move: {stale}")

    # --- faults and stops --------------------------------------------------------------------
    @property
    def fault(self) -> str | None:
        """Why the robot was stopped for safety (None: no fault)."""
        return self._fault

    def clear_fault(self) -> None:
        """Acknowledge a safety stop; commands are accepted again (from rest)."""
        with self._lock:
            self._fault = None
            self.filter.reset()
            if self._robot is not None:
                self._robot.recover_from_errors()

    def _trip(self, reason: str) -> None:
        with self._lock:
            if self._fault is None:
                self._fault = reason
            self.stop(reason)

    def stop(self, reason: str = "stop", wait: bool = False) -> None:
        """Brake to rest now (franky plans the deceleration); ``wait`` blocks until at rest.
        If the planned stop fails, franky's hard ``stop()`` is tried; if that fails too, the
        robot may still be moving: a fault, and a SafetyStopError naming both causes. Safe to
        call at any time, from any thread."""
        with self._lock:
            self._armed = False
            self.filter.reset()
            robot, sdk = self._robot, self._sdk
            if robot is None:
                return
            self.stops.append(StopEvent(time.monotonic(), reason))
            try:
                robot.move(sdk.CartesianVelocityStopMotion(), asynchronous=True)
                if wait:
                    robot.join_motion()
                return
            except Exception as e:  # the planned stop failed: stop hard
                planned = e
            try:
                robot.stop()
            except Exception as e:
                msg = (
                    f"could not stop the robot ({reason}): the planned stop failed "
                    f"({type(planned).__name__}: {planned}) and the hard stop failed "
                    f"({type(e).__name__}: {e}); it may still be moving: use the user stop"
                )
                self._fault = msg  # it names the reason of the stop too
                raise SafetyStopError(msg) from e

    def _watch(self) -> None:
        """The watchdog thread: each tick, stop on a command timeout or a stale tactile stream
        (a failed stop keeps its fault, so commands stay refused)."""
        cfg = self.config
        tick = min(cfg.control_dt, cfg.watchdog_timeout) / 4.0
        while not self._stop_evt.wait(tick):
            if not self._armed:
                continue
            since = time.monotonic() - self._last_cmd_t
            stale = None if since > cfg.watchdog_timeout else self._stale()
            with contextlib.suppress(SafetyStopError):
                if since > cfg.watchdog_timeout and not np.any(self.filter.prev):
                    self.stop("watchdog: idle after a zero command")  # rest: just disarm
                elif since > cfg.watchdog_timeout:
                    self._trip(
                        f"watchdog: no command for {since:.3f} s (allowed: "
                        f"franka.watchdog_timeout = {cfg.watchdog_timeout} s)"
                    )
                elif stale is not None:
                    self._trip(stale)

    # --- state -------------------------------------------------------------------------------
    def _state_fault(self, e: Exception, what: str) -> SafetyStopError:
        """Stop the robot (a fault) for an unreadable or non-finite state reading."""
        reason = str(e) if isinstance(e, SafetyStopError) else f"{what} unreadable ({e})"
        self._trip(reason)
        return SafetyStopError(f"robot stopped: {reason}")

    def _ee_matrix(self) -> np.ndarray:
        """franky's end-effector pose (4x4), checked finite: else the robot stops."""
        try:
            T = self._robot.current_cartesian_state.pose.end_effector_pose.matrix
            return check_pose_matrix("robot state", T)
        except Exception as e:
            raise self._state_fault(e, "robot state end_effector_pose") from e

    def _joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """franky's joint positions and velocities (7,), checked finite: else the robot stops."""
        try:
            js = self._robot.current_joint_state
            q = check_finite("robot state joint position", js.position, (7,))
            dq = check_finite("robot state joint velocity", js.velocity, (7,))
        except Exception as e:
            raise self._state_fault(e, "robot state joint_state") from e
        return q, dq

    def get_observation(self) -> Observation:
        self._require_connected()
        t = time.monotonic()
        with self._lock:
            T = self._ee_matrix() @ self._tcp
            q, dq = self._joint_state()
        return Observation(t, matrix_to_pose(T), q, dq)

    # --- commands ----------------------------------------------------------------------------
    def send_action(self, twist: np.ndarray) -> np.ndarray:
        """Filter the finger twist (speed, workspace, acceleration: the limits are the
        filter's alone) and send it to franky for one watchdog period; returns the twist sent
        (finger frame). A non-finite robot state stops the robot and raises SafetyStopError;
        nothing non-finite is ever sent."""
        self._require_connected()
        t = check_vector("twist", twist, (6,))  # shape, real finite numbers (ConfigError)
        with self._lock:
            self._refuse_if_stopped()
            stale = self._stale()
            if stale is not None:
                self._trip(stale)
                raise SafetyStopError(f"robot stopped: {stale}")
            T_ee = self._ee_matrix()
            self._joint_state()  # a NaN anywhere in the state stops the robot
            p_ee = T_ee[:3, 3]
            p_f = (T_ee @ self._tcp)[:3, 3]
            try:
                res = self.filter(t, p_f)
            except SafetyStopError as e:
                raise self._state_fault(e, "safety filter") from e
            ee = finger_to_ee_twist(res.twist, p_f, p_ee)  # of finite, checked values: finite
            sdk, ms = self._sdk, max(1, round(1000.0 * self.config.watchdog_timeout))
            try:
                motion = sdk.CartesianVelocityMotion(
                    sdk.Twist(ee[:3].tolist(), ee[3:].tolist()), sdk.Duration(ms)
                )
                self._robot.move(motion, asynchronous=True)
            except Exception as e:
                self._trip(f"franky refused the velocity command ({e})")
                raise SafetyStopError(f"robot stopped: franky refused the command: {e}") from e
            self._last_cmd_t = time.monotonic()
            self._armed = True
            self.commands_sent += 1
            self.last_filter = res
        return res.twist

    def move_to(self, pose: Any) -> None:
        """Move the finger frame to ``pose`` ``[x y z roll pitch yaw]`` (a blocking franky
        Cartesian motion at ``move_speed``). ``pose`` is six real finite numbers: ``x y z``
        inside the workspace box [m], each angle within ``[-2 pi, 2 pi]`` [rad]; anything else
        is a ConfigError and nothing moves."""
        self._require_connected()
        target = check_vector("move_to pose [x y z roll pitch yaw]", pose, (6,))
        if np.any(np.abs(target[3:]) > MAX_ANGLE):
            raise ConfigError(
                f"move_to pose angles (roll pitch yaw) must be within [-2 pi, 2 pi] rad, got "
                f"{target[3:].tolist()}"
            )
        ws = self.config.workspace
        if not ws.contains(target):
            raise ConfigError(
                f"target {target[:3].tolist()} is outside the workspace box lo={list(ws.lo)} "
                f"hi={list(ws.hi)}"
            )
        with self._lock:
            self._refuse_if_stopped()
            self.stop("before a Cartesian move", wait=True)
            T = pose_to_matrix(target) @ self._tcp_inv
            quat = mat_to_quat(T[:3, :3], order="xyzw")
            sdk = self._sdk
            try:
                motion = sdk.CartesianMotion(sdk.Affine(T[:3, 3].tolist(), quat.tolist()))
                self._robot.move(motion, relative_dynamics_factor=self.config.move_speed)
            except Exception as e:
                self._trip(f"franky failed the Cartesian move ({e})")
                raise SafetyStopError(
                    f"robot stopped: the move to {target.tolist()} failed: {e}"
                ) from e
