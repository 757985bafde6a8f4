"""Controllers: open loop, PD tactile servoing and d-FPC, behind one interface."""

from strawpush.control.base import ControlContext, Controller, ControlObservation, PushLog, run_push

__all__ = [
    "ControlContext",
    "ControlObservation",
    "Controller",
    "PushLog",
    "run_push",
]
