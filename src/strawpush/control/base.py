"""The controller interface shared by the open-loop, PD and d-FPC controllers.

A controller sees only what the real robot sees: tactile images (and the untouched reference
image), the robot's measured end-effector poses, and the planned reference push. It never sees
the simulator's ground truth. Its output is the **residual wrist rotation rate** ``a_res``
[rad/s] about the contact line (the finger's cone-normal axis ``z`` through the reference
contact point), added to the reference twist of the frame; a positive rate turns the tip toward
the stem and pushes the contact back toward the base.

One control step per tactile frame (60 Hz):

    ctrl.reset(ControlContext(...))        # once per push
    for k in range(n):                     # every frame
        a = ctrl.act(ControlObservation(k, image, ee_pose, commanded_pose))

:func:`residual_twist` turns ``a`` into a base-frame twist at the finger-frame origin, and
:func:`planned_poses` gives the poses the reference will command over the next frames (what the
d-FPC's forward model is conditioned on). Both are pure functions of poses, so the same code
drives :class:`~strawpush.robots.SimRobot` and a real arm.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from strawpush.core import constants as C
from strawpush.core.delays import DelayConfig, delay_from
from strawpush.core.trajectories import Trajectory

__all__ = [
    "ControlContext",
    "ControlObservation",
    "Controller",
]


@dataclass
class ControlContext:
    """What a controller is told before a push.

    ``reference_image``: the untouched membrane (64, 64, 3) uint8. ``trajectory``: the reference
    push (poses and twists per frame, ``trajectory.twist[k]`` is sent at step ``k``).
    ``finger_length_mm``: for normalised figures. ``dt``: control period [s]. ``delay``: the
    loop's delays (:class:`~strawpush.core.delays.DelayConfig`): the image of step ``k`` shows the
    membrane ``delay.sensing_frames`` frames ago and the action decided on it takes effect
    ``delay.compute_frames`` frames later (``delay.total_frames`` in all; jitter and a
    timing-derived compute delay come on top). ``loop``: what runs the loop - ``"sim"`` (the
    simulated loop: ``delay`` is all of its delay), ``"real"`` (the real robot and camera: their
    own delays, not modelled) or ``"replay"``. ``finger``: the simulated finger the images come
    from (``membrane`` / ``dots`` / ``renderer``, :mod:`strawpush.task.finger`), None when not
    known (the real sensor, a replay). The last two are for :mod:`~strawpush.control.conditions`
    (do the weights run under what they were trained under?).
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
