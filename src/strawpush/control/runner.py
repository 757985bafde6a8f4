"""Run one push with a controller on any Robot + TactileSensor pair (sim or real).

The loop, per tactile frame ``k``: read the newest tactile image and the robot's pose, ask the
controller for the residual rate ``a_k`` (timed: that is the "computation time per control
step"), send ``trajectory.twist[k] + residual_twist(a_k)`` and integrate the commanded pose.
The log has the dataset schema's layout: frame 0 is the state before the first command, frame
``k + 1`` the state after command ``k`` (``n + 1`` frames for ``n`` commands).

``truth``, when given (the simulator), is called after every frame for ground-truth labels and
metrics; the controller never sees it. ``period_s`` paces the loop in wall-clock time (a real
robot); ``None`` runs as fast as the simulator allows.

``delay`` (a :class:`~strawpush.core.delays.DelayConfig`, a profile name or a dict; default
``ideal``: the loop above, bit for bit) adds the simulated loop's delays (docs/delays.md): the
sensor and robot are wrapped (:func:`strawpush.robots.delayed.with_delay`: sensing latency and
jitter, the robot's actuation lag), and the residual decided at step ``k`` is queued to take
effect at step ``k + d`` (``d``: ``compute_frames``, or ``ceil(compute time / dt)`` with
``compute_from_timing``); until the first one arrives the residual is 0. The reference twist is
not delayed: it is the pre-planned push. The controller reads the delay as ``context.delay``.

``finger`` (membrane / dots / renderer; :func:`run_task` gives the task's) and the kind of loop
(``"real"`` on the Franka or the camera, ``"replay"`` on a replayed episode, else ``"sim"``)
reach the controller as ``context.finger`` / ``context.loop``: a learned controller warns when
its weights were trained under another loop or finger (:mod:`strawpush.control.conditions`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from strawpush.control.base import ControlContext, Controller, ControlObservation
from strawpush.control.conditions import finger_of
from strawpush.core import constants as C
from strawpush.core.delays import DelayConfig, DelayLine, delay_from
from strawpush.core.spatial import integrate_pose, residual_twist
from strawpush.core.trajectories import Trajectory
from strawpush.robots.base import Robot, TactileSensor
from strawpush.robots.camera import CameraTactileSensor  # no OpenCV until a camera opens
from strawpush.robots.delayed import with_delay
from strawpush.robots.franka import FrankaRobot  # franky loads on connect
from strawpush.robots.replay import ReplayRobot, ReplaySensor
from strawpush.task.push import PushTask

__all__ = ["PushLog", "run_push", "run_task"]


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
    # (n,) the residual the controller decided at step k (``rate[k + 1]`` is the one applied:
    # the same without a compute delay) and the frames until it took effect
    decided_rate: np.ndarray | None = None
    compute_delay_frames: np.ndarray | None = None
    # (n+1,) frames between the moment each image shows and the frame it arrives at (the
    # sensing delay and its jitter); None without a delayed sensor
    image_lag: np.ndarray | None = None

    @property
    def n_steps(self) -> int:
        return len(self.compute_s)


def _queue(queue: DelayLine[float], cfg: DelayConfig, k: int, a: float, c: float, dt: float) -> int:
    """Queue the residual ``a`` decided at step ``k``; its delay [frames], in order."""
    return queue.put(k, a, cfg.compute_delay(c, dt)) - k


def _image_lag(sensor: TactileSensor, frames: int) -> np.ndarray | None:
    """Per read, the frames since the shown image was taken (a delayed sensor's record);
    None for a sensor without one."""
    shown = getattr(sensor, "shown_index", None)
    if not shown or len(shown) != frames:
        return None
    return np.arange(frames) - np.asarray(shown)


def _pace(next_tick: float, period_s: float | None) -> float:
    """With a ``period_s``, sleep until the next tick and return it (real-time pacing)."""
    if period_s is None:
        return next_tick
    next_tick += period_s
    pause = next_tick - time.perf_counter()
    if pause > 0:
        time.sleep(pause)
    return next_tick


def _loop_of(robot: Robot, sensor: TactileSensor) -> str:
    """What runs the loop (``ControlContext.loop``): "real", "replay" or "sim"."""
    if isinstance(robot, ReplayRobot) or isinstance(sensor, ReplaySensor):
        return "replay"
    if isinstance(robot, FrankaRobot) or isinstance(sensor, CameraTactileSensor):
        return "real"
    return "sim"


def run_push(
    robot: Robot,
    sensor: TactileSensor,
    trajectory: Trajectory,
    controller: Controller,
    pivot_finger: np.ndarray,
    facing: int = 1,
    finger_length_mm: float = 50.0,
    truth: Callable[[], Any] | None = None,
    keep_images: bool = False,
    period_s: float | None = None,
    on_step: Callable[[int], None] | None = None,
    delay: DelayConfig | str | dict | None = None,
    finger: dict | None = None,
) -> PushLog:
    """Run ``trajectory`` with ``controller``'s residual rotation; returns the :class:`PushLog`."""
    robot._require_connected()
    sensor._require_connected()
    cfg = delay_from(delay)
    n = trajectory.n_steps
    dt = 1.0 / trajectory.fps if trajectory.fps else 1.0 / C.TACTILE_FPS
    robot, sensor = with_delay(robot, sensor, cfg, dt)  # the real devices stay undelayed
    # extra["robot"]: the robot the loop drives (a delay model's lagged robot), read only by
    # the privileged sim oracle, so that its rollout goes through the same actuation
    ctx = ControlContext(
        sensor.reference(), trajectory, finger_length_mm, dt, {"robot": robot}, cfg,
        _loop_of(robot, sensor), finger,
    )  # fmt: skip
    controller.reset(ctx)
    queue: DelayLine[float] = DelayLine(0.0)
    decided, lag = np.zeros(n), np.zeros(n, dtype=np.int64)
    ts = np.zeros(n + 1)
    ee = np.empty((n + 1, 6))
    planned = np.empty((n + 1, 6))
    twist = np.zeros((n + 1, 6))
    rate = np.zeros(n + 1)
    compute = np.empty(n)
    est = np.full(n, np.nan)
    images = np.empty((n + 1, 64, 64, 3), np.uint8) if keep_images else None
    log_truth: list[Any] = []

    frame = sensor.read()
    obs = robot.get_observation()
    t0 = obs.timestamp
    commanded = obs.ee_pose.copy()
    ee[0], planned[0] = obs.ee_pose, commanded
    if images is not None:
        images[0] = frame.image
    if truth is not None:
        log_truth.append(truth())
    next_tick = time.perf_counter()
    for k in range(n):
        c0 = time.perf_counter()
        a = float(controller.act(ControlObservation(k, frame.image, obs.ee_pose, commanded)))
        compute[k] = time.perf_counter() - c0
        est[k] = controller.estimate_mm()
        decided[k] = a
        if not cfg.is_ideal:  # the residual decided now takes effect lag[k] frames later
            lag[k] = _queue(queue, cfg, k, a, compute[k], dt)
            a = queue.get(k)
        tw = trajectory.twist[k] + residual_twist(a, obs.ee_pose, pivot_finger, facing)
        sent = robot.send_action(tw)
        commanded = integrate_pose(commanded, sent, dt)
        next_tick = _pace(next_tick, period_s)
        frame = sensor.read()
        obs = robot.get_observation()
        ts[k + 1] = obs.timestamp - t0
        ee[k + 1], planned[k + 1], twist[k + 1], rate[k + 1] = obs.ee_pose, commanded, sent, a
        if images is not None:
            images[k + 1] = frame.image
        if truth is not None:
            log_truth.append(truth())
        if on_step is not None:
            on_step(k)
    ref = sensor.reference()
    return PushLog(
        ts, ee, planned, twist, rate, compute, est, images, log_truth, ref, cfg, decided, lag,
        _image_lag(sensor, n + 1),
    )  # fmt: skip


def run_task(
    task: PushTask,
    controller: Controller,
    truth: Callable[[], Any] | None = None,
    **kwargs: Any,
) -> PushLog:
    """:func:`run_push` on a simulated :class:`~strawpush.task.push.PushTask`: its robot,
    sensor, reference push, contact line, facing, finger length and finger (membrane, dots,
    renderer); ``truth`` defaults to the task's ground-truth contact state. Other keyword
    arguments go to :func:`run_push`."""
    return run_push(
        task.robot,
        task.sensor,
        task.trajectory,
        controller,
        task.pivot_finger,
        facing=task.scene_config.facing,
        finger_length_mm=task.finger_length_mm,
        truth=task.physics.contact_state if truth is None else truth,
        **{"finger": finger_of(task.options), **kwargs},
    )
