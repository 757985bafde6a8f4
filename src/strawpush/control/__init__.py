"""Controllers: open loop, PD tactile servoing and d-FPC, behind one interface."""

from strawpush.control.base import ControlContext, Controller, ControlObservation
from strawpush.control.runner import PushLog, run_push

__all__ = [
    "ControlContext",
    "ControlObservation",
    "Controller",
    "PushLog",
    "run_push",
]
