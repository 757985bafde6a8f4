"""The safety filter every Franka command passes, and the errors of a stopped robot.

:class:`SafetyFilter` is pure arithmetic on a stream of finger-frame twists (no SDK: the unit
under test of the limits):

1. speed: the linear and angular parts are scaled into ``max_linear_speed`` /
   ``max_angular_speed``;
2. workspace: per axis, the speed toward a wall of the box is capped to what can still brake
   at half ``max_linear_accel`` before the wall (``sqrt(a d / 2)``), so the finger slows down
   and stops at the box; a finger already outside may only move back toward it;
3. acceleration: the change from the previous command is kept within ``max_*_accel *
   control_dt`` (from rest after a stop); braking back into the window of 2 has priority over
   the rest of the change, and as 2 brakes at half the limit it always fits;
4. the hard wall: the position one period ahead must stay in the box (this alone may exceed
   the acceleration limit, and only when 2-3 could not brake in time).

Its inputs and its output must be finite: a NaN or inf in the command or in the robot state
(the finger position) raises :class:`SafetyStopError` naming the field (:func:`check_finite`,
also the check of any other piece of robot state), and the filter's state (the previous
command) is left as it was, so one bad reading never poisons later commands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from strawpush.core.errors import StrawpushError
from strawpush.robots.base import clip_speed
from strawpush.robots.config import Limits, Workspace

__all__ = [
    "POSE_TOLERANCE",
    "FilterResult",
    "RobotError",
    "SafetyFilter",
    "SafetyStopError",
    "check_finite",
    "check_pose_matrix",
]


class RobotError(StrawpushError, RuntimeError):
    """The robot SDK is missing, the robot cannot be reached, or it refused a command."""


class SafetyStopError(RobotError):
    """The robot was stopped for safety (watchdog, stale tactile stream, non-finite robot
    state, SDK error); commands are refused until
    :meth:`~strawpush.robots.franka.FrankaRobot.clear_fault`."""


def check_finite(what: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float array of ``shape`` with finite entries, else a SafetyStopError
    naming ``what`` (``"robot state position"``) and the values."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise SafetyStopError(f"{what} is not an array of numbers: {value!r} ({e})") from e
    if a.shape != shape:
        raise SafetyStopError(f"{what} has shape {a.shape}, expected {shape}: {a.tolist()}")
    if not np.all(np.isfinite(a)):
        raise SafetyStopError(f"{what} is not finite: {a.tolist()}")
    return a


#: Tolerance on a measured pose matrix: ``max |R^T R - I|`` and the bottom row's distance from
#: ``[0, 0, 0, 1]``. A float64 pose from the arm's kinematics is orthonormal to ~1e-15 (one
#: rounded to float32 on the way to ~1e-7), while a scaled or sheared matrix is off by orders of
#: magnitude; at 1e-6 the finger offset computed from the pose is wrong by < 1e-7 m.
POSE_TOLERANCE = 1e-6


def check_pose_matrix(what: str, T: Any) -> np.ndarray:
    """A 4x4 homogeneous pose: finite entries, bottom row ``[0, 0, 0, 1]`` and a proper rotation
    (orthonormal within :data:`POSE_TOLERANCE`, determinant +1), else a SafetyStopError naming
    the part at fault (``"robot state position"``, ``"... orientation"``)."""
    try:
        a = np.asarray(T, dtype=float)
    except (TypeError, ValueError) as e:
        raise SafetyStopError(f"{what} pose is not a 4x4 matrix of numbers: {T!r} ({e})") from e
    if a.shape != (4, 4):
        raise SafetyStopError(f"{what} pose has shape {a.shape}, expected a 4x4 matrix")
    check_finite(f"{what} position", a[:3, 3], (3,))
    R = check_finite(f"{what} orientation", a[:3, :3], (3, 3))
    check_finite(f"{what} pose matrix", a, (4, 4))
    tol = POSE_TOLERANCE
    if np.max(np.abs(a[3] - (0.0, 0.0, 0.0, 1.0))) > tol:
        raise SafetyStopError(
            f"{what} pose matrix has bottom row {a[3].tolist()}, expected [0, 0, 0, 1] "
            f"(within {tol:g})"
        )
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if err > tol:
        raise SafetyStopError(
            f"{what} orientation is not a rotation matrix: max |R^T R - I| = {err:.3g} "
            f"(allowed: {tol:g}); R = {R.tolist()}"
        )
    det = float(np.linalg.det(R))
    if det < 0:
        raise SafetyStopError(
            f"{what} orientation is a reflection, not a rotation: det R = {det:.6g} "
            "(a rotation has det +1)"
        )
    return a


class FilterResult(NamedTuple):
    """A filtered command and which stages changed it."""

    twist: np.ndarray
    speed_clipped: bool
    workspace_clipped: bool
    accel_clipped: bool
    hard_wall: bool


@dataclass
class SafetyFilter:
    """Speed, workspace and acceleration limits on a stream of finger-frame twists. See the
    module docstring."""

    limits: Limits
    workspace: Workspace
    dt: float
    prev: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def reset(self) -> None:
        """The robot is at rest (after a stop): the next command ramps up from zero."""
        self.prev = np.zeros(6)

    def _brake_speed(self, d: float) -> float:
        """Largest speed toward a wall ``d`` m away that still stops before it, braking at
        half the acceleration limit (headroom for the discrete steps and for other axes)."""
        if d <= 0:
            return 0.0
        a = 0.5 * self.limits.max_linear_accel
        return min(d / self.dt, math.sqrt(a * d))

    def __call__(self, twist: np.ndarray, p_finger: np.ndarray) -> FilterResult:
        lim = self.limits
        t = check_finite("command twist", twist, (6,))
        p = check_finite("robot state position", p_finger, (3,))
        t, speed = clip_speed(t, lim.max_linear_speed, lim.max_angular_speed)  # 1. speed
        vlo, vhi = self._braking_window(p)
        lin = np.clip(t[:3], vlo, vhi)
        wsc = bool(np.any(lin != t[:3]))
        t[:3] = lin
        acc = self._accel(t, vlo, vhi)
        hard = self._hard_wall(t, p)
        check_finite("safety filter output", t, (6,))  # never store or send a NaN
        self.prev = t.copy()
        return FilterResult(t, speed, wsc, acc, hard)

    def _braking_window(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """2. per-axis speed window [vlo, vhi] that can still stop in the box."""
        ws = self.workspace
        vlo, vhi = np.full(3, -np.inf), np.full(3, np.inf)
        for i in range(3):
            lo, hi = ws.lo[i], ws.hi[i]
            if p[i] > hi:
                vhi[i] = 0.0
            elif p[i] < lo:
                vlo[i] = 0.0
            else:
                vhi[i] = self._brake_speed(hi - p[i])
                vlo[i] = -self._brake_speed(p[i] - lo)
        return vlo, vhi

    def _accel(self, t: np.ndarray, vlo: np.ndarray, vhi: np.ndarray) -> bool:
        """3. the change from the previous command within amax * dt (in place); the part
        needed to bring the previous command back into the braking window goes first."""
        lim, dt, prev = self.limits, self.dt, self.prev
        acc = False
        m_lin = np.clip(prev[:3], vlo, vhi) - prev[:3]
        for sl, amax, m in (
            (slice(0, 3), lim.max_linear_accel, m_lin),
            (slice(3, 6), lim.max_angular_accel, np.zeros(3)),
        ):
            budget = amax * dt
            d = t[sl] - prev[sl]
            if float(np.linalg.norm(d)) <= budget:
                continue
            acc = True
            mm = float(m @ m)
            if mm >= budget * budget:  # cannot even brake in time: brake as hard as allowed
                t[sl] = prev[sl] + m * (budget / math.sqrt(mm))
                continue
            r = d - m  # the rest, scaled so that |m + s r| = budget
            rr, mr = float(r @ r), float(m @ r)
            sc = (-mr + math.sqrt(mr * mr - rr * (mm - budget * budget))) / rr
            t[sl] = prev[sl] + m + min(1.0, sc) * r
        return acc

    def _hard_wall(self, t: np.ndarray, p: np.ndarray) -> bool:
        """4. the position one period ahead stays in the box (in place)."""
        ws, dt = self.workspace, self.dt
        hard = False
        for i in range(3):
            lo, hi = ws.lo[i], ws.hi[i]
            if lo <= p[i] <= hi:
                v = min(max(t[i], (lo - p[i]) / dt), (hi - p[i]) / dt)
            else:
                v = min(t[i], 0.0) if p[i] > hi else max(t[i], 0.0)
            if v != t[i]:
                t[i], hard = v, True
        return hard
