"""Controllers: open loop, PD tactile servoing and d-FPC, behind one interface."""

from .base import ControlContext, Controller, ControlObservation, planned_poses, residual_twist
from .runner import PushLog, run_push

__all__ = [
    "ControlContext",
    "ControlObservation",
    "Controller",
    "PushLog",
    "planned_poses",
    "residual_twist",
    "run_push",
]
