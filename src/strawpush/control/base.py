"""The controller interface shared by every controller.

A controller sees only what the real robot sees: tactile images (and the untouched reference
image), the robot's measured end-effector poses and the planned reference push, never the
simulator's ground truth. Its output is the **residual wrist rotation rate** ``a_res`` [rad/s]
about the contact line (the finger's cone-normal axis ``z`` through the reference contact
point), added to the reference twist of the frame
(:func:`~strawpush.core.spatial.residual_twist`); a positive rate turns the tip toward the stem
and pushes the contact back toward the base. One control step per tactile frame (60 Hz)::

    ctrl.reset(ControlContext(...))        # once per push
    for k in range(n):                     # every frame
        a = ctrl.act(ControlObservation(k, image, ee_pose, commanded_pose))

:func:`run_push` runs a push that way; :class:`OpenLoop` is the controller that never corrects.
"""

from __future__ import annotations

import abc
import math
import numbers
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from strawpush.core import constants as C
from strawpush.core.delays import DelayConfig, delay_from
from strawpush.core.errors import ControllerError, StrawpushError
from strawpush.core.trajectories import Trajectory
from strawpush.task.loop import PushLog, PushLoop, PushSetup

__all__ = ["ControlContext", "ControlObservation", "Controller", "OpenLoop", "PushLog", "run_push"]


@dataclass
class ControlContext:
    """What a controller is told before a push.

    ``reference_image``: the untouched membrane (64, 64, 3) uint8. ``trajectory``: the reference
    push (``trajectory.twist[k]`` is sent at step ``k``). ``finger_length_mm``: for normalised
    figures. ``dt``: control period [s]. ``extra``: what a privileged controller may read
    (``"robot"``: the robot the loop drives). ``delay``: the loop's delays
    (:class:`~strawpush.core.delays.DelayConfig`): the image of step ``k`` shows the membrane
    ``delay.sensing_frames`` frames ago and the action decided on it takes effect
    ``delay.compute_frames`` frames later. ``loop``: ``"sim"`` (``delay`` is all of its delay),
    ``"real"`` (the real robot and camera: their own delays, not modelled) or ``"replay"``.
    ``finger``: the simulated finger the images come from (``membrane`` / ``dots`` /
    ``renderer``), None when not known; with ``loop``, for :mod:`~strawpush.control.conditions`.
    """

    reference_image: np.ndarray
    trajectory: Trajectory
    finger_length_mm: float = 50.0
    dt: float = 1.0 / C.TACTILE_FPS
    extra: dict = field(default_factory=dict)
    delay: DelayConfig = field(default_factory=lambda: delay_from(None))
    loop: str = "sim"
    finger: dict | None = None


class ControlObservation(NamedTuple):
    """One control step's input: step index ``k``, the newest tactile image (64, 64, 3) uint8,
    the measured end-effector pose (6,) and the pose commanded so far (6,: the integral of the
    twists sent, the pose the robot is heading to)."""

    k: int
    image: np.ndarray
    ee_pose: np.ndarray
    commanded_pose: np.ndarray


class Controller(abc.ABC):
    """Maps tactile images and poses to a residual wrist rotation rate [rad/s]."""

    #: short name used in tables and on the command line
    name: str = "controller"
    #: the registry name it was made by (``make_controller``: "pd", "my_lab.ctrl:Mine"), for
    #: messages; None for one built by hand
    spec: str | None = None

    def reset(self, context: ControlContext) -> None:
        """Start a new push."""
        self.context = context

    @abc.abstractmethod
    def act(self, obs: ControlObservation) -> float:
        """Residual rotation rate about the contact line for this step [rad/s]."""

    def estimate_mm(self) -> float:
        """The controller's latest estimate of the stem location [mm] (NaN when it has none):
        what the paper could measure on the real robot; used for the CLM-based metrics."""
        return float("nan")


class OpenLoop(Controller):
    """The paper's baseline: follow the minimum-time reference, never correct."""

    name = "open_loop"

    def act(self, obs: ControlObservation) -> float:
        return 0.0


def run_push(
    setup: PushSetup,
    controller: Controller,
    *,
    delay: DelayConfig | str | dict | None = None,
    keep_images: bool = False,
    on_step: Callable[[int], None] | None = None,
) -> PushLog:
    """Run ``setup``'s push with ``controller``'s residual rotation under ``delay`` (default
    ``ideal``); returns the :class:`PushLog`.

    ``setup`` is a :class:`~strawpush.task.loop.PushSetup` (a ``PushTask``'s ``setup``, or a
    rig's episode: sim or real devices). The push steps the one push loop,
    :class:`~strawpush.task.loop.PushLoop` (the delays, the residual queue, the commanded pose,
    the log): per tactile frame ``k`` with the controller's rate on the newest image and pose,
    timed (the "computation time per control step"; with ``compute_from_timing`` it sets the
    compute delay). The controller is told the delay, the setup's finger and loop kind in its
    :class:`ControlContext`. ``keep_images``: images in the log; ``on_step(k)`` after each step.
    """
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
