"""The simulated loop's delays in front of the devices: a late sensor and a lagging robot.

:class:`DelayedTactileSensor` puts a ring buffer of past frames in front of a tactile sensor:
each frame ``j`` it captures is sent with a latency of ``sensing_frames`` plus a seeded random
``0..jitter_frames`` frames and arrives in order (a late frame holds back the ones behind it, as
a ROS image topic over TCP does; :class:`~strawpush.core.delays.DelayLine`), so every frame
arrives ``sensing_frames`` to ``sensing_frames + jitter_frames`` frames after its capture. A
read at frame ``k`` returns the newest frame that has arrived by then, or the first frame until
one has. The reference image is the inner sensor's: the untouched membrane.

:class:`Actuation` is the robot's response to a Cartesian velocity command, in the order the
real chain applies it: franky's motion generator (Ruckig) limits the command's rate of change to
the Franka's Cartesian acceleration limits times ``dynamics_factor`` (libfranka
``rate_limiting.h``: 13 m/s^2, 25 rad/s^2), then the arm follows that trajectory through a
first-order lag of time constant ``tau``. Both run at the FCI's 1 kHz: each 60 Hz frame is
``ceil(dt / 1 ms)`` sub-steps of ``h = dt / n``, the generator's output is held over each
sub-step (as the FCI holds a command for its 1 ms cycle) and the lag is discretised exactly for
that held input: ``v += (1 - exp(-h / tau)) (u - v)``. After ``m`` frames of a unit step the lag
has reached ``1 - exp(-m dt / tau)`` exactly. The simulated robot's IK runs once per frame, so
:class:`LaggedRobot` sends it the lag's exact mean velocity over the frame (the integral of
``v``): the pose moves as the continuous lag would. Jerk is not limited: at the Franka's limits
(and any common factor) the acceleration ramps up in ``a_max / j_max = 2 ms``, an eighth of a
frame. :func:`with_delay` puts both in front of the simulated devices.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from strawpush.core.delays import DelayConfig, DelayLine
from strawpush.core.errors import ConfigError
from strawpush.robots.base import Observation, Robot, TactileFrame, TactileSensor
from strawpush.robots.camera import CameraTactileSensor  # no OpenCV until a camera opens
from strawpush.robots.replay import ReplaySensor
from strawpush.robots.sim import SimRobot

__all__ = [
    "FRANKA_CARTESIAN_LIMITS",
    "Actuation",
    "DelayedTactileSensor",
    "LaggedRobot",
    "with_delay",
]

#: the Franka's Cartesian limits (libfranka include/franka/rate_limiting.h, the FCI docs'
#: "Limits for Panda"): velocity [m/s, rad/s], acceleration [m/s^2, rad/s^2], jerk [m/s^3, rad/s^3]
FRANKA_CARTESIAN_LIMITS = {
    "translation": {"velocity": 1.7, "acceleration": 13.0, "jerk": 6500.0},
    "rotation": {"velocity": 2.5, "acceleration": 25.0, "jerk": 12500.0},
}

#: the FCI's control rate [Hz]: the sub-step of the actuation model
FCI_RATE_HZ = 1000.0


class _Wrapper:
    """Connection handling of a delay wrapper: all of it is the wrapped device's."""

    inner: Any

    @property
    def is_connected(self) -> bool:
        return self.inner.is_connected

    def connect(self) -> None:
        self.inner.connect()

    def disconnect(self) -> None:
        self.inner.disconnect()

    def _require_connected(self) -> None:
        self.inner._require_connected()

    def __getattr__(self, name: str) -> Any:  # physics, renderer, control_dt, ... of the inner
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)


class DelayedTactileSensor(_Wrapper, TactileSensor):
    """A tactile sensor whose frames arrive ``sensing_frames`` (+ jitter) frames late.

    One read per frame; a second read at the same capture timestamp returns the same image
    without advancing the buffer. The frame counts are a checked
    :class:`~strawpush.core.delays.DelayConfig`'s.
    """

    def __init__(
        self, inner: TactileSensor, sensing_frames: int, jitter_frames: int = 0, seed: int = 0
    ):
        super().__init__()
        self.inner = inner
        self.sensing_frames = int(sensing_frames)
        self.jitter_frames = int(jitter_frames)
        self._rng = np.random.default_rng(seed) if jitter_frames else None
        self._line: DelayLine[tuple[int, TactileFrame]] | None = None
        self._k = -1
        self._last_ts: float | None = None
        self._shown: TactileFrame | None = None
        #: each captured frame's latency [frames] (its arrival, in order, minus its index)
        self.latencies: list[int] = []
        #: the capture index of the frame shown at each read, in read order
        self.shown_index: list[int] = []

    def read(self) -> TactileFrame:
        frame = self.inner.read()
        if self._shown is not None and frame.timestamp == self._last_ts:
            return self._shown  # the same moment read again
        self._k += 1
        self._last_ts = frame.timestamp
        latency = self.sensing_frames
        if self._rng is not None:
            latency += int(self._rng.integers(0, self.jitter_frames + 1))
        if self._line is None:  # before anything arrives the controller has the first frame
            self._line = DelayLine((0, frame), horizon=self.sensing_frames + self.jitter_frames)
        self.latencies.append(self._line.put(self._k, (self._k, frame), latency) - self._k)
        index, self._shown = self._line.get(self._k)
        self.shown_index.append(index)
        return self._shown

    def reference(self) -> np.ndarray:
        return self.inner.reference()


