"""Interfaces shared by simulated and real devices (LeRobot-style: connect, observe, act).

Conventions: end-effector pose = finger frame (the tactile camera lens, on the cone axis)
``[x, y, z, roll, pitch, yaw]`` in the robot base frame [m, rad], extrinsic x-y-z Euler angles;
twists ``[vx, vy, vz, wx, wy, wz]`` in the base frame, referred to the finger-frame origin
[m/s, rad/s]; tactile images 64x64x3 uint8 (BGR, as OpenCV delivers them). A command is six
real finite numbers (:func:`check_vector`: booleans, complex numbers and text are refused, not
converted).
"""

from __future__ import annotations

import abc
import math
from typing import Any, NamedTuple

import numpy as np

from strawpush.core.errors import ConfigError, StrawpushError

__all__ = [
    "DeviceNotConnectedError",
    "Observation",
    "Robot",
    "TactileFrame",
    "TactileSensor",
    "check_vector",
    "clip_speed",
]


# --- command vectors: the check of a twist or an action, and overflow-free speed clipping ------
def _first_problem(value: Any) -> str | None:
    """Why an element of ``value`` (a number or nested lists of them) is not a real number."""
    if isinstance(value, (list, tuple)):
        return next((w for w in map(_first_problem, value) if w is not None), None)
    if isinstance(value, (bool, np.bool_)):
        return "true/false is not a number"
    if isinstance(value, (complex, np.complexfloating)):
        return "complex numbers are not allowed"
    if isinstance(value, (str, bytes)):
        return "text is not a number"
    return None


def check_vector(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float array of ``shape`` whose entries are real finite numbers, else a
    ConfigError naming ``name`` and the reason (booleans, complex numbers and text such as
    ``"0.1"`` are refused rather than converted; a (1, 1) array is not a (1,) one)."""
    why = _first_problem(value)
    a: np.ndarray | None = None
    if why is None:
        try:
            a = np.asarray(value)
        except (TypeError, ValueError) as e:
            why = f"not an array of numbers ({e})"
    if a is not None and why is None:
        kind = a.dtype.kind
        if kind == "b":
            why = "true/false is not a number"
        elif kind == "c":
            why = "complex numbers are not allowed"
        elif kind not in "iuf":
            why = f"not an array of numbers (dtype {a.dtype})"
        elif a.shape != shape:
            why = f"shape {a.shape}, expected shape {shape}"
    if why is not None or a is None:
        raise ConfigError(f"{name} must be real numbers of shape {shape}, got {value!r}: {why}")
    out = a.astype(float)
    if not np.all(np.isfinite(out)):
        raise ConfigError(f"{name} must be finite, got {out.tolist()} (it holds NaN or inf)")
    return out


def clip_speed(twist: np.ndarray, max_linear: float, max_angular: float) -> tuple[np.ndarray, bool]:
    """A copy of ``twist`` (6,) with its linear and angular parts scaled into ``max_linear``
    [m/s] and ``max_angular`` [rad/s], keeping their directions, and whether either was scaled.
    It does not overflow for huge finite entries (1e300): above 1e150 a part's norm is taken of
    it divided by its largest entry, and it is made a unit vector before it is scaled."""
    out, clipped = np.array(twist, dtype=float), False
    for sl, vmax in ((slice(0, 3), max_linear), (slice(3, 6), max_angular)):
        v = out[sl]
        m = float(np.max(np.abs(v)))
        big = m >= 1e150 and math.isfinite(m)
        n = m * float(np.linalg.norm(v / m)) if big else float(np.linalg.norm(v))
        if n > vmax:
            out[sl] = (v / n) * vmax if n > 1e150 else v * (vmax / n)
            clipped = True
    return out, clipped


class DeviceNotConnectedError(StrawpushError, RuntimeError):
    """A device was used before ``connect()`` or after ``disconnect()``."""


class Observation(NamedTuple):
    """What a robot reports: timestamp [s], ee pose (6,), joint positions and velocities (7,)."""

    timestamp: float
    ee_pose: np.ndarray
    joint_pos: np.ndarray
    joint_vel: np.ndarray


class TactileFrame(NamedTuple):
    """A tactile image (H, W, 3) uint8 and its capture timestamp [s]."""

    image: np.ndarray
    timestamp: float


class _Device(abc.ABC):  # noqa: B024 - the abstract methods live in Robot / TactileSensor
    def __init__(self) -> None:
        self._connected = False

    @property
    def is_connected(self) -> bool:
        return self._connected

    def connect(self) -> None:
        self._connect()
        self._connected = True

    def disconnect(self) -> None:
        try:
            if self._connected:
                self._disconnect()
        finally:  # released even when the hook reports a failure
            self._connected = False

    def _require_connected(self) -> None:
        if not self._connected:
            raise DeviceNotConnectedError(
                f"{type(self).__name__} is not connected; call connect() or use it as a "
                "context manager"
            )

    def __enter__(self):
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.disconnect()

    def _connect(self) -> None:  # noqa: B027 - optional hook
        pass

    def _disconnect(self) -> None:  # noqa: B027 - optional hook
        pass


class Robot(_Device):
    """An arm carrying the tactile finger, commanded by Cartesian twists."""

    #: Linear and angular speed limits [m/s], [rad/s] applied by ``send_action``.
    max_linear_speed: float = 0.25
    max_angular_speed: float = 1.0

    @abc.abstractmethod
    def get_observation(self) -> Observation:
        """Current end-effector pose and joint state."""

    @abc.abstractmethod
    def send_action(self, twist: np.ndarray) -> np.ndarray:
        """Command a twist for the next control period; return the twist actually sent
        (clipped to the speed limits)."""

    def clip_twist(self, twist: np.ndarray) -> np.ndarray:
        """Validate a twist (six real finite numbers: no booleans, complex numbers or text)
        and scale its linear and angular parts into the speed limits, keeping their
        directions (also for huge finite values such as 1e300)."""
        t = check_vector("twist", twist, (6,))
        return clip_speed(t, self.max_linear_speed, self.max_angular_speed)[0]


class TactileSensor(_Device):
    """A camera-based tactile sensor."""

    @abc.abstractmethod
    def read(self) -> TactileFrame:
        """The newest tactile image with its timestamp."""

    @abc.abstractmethod
    def reference(self) -> np.ndarray:
        """Image of the untouched membrane."""
