"""The settings of a reference push, declared once: kind, direction, size, duration, hold.

:class:`PushSettings` holds them, their defaults and their ranges; the simulated push task
(:class:`strawpush.task.push.TaskOptions`), the real robot's ``[push]`` and the simulated
recording's ``[sim]`` (:mod:`strawpush.robots.config`) extend it; the trajectory builders of
:mod:`strawpush.core.trajectories` take the values checked here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from strawpush.core.config import Config, setting
from strawpush.core.errors import ConfigError

__all__ = ["TRAJECTORY_KINDS", "PushSettings"]

#: The reference pushes there are (linear, circular: the paper's; planner: data collection).
TRAJECTORY_KINDS: tuple[str, ...] = ("linear", "circular", "planner")


@dataclass(frozen=True)
class PushSettings(Config):
    """A reference push: ``trajectory`` (linear | circular | planner), ``direction`` (+1 pushes
    along base +y; -1 along -y with the finger turned to face -y), ``distance`` [m] (linear,
    planner), ``angle`` [rad] (circular: the arc about the stem anchor), ``duration`` [s] of
    the motion and ``hold`` [s] at rest after it.

    Subclasses add their own keys and set ``SECTION`` (the key prefix of their messages);
    a subclass overriding ``_check`` calls ``super()._check()``.
    """

    SECTION: ClassVar[str] = "push"

    trajectory: str = setting("linear", choices=TRAJECTORY_KINDS, doc="the reference push")
    #: +1 or -1, checked in ``_check`` (so the message can say "+1 or -1")
    direction: int = setting(
        1, doc="+1 pushes along base +y, -1 along -y with the finger turned to face -y"
    )
    distance: float = setting(0.06, lo=0.0, hi=0.2, unit="m", doc="push length (linear, planner)")
    angle: float = setting(
        math.pi / 4, lo=0.0, hi=math.pi / 2, unit="rad", doc="arc about the stem anchor (circular)"
    )
    duration: float = setting(2.0, lo=0.2, hi=20.0, unit="s", doc="duration of the motion")
    hold: float = setting(0.25, lo=0.0, hi=5.0, unit="s", doc="time at rest after the motion")

    def _check(self) -> None:
        if self.direction not in (1, -1):
            raise ConfigError(
                f"{self.SECTION}.direction must be +1 or -1, got {self.direction!r}",
                param="direction",
            )