def _limit_step(u: np.ndarray, target: np.ndarray, dv_lin: float, dv_ang: float) -> np.ndarray:
    """``u`` moved toward ``target`` by at most ``dv_lin`` (linear part, norm) and ``dv_ang``
    (angular part) - the acceleration limit over one sub-step."""
    out = target.copy()
    for sl, dv in ((slice(0, 3), dv_lin), (slice(3, 6), dv_ang)):
        step = target[sl] - u[sl]
        n = float(np.linalg.norm(step))
        if n > dv:
            out[sl] = u[sl] + step * (dv / n)
    return out


class Actuation:
    """The robot's response to a velocity command (see the module docstring).

    The values are a :class:`~strawpush.core.delays.DelayConfig`'s, checked where it is built.

    Args:
        dt: the control period [s] (one frame).
        tau: first-order lag time constant [s], or None for none.
        dynamics_factor: factor on the Franka's Cartesian acceleration limits, or None for no
            limit.
    """

    def __init__(self, dt: float, tau: float | None = None, dynamics_factor: float | None = None):
        self.dt, self.tau, self.dynamics_factor = float(dt), tau, dynamics_factor
        self.substeps = max(1, math.ceil(dt * FCI_RATE_HZ - 1e-9))
        self.h = self.dt / self.substeps
        self.alpha = 1.0 if tau is None else -math.expm1(-self.h / tau)
        f = dynamics_factor
        lim = FRANKA_CARTESIAN_LIMITS
        self.dv_lin = math.inf if f is None else f * lim["translation"]["acceleration"] * self.h
        self.dv_ang = math.inf if f is None else f * lim["rotation"]["acceleration"] * self.h
        self.u = np.zeros(6)  # the motion generator's output
        self.v = np.zeros(6)  # the robot's velocity

    def step(self, command: np.ndarray) -> np.ndarray:
        """Advance one frame under ``command`` (6,); returns the mean velocity over it."""
        cmd = np.asarray(command, dtype=float)
        total = np.zeros(6)
        for _ in range(self.substeps):
            self.u = _limit_step(self.u, cmd, self.dv_lin, self.dv_ang)
            if self.tau is None:
                self.v = self.u.copy()
                total += self.u
                continue
            v0 = self.v
            self.v = v0 + self.alpha * (self.u - v0)
            # exact mean of the lag over the sub-step for the held input u
            total += self.u - (self.u - v0) * (self.tau * self.alpha / self.h)
        return total / self.substeps


class LaggedRobot(_Wrapper, Robot):
    """A simulated robot that answers a velocity command through :class:`Actuation`.

    The twist is checked and clipped once, here; the lag's mean velocity (a convex combination
    of clipped commands, so within the same limits) drives the :class:`SimRobot` unchecked.

    ``send_action`` returns the (clipped) twist *commanded*: the lag is the robot's dynamics, so
    the commanded pose of the loop integrates the commands; :attr:`velocity` is the robot's.
    """

    def __init__(self, inner: SimRobot, actuation: Actuation):
        super().__init__()
        self.inner = inner
        self.actuation = actuation
        self.max_linear_speed = inner.max_linear_speed
        self.max_angular_speed = inner.max_angular_speed

    @property
    def velocity(self) -> np.ndarray:
        return self.actuation.v.copy()

    def get_observation(self) -> Observation:
        return self.inner.get_observation()

    def send_action(self, twist: np.ndarray) -> np.ndarray:
        self._require_connected()
        sent = self.clip_twist(twist)  # checked once; the lag's mean stays within the limits
        self.inner.drive(self.actuation.step(sent))
        return sent


def with_delay(
    robot: Robot, sensor: TactileSensor, delay: DelayConfig, dt: float
) -> tuple[Robot, TactileSensor]:
    """``robot`` and ``sensor`` with ``delay``'s actuation and sensing parts (the compute delay
    is the loop's: :func:`strawpush.control.base.run_push`); unchanged when it is ideal. Only
    the simulated robot can be delayed (the real one, its camera and a replay are refused)."""
    if delay.is_ideal:
        return robot, sensor
    if isinstance(robot, LaggedRobot) or isinstance(sensor, DelayedTactileSensor):
        raise ConfigError(
            "the robot or sensor already carries a delay; pass the undelayed devices",
            param="delay",
        )
    real = isinstance(sensor, (CameraTactileSensor, ReplaySensor))
    if not isinstance(robot, SimRobot) or real:
        bad = sensor if isinstance(robot, SimRobot) else robot
        raise ConfigError(
            f"a simulated delay cannot run on {type(bad).__name__}: the "
            "real robot, its camera and a replayed episode have their own delays; use delay "
            "'ideal' there",
            param="delay",
        )
    if delay.has_actuation:
        robot = LaggedRobot(robot, Actuation(dt, delay.actuation_tau, delay.dynamics_factor))
    if delay.sensing_frames or delay.jitter_frames:
        sensor = DelayedTactileSensor(sensor, delay.sensing_frames, delay.jitter_frames, delay.seed)
    return robot, sensor
