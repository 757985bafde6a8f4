"""The one push loop: a reference push plus a residual wrist rotation on a Robot + TactileSensor.

A :class:`PushSetup` is one push ready to run, whoever set it up (a
:class:`~strawpush.task.push.PushTask`, or a rig of :mod:`strawpush.task.rigs`). A
:class:`PushLoop` owns what every way of running a push shares: the devices behind the simulated
loop's delays (:func:`strawpush.robots.delayed.with_delay`), the queue that makes a residual
decided at step ``k`` take effect ``compute_frames`` later, the commanded pose, and the log. Per
tactile frame ``k``, :meth:`PushLoop.step` sends ``trajectory.twist[k] + residual_twist(a_k)`` (a
rotation about the setup's contact line) and reads the next image and pose.
:func:`strawpush.control.run_push` steps it with a controller (and times the controller);
:class:`~strawpush.task.push.PushTask` (the Gymnasium env, ``perf``, ``view``, ``snapshot``)
with the rates it is given.

The log has the dataset schema's layout: frame 0 is the state before the first command, frame
``k + 1`` the state after command ``k``. ``delay`` (a :class:`~strawpush.core.delays.DelayConfig`,
a profile name or a dict; default ``ideal``: no delay at all) is docs/delays.md's model; the
reference twist is not delayed (it is the pre-planned push).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from strawpush.core import constants as C
from strawpush.core.delays import DelayConfig, DelayLine, delay_from
from strawpush.core.errors import ConfigError
from strawpush.core.spatial import integrate_pose, residual_twist
from strawpush.core.trajectories import Trajectory
from strawpush.robots.base import Observation, Robot, TactileFrame, TactileSensor
from strawpush.robots.delayed import with_delay
from strawpush.task.finger import Finger

__all__ = ["LOOP_KINDS", "PushLog", "PushLoop", "PushSetup"]

#: What runs a loop (``ControlContext.loop``): the simulator, a replayed episode, the real robot.
LOOP_KINDS = ("sim", "replay", "real")


@dataclass
class PushSetup:
    """One push ready to run: the devices (connected), the reference push, the contact line
    through ``pivot_finger`` (finger frame [m]) on the ``facing`` side, the finger's length, the
    ground truth (``truth``, called per frame; None without one), the simulated ``finger`` (None:
    the images are replayed or a real camera's), the ``loop`` kind (:data:`LOOP_KINDS`), the
    wall-clock period (a real robot) and what a recording notes of the episode (``attrs``)."""

    robot: Robot
    sensor: TactileSensor
    trajectory: Trajectory
    pivot_finger: np.ndarray
    facing: int = 1
    finger_length_mm: float = 50.0
    truth: Callable[[], Any] | None = None
    finger: Finger | None = None
    loop: str = "sim"
    period_s: float | None = None
    attrs: dict[str, Any] = field(default_factory=dict)


@dataclass
class PushLog:
    """Per-frame record of a controlled push (``n + 1`` frames; actions per command ``n``)."""

    timestamp: np.ndarray  # (n+1,) [s] from the first frame
    ee_pose: np.ndarray  # (n+1, 6)
    planned_pose: np.ndarray  # (n+1, 6) commanded pose (integral of the twists sent)
    twist: np.ndarray  # (n+1, 6) twist sent to reach frame k (zeros at frame 0)
    rate: np.ndarray  # (n+1,) residual rate [rad/s] applied to reach frame k (0 at frame 0)
    compute_s: np.ndarray  # (n,) controller time per control step [s]
    estimate_mm: np.ndarray  # (n,) the controller's location estimate at step k [mm] or NaN
    tactile: np.ndarray | None = None  # (n+1, 64, 64, 3) uint8 when keep_images
    truth: list[Any] = field(default_factory=list)  # (n+1,) truth() per frame when given
    reference_image: np.ndarray | None = None
    delay: DelayConfig = field(default_factory=lambda: delay_from(None))  # the loop's delays
    # (n,) the residual decided at step k (``rate[k + 1]`` is the one applied: the same without
    # a compute delay) and the frames until it took effect
    decided_rate: np.ndarray | None = None
    compute_delay_frames: np.ndarray | None = None
    # (n+1,) frames between the moment each image shows and the frame it arrives at (the
    # sensing delay and its jitter); None without a delayed sensor
    image_lag: np.ndarray | None = None

    @property
    def n_steps(self) -> int:
        return len(self.compute_s)


class PushLoop:
    """The push of ``setup`` under ``delay`` (images kept in the log with ``keep_images``), the
    residual a rotation about the setup's contact line. Reads the first image and pose on
    construction."""

    def __init__(
        self,
        setup: PushSetup,
        delay: DelayConfig | str | dict | None = None,
        keep_images: bool = False,
    ):
        setup.robot._require_connected()
        setup.sensor._require_connected()
        self.setup = setup
        self.delay = cfg = delay_from(delay)
        self.trajectory = trajectory = setup.trajectory
        self.dt = 1.0 / trajectory.fps if trajectory.fps else 1.0 / C.TACTILE_FPS
        # the real devices stay undelayed; these are what the loop reads and drives
        self.robot, self.sensor = with_delay(setup.robot, setup.sensor, cfg, self.dt)
        self._truth, self._period = setup.truth, setup.period_s
        n = self.n = trajectory.n_steps
        self._queue: DelayLine[float] = DelayLine(0.0)
        self._decided, self._lag = np.zeros(n), np.zeros(n, dtype=np.int64)
        self._ts, self._twist, self._rate = np.zeros(n + 1), np.zeros((n + 1, 6)), np.zeros(n + 1)
        self._ee, self._planned = np.empty((n + 1, 6)), np.empty((n + 1, 6))
        self._compute, self._est = np.zeros(n), np.full(n, np.nan)
        self._images = np.empty((n + 1, 64, 64, 3), np.uint8) if keep_images else None
        self._log_truth: list[Any] = []
        self.k = 0
        self.frame: TactileFrame = self.sensor.read()
        self.obs: Observation = self.robot.get_observation()
        self._t0 = self.obs.timestamp
        self.commanded = self.obs.ee_pose.copy()
        self._record(0, np.zeros(6), 0.0)
        self._next_tick = time.perf_counter()

    @property
    def done(self) -> bool:
        """Whether every command of the reference push has been sent."""
        return self.k >= self.n

    def step(self, rate: float, compute_s: float = 0.0, estimate_mm: float = np.nan) -> np.ndarray:
        """Send command ``k`` with the residual ``rate`` decided now [rad/s] (``compute_s``: the
        time it took to decide, for a timing-derived compute delay and the log; ``estimate_mm``:
        the decider's stem-location estimate, logged) and read frame ``k + 1``; returns the
        twist sent (clipped by the robot)."""
        if self.done:
            raise ConfigError("the reference push is complete; reset the task for a new one")
        k, cfg = self.k, self.delay
        self._decided[k], self._compute[k], self._est[k] = rate, compute_s, estimate_mm
        a = rate
        if not cfg.is_ideal:  # the residual decided now takes effect lag[k] frames later
            self._lag[k] = self._queue.put(k, a, cfg.compute_delay(compute_s, self.dt)) - k
            a = self._queue.get(k)
        pose = self.obs.ee_pose
        su = self.setup
        tw = self.trajectory.twist[k] + residual_twist(a, pose, su.pivot_finger, su.facing)
        sent = self.robot.send_action(tw)
        self.commanded = integrate_pose(self.commanded, sent, self.dt)
        self._pace()
        self.frame, self.obs = self.sensor.read(), self.robot.get_observation()
        self.k = k + 1
        self._record(k + 1, sent, a)
        return sent

    def log(self) -> PushLog:
        """The record of the frames so far (the whole push once :attr:`done`)."""
        k = self.k
        imgs = None if self._images is None else self._images[: k + 1]
        return PushLog(
            timestamp=self._ts[: k + 1],
            ee_pose=self._ee[: k + 1],
            planned_pose=self._planned[: k + 1],
            twist=self._twist[: k + 1],
            rate=self._rate[: k + 1],
            compute_s=self._compute[:k],
            estimate_mm=self._est[:k],
            tactile=imgs,
            truth=self._log_truth,
            reference_image=self.sensor.reference(),
            delay=self.delay,
            decided_rate=self._decided[:k],
            compute_delay_frames=self._lag[:k],
            image_lag=self._image_lag(k + 1),
        )

    def _record(self, j: int, sent: np.ndarray, rate: float) -> None:
        self._ts[j] = self.obs.timestamp - self._t0
        self._ee[j], self._planned[j] = self.obs.ee_pose, self.commanded
        self._twist[j], self._rate[j] = sent, rate
        if self._images is not None:
            self._images[j] = self.frame.image
        if self._truth is not None:
            self._log_truth.append(self._truth())

    def _pace(self) -> None:
        """With a period, sleep until the next tick (real-time pacing)."""
        if self._period is None:
            return
        self._next_tick += self._period
        pause = self._next_tick - time.perf_counter()
        if pause > 0:
            time.sleep(pause)

    def _image_lag(self, frames: int) -> np.ndarray | None:
        """Per read, the frames since the shown image was taken (a delayed sensor's record);
        None for a sensor without one."""
        shown = getattr(self.sensor, "shown_index", None)
        if not shown or len(shown) != frames:
            return None
        return np.arange(frames) - np.asarray(shown)
