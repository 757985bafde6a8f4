"""Reference pushes: bang-bang minimum-time profiles, sampled at the tactile frame rate.

A bang-bang (minimum-time, bounded-acceleration) profile covers a distance ``D`` in time ``T`` with
constant acceleration ``4D/T^2`` for ``T/2`` and the opposite deceleration after it:
``s(u) = 2u^2`` for ``u = t/T <= 1/2`` and ``1 - 2(1-u)^2`` after; peak speed ``2D/T``.

* ``linear``: 1-DOF push of the finger along the base ``y`` axis.
* ``circular``: 3-DOF arc in the ``y-z`` plane around a centre above the contact (the stem's
  anchor) while the wrist turns about the base ``x`` axis (``Wx``, 45 degrees by default), so the
  membrane keeps facing along the arc.

Poses are ``[x, y, z, roll, pitch, yaw]`` of the finger frame (site ``tcp``) in the base frame
(extrinsic x-y-z Euler angles, R = Rz(yaw) Ry(pitch) Rx(roll)); twists are
``[vx, vy, vz, wx, wy, wz]`` in the base frame, referred to the finger-frame origin.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np

from .constants import TACTILE_FPS
from .errors import ConfigError

__all__ = [
    "TRAJECTORY_KINDS",
    "Trajectory",
    "bang_bang",
    "circular_push",
    "euler_to_mat",
    "linear_push",
    "make_trajectory",
    "mat_to_euler",
]

TrajectoryKind = Literal["linear", "circular"]
TRAJECTORY_KINDS: tuple[str, ...] = ("linear", "circular")


class Trajectory(NamedTuple):
    """A reference push sampled at ``fps``: ``t`` (N,), ``pose`` (N, 6), ``twist`` (N, 6)."""

    kind: str
    t: np.ndarray
    pose: np.ndarray
    twist: np.ndarray
    fps: float

    @property
    def n_steps(self) -> int:
        return len(self.t)


def bang_bang(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalised bang-bang profile ``s(u)`` and its derivative ``ds/du`` for ``u`` in [0, 1]."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    s = np.where(u <= 0.5, 2 * u * u, 1 - 2 * (1 - u) ** 2)
    ds = np.where(u <= 0.5, 4 * u, 4 * (1 - u))
    return s, ds


def euler_to_mat(rpy: np.ndarray) -> np.ndarray:
    """Rotation matrix from extrinsic x-y-z Euler angles (roll, pitch, yaw)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def mat_to_euler(R: np.ndarray) -> np.ndarray:
    """Extrinsic x-y-z Euler angles (roll, pitch, yaw) of a rotation matrix."""
    pitch = np.arcsin(np.clip(-R[2, 0], -1.0, 1.0))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def _check(name: str, v: float, lo: float, hi: float) -> float:
    try:
        fv = float(v)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number in [{lo}, {hi}], got {v!r}") from None
    if not np.isfinite(fv) or not (lo <= fv <= hi):
        raise ConfigError(f"{name} must be in [{lo}, {hi}], got {v!r}")
    return fv


def _times(duration: float, hold: float, fps: float) -> np.ndarray:
    n = round((duration + hold) * fps)
    return np.arange(n) / fps


def linear_push(
    start_pose: np.ndarray,
    distance: float = 0.06,
    duration: float = 2.0,
    direction: int = 1,
    hold: float = 0.25,
    fps: float = TACTILE_FPS,
) -> Trajectory:
    """1-DOF bang-bang push along base ``y`` by ``direction * distance`` [m] over ``duration`` [s],
    then ``hold`` [s] at rest."""
    start = _pose(start_pose)
    distance = _check("distance", distance, 0.0, 0.2)
    duration = _check("duration", duration, 0.2, 20.0)
    if direction not in (1, -1):
        raise ConfigError(f"direction must be +1 or -1, got {direction!r}")
    t = _times(duration, hold, fps)
    s, ds = bang_bang(t / duration)
    pose = np.repeat(start[None, :], len(t), axis=0)
    pose[:, 1] += direction * distance * s
    twist = np.zeros((len(t), 6))
    twist[:, 1] = direction * distance * ds / duration
    return Trajectory("linear", t, pose, twist, fps)


def circular_push(
    start_pose: np.ndarray,
    pivot: np.ndarray,
    angle: float = np.pi / 4,
    duration: float = 2.0,
    direction: int = 1,
    hold: float = 0.25,
    fps: float = TACTILE_FPS,
) -> Trajectory:
    """3-DOF arc: the finger frame rotates about the base-``x`` axis through ``pivot`` (world
    point, typically the stem anchor above the contact) by ``direction * angle`` [rad] on a
    bang-bang profile. This moves the finger along ``y`` and ``z`` and turns the wrist by ``Wx``."""
    start = _pose(start_pose)
    pivot = np.asarray(pivot, dtype=float)
    if pivot.shape != (3,) or not np.all(np.isfinite(pivot)):
        raise ConfigError(f"pivot must be a finite 3-vector, got {pivot!r}")
    angle = _check("angle", angle, 0.0, np.pi / 2)
    duration = _check("duration", duration, 0.2, 20.0)
    if direction not in (1, -1):
        raise ConfigError(f"direction must be +1 or -1, got {direction!r}")
    t = _times(duration, hold, fps)
    s, ds = bang_bang(t / duration)
    phi = direction * angle * s
    dphi = direction * angle * ds / duration
    # Rotating about +x by phi moves a point below the pivot toward +y for phi > 0.
    r0 = start[:3] - pivot
    R0 = euler_to_mat(start[3:])
    pose = np.zeros((len(t), 6))
    twist = np.zeros((len(t), 6))
    for k, (ph, w) in enumerate(zip(phi, dphi, strict=True)):
        c, sn = np.cos(ph), np.sin(ph)
        Rx = np.array([[1, 0, 0], [0, c, -sn], [0, sn, c]])
        r = Rx @ r0
        pose[k, :3] = pivot + r
        pose[k, 3:] = mat_to_euler(Rx @ R0)
        omega = np.array([w, 0.0, 0.0])
        twist[k, :3] = np.cross(omega, r)
        twist[k, 3:] = omega
    return Trajectory("circular", t, pose, twist, fps)


def make_trajectory(
    kind: str,
    start_pose: np.ndarray,
    pivot: np.ndarray | None = None,
    direction: int = 1,
    **kwargs: float,
) -> Trajectory:
    """Build a reference by name (``linear`` or ``circular``)."""
    if kind == "linear":
        return linear_push(start_pose, direction=direction, **kwargs)
    if kind == "circular":
        if pivot is None:
            raise ConfigError("a circular push needs a pivot point")
        return circular_push(start_pose, pivot, direction=direction, **kwargs)
    raise ConfigError(f"trajectory must be one of {TRAJECTORY_KINDS}, got {kind!r}")


def _pose(p: np.ndarray) -> np.ndarray:
    a = np.asarray(p, dtype=float)
    if a.shape != (6,) or not np.all(np.isfinite(a)):
        raise ConfigError(f"a pose must be a finite 6-vector [x y z roll pitch yaw], got {a!r}")
    return a.copy()
