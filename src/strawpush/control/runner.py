"""Run one push with a controller on any Robot + TactileSensor pair (sim or real).

:func:`run_push` drives the one push loop, :class:`~strawpush.task.loop.PushLoop` (the devices
behind the loop's delays, the residual queue, the commanded pose, the log: its docstring has the
frame layout, ``truth``, ``period_s`` and ``delay``), with a controller: per tactile frame ``k``
it asks the controller for the residual rate ``a_k`` on the newest image and pose, timed (the
"computation time per control step"; with ``compute_from_timing`` it sets the compute delay),
and steps the loop with it. The controller reads the delay as ``context.delay``.

``finger`` (membrane / dots / renderer; :func:`run_task` gives the task's) and the kind of loop
(``"real"`` on the Franka or the camera, ``"replay"`` on a replayed episode, else ``"sim"``)
reach the controller as ``context.finger`` / ``context.loop``: a learned controller warns when
its weights were trained under another loop or finger (:mod:`strawpush.control.conditions`).
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from strawpush.control.base import ControlContext, Controller, ControlObservation
from strawpush.control.conditions import finger_of
from strawpush.core.delays import DelayConfig
from strawpush.core.errors import ControllerError, StrawpushError
from strawpush.core.trajectories import Trajectory
from strawpush.robots.base import Robot, TactileSensor
from strawpush.robots.camera import CameraTactileSensor  # no OpenCV until a camera opens
from strawpush.robots.franka import FrankaRobot  # franky loads on connect
from strawpush.robots.replay import ReplayRobot, ReplaySensor
from strawpush.task.loop import PushLog, PushLoop
from strawpush.task.push import PushTask

__all__ = ["PushLog", "run_push", "run_task"]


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
    loop = PushLoop(
        robot, sensor, trajectory, pivot_finger, facing, delay, truth, keep_images, period_s
    )
    # extra["robot"]: the robot the loop drives (a delay model's lagged robot), read only by
    # the privileged sim oracle, so that its rollout goes through the same actuation
    controller.reset(
        ControlContext(
            reference_image=loop.sensor.reference(),
            trajectory=trajectory,
            finger_length_mm=finger_length_mm,
            dt=loop.dt,
            extra={"robot": loop.robot},
            delay=loop.delay,
            loop=_loop_of(robot, sensor),
            finger=finger,
        )
    )
    while not loop.done:
        k = loop.k
        obs = ControlObservation(k, loop.frame.image, loop.obs.ee_pose, loop.commanded)
        c0 = time.perf_counter()
        a = _act(controller, obs)
        loop.step(a, time.perf_counter() - c0, controller.estimate_mm())
        if on_step is not None:
            on_step(k)
    return loop.log()


def _act(controller: Controller, obs: ControlObservation) -> float:
    """``controller.act(obs)``, where a controller's output enters every loop: a real finite
    number [rad/s] or a ControllerError naming the controller and the step (text such as
    ``"0.1"`` is not converted; bool, None, NaN and inf are faults; an exception it raises is
    reported, strawpush's own errors pass as they are)."""
    who = f"controller {controller.spec or type(controller).__name__!r} at step {obs.k}"
    try:
        a = controller.act(obs)
    except StrawpushError:
        raise
    except Exception as e:
        raise ControllerError(f"{who} raised {type(e).__name__}: {e}") from e
    if not isinstance(a, numbers.Real) or isinstance(a, (bool, np.bool_)) or not math.isfinite(a):
        raise ControllerError(
            f"{who} returned {a!r} ({type(a).__name__}); a controller must return a real finite "
            "number [rad/s] (not bool, text, None, NaN or inf)"
        )
    return float(a)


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
