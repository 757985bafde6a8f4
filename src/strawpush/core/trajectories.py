"""Reference pushes: bang-bang minimum-time profiles, sampled at the tactile frame rate.

A bang-bang (minimum-time, bounded-acceleration) profile covers a distance ``D`` in time ``T`` with
constant acceleration ``4D/T^2`` for ``T/2`` and the opposite deceleration after it:
``s(u) = 2u^2`` for ``u = t/T <= 1/2`` and ``1 - 2(1-u)^2`` after; peak speed ``2D/T``.

The pushes: ``linear`` (along base ``y``), ``circular`` (an arc about the stem's anchor while
the wrist turns about base ``x``) and ``planner`` (a smooth random push for data collection).
Poses and twists are those of :mod:`strawpush.core.spatial`, of the finger frame (site ``tcp``).
The builders take checked values: the push settings are checked where they are declared
(:class:`~strawpush.core.push.PushSettings` and the configs that extend it).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from strawpush.core.constants import TACTILE_FPS
from strawpush.core.errors import ConfigError
from strawpush.core.push import TRAJECTORY_KINDS
from strawpush.core.spatial import euler_to_mat, integrate_pose, mat_to_euler

__all__ = [
    "TRAJECTORY_KINDS",
    "Trajectory",
    "bang_bang",
    "circular_push",
    "linear_push",
    "make_trajectory",
    "planned_poses",
    "planner_push",
]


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


def _times(duration: float, hold: float, fps: float) -> np.ndarray:
    """The sample times of a push: ``duration`` s of motion followed by ``hold`` s at rest."""
    return np.arange(round((duration + hold) * fps)) / fps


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
    start, t = np.asarray(start_pose, dtype=float), _times(duration, hold, fps)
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
    start, t = np.asarray(start_pose, dtype=float), _times(duration, hold, fps)
    pivot = np.asarray(pivot, dtype=float)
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


def _min_jerk(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u = np.clip(u, 0.0, 1.0)
    return 10 * u**3 - 15 * u**4 + 6 * u**5, 30 * u**2 - 60 * u**3 + 30 * u**4


def planner_push(
    start_pose: np.ndarray,
    rng: np.random.Generator,
    distance: float = 0.06,
    duration: float = 2.0,
    direction: int = 1,
    n_waypoints: int = 3,
    z_range: float = 0.006,
    roll_range: float = np.deg2rad(12.0),
    hold: float = 0.25,
    fps: float = TACTILE_FPS,
) -> Trajectory:
    """A planner-like smooth random push: minimum-jerk segments through random waypoints.

    The finger advances monotonically along base ``y`` by ``direction * distance`` in
    ``n_waypoints`` segments of random length and timing (pauses included), while its height
    wanders within ``+-z_range`` [m] and the wrist turns about base ``x`` within ``+-roll_range``
    [rad]. Draws only from ``rng``.
    """
    start, t = np.asarray(start_pose, dtype=float), _times(duration, hold, fps)
    n_wp = int(n_waypoints)

    # segment durations and advances: random shares, each at least half of an equal share, so
    # no segment is so short that its speed would exceed what the robot can do
    def shares() -> np.ndarray:
        w = 0.5 / n_wp + (1 - 0.5) * rng.dirichlet(np.ones(n_wp))
        return np.concatenate([[0.0], np.cumsum(w)])

    knots = shares() * duration
    y_frac = shares()
    knots[-1], y_frac[-1] = duration, 1.0  # exact ends (cumsum rounding)
    z_wp = np.concatenate([[0.0], rng.uniform(-z_range, z_range, n_wp)])
    r_wp = np.concatenate([[0.0], rng.uniform(-roll_range, roll_range, n_wp)])
    pose = np.repeat(start[None, :], len(t), axis=0)
    vel = np.zeros((len(t), 3))  # d/dt of (y, z, roll)
    for a, b in zip(range(n_wp), range(1, n_wp + 1), strict=True):
        t0, t1 = knots[a], knots[b]
        seg = (t >= t0) & (t < t1) if b < n_wp else (t >= t0)
        u = (t[seg] - t0) / (t1 - t0)
        s, ds = _min_jerk(u)
        for j, (wp, scale) in enumerate(((y_frac, direction * distance), (z_wp, 1.0), (r_wp, 1.0))):
            pose[seg, (1, 2, 3)[j]] = start[(1, 2, 3)[j]] + scale * (wp[a] + (wp[b] - wp[a]) * s)
            vel[seg, j] = scale * (wp[b] - wp[a]) * ds / (t1 - t0)
    twist = np.zeros((len(t), 6))
    twist[:, 1] = vel[:, 0]
    twist[:, 2] = vel[:, 1]
    twist[:, 3] = vel[:, 2]  # roll about base x (pitch = yaw = 0 at the start pose)
    return Trajectory("planner", t, pose, twist, fps)


def make_trajectory(
    kind: str,
    start_pose: np.ndarray,
    pivot: np.ndarray | None = None,
    direction: int = 1,
    **kwargs: Any,
) -> Trajectory:
    """Build a reference by name: ``linear``, ``circular`` (about ``pivot``) or ``planner``
    (drawing from ``rng=``, a ``np.random.Generator``)."""
    if kind == "linear":
        return linear_push(start_pose, direction=direction, **kwargs)
    if kind == "circular":
        return circular_push(start_pose, np.asarray(pivot), direction=direction, **kwargs)
    if kind == "planner":
        return planner_push(start_pose, kwargs.pop("rng"), direction=direction, **kwargs)
    raise ConfigError(f"trajectory must be one of {TRAJECTORY_KINDS}, got {kind!r}")


def planned_poses(
    trajectory: Trajectory, k: int, commanded_pose: np.ndarray, horizon: int
) -> np.ndarray:
    """Poses (horizon, 6) the reference alone would command after step ``k``: the commanded
    pose integrated with the reference twists ``k .. k + horizon - 1`` (the last twist repeated
    past the end of the push, which is zero: the push holds still)."""
    dt = 1.0 / trajectory.fps
    n = trajectory.n_steps
    out = np.empty((horizon, 6))
    p = np.asarray(commanded_pose, dtype=float)
    for i in range(horizon):
        j = k + i
        tw = trajectory.twist[j] if j < n else np.zeros(6)
        p = integrate_pose(p, tw, dt)
        out[i] = p
    return out
