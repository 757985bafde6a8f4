"""Run one push with a controller on any Robot + TactileSensor pair (sim or real).

:func:`run_push` drives the one push loop, :class:`~strawpush.task.loop.PushLoop` (the devices
behind the loop's delays, the residual queue, the commanded pose, the log: its docstring has the
frame layout, ``truth``, ``period_s`` and ``delay``), on a :class:`~strawpush.task.loop.PushSetup`
(a :class:`~strawpush.task.push.PushTask`'s ``setup``, or a rig's episode) with a controller: per
tactile frame ``k`` it asks the controller for the residual rate ``a_k`` on the newest image and
pose, timed (the "computation time per control step"; with ``compute_from_timing`` it sets the
compute delay), and steps the loop with it. The controller reads the delay as ``context.delay``.

The setup's finger (membrane / dots / renderer) and loop kind (``"sim"``, ``"replay"`` or
``"real"``) reach the controller as ``context.finger`` / ``context.loop``: a learned controller
warns when its weights were trained under another loop or finger
(:mod:`strawpush.control.conditions`).
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Callable

import numpy as np

from strawpush.control.base import ControlContext, Controller, ControlObservation
from strawpush.core.delays import DelayConfig
from strawpush.core.errors import ControllerError, StrawpushError
from strawpush.task.loop import PushLog, PushLoop, PushSetup

__all__ = ["PushLog", "run_push"]


def run_push(
    setup: PushSetup,
    controller: Controller,
    *,
    delay: DelayConfig | str | dict | None = None,
    keep_images: bool = False,
    on_step: Callable[[int], None] | None = None,
) -> PushLog:
    """Run ``setup``'s push with ``controller``'s residual rotation under ``delay`` (default
    ``ideal``; images in the log with ``keep_images``; ``on_step(k)`` after each step); returns
    the :class:`PushLog`."""
    loop = PushLoop(setup, delay, keep_images)
    # extra["robot"]: the robot the loop drives (a delay model's lagged robot), read only by
    # the privileged sim oracle, so that its rollout goes through the same actuation
    controller.reset(
        ControlContext(
            reference_image=loop.sensor.reference(),
            trajectory=setup.trajectory,
            finger_length_mm=setup.finger_length_mm,
            dt=loop.dt,
            extra={"robot": loop.robot},
            delay=loop.delay,
            loop=setup.loop,
            finger=None if setup.finger is None else setup.finger.to_dict(),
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
