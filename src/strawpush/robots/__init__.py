"""Robots and tactile sensors behind one interface, for simulation, real hardware and replay.

``base`` (the interfaces) and ``config`` (typed device configs) are light. The implementations
are imported on first use (:data:`_LAZY`: module -> names), so importing this package pulls in
neither MuJoCo and OpenCV (sim, camera) nor a hardware SDK (franky is imported in
``FrankaRobot.connect``); ``dryrun`` (a simulated franky and camera) and ``delayed`` (the
simulated loop's delays) are imported by name. Reading recorded episodes from files is the data
layer's (:mod:`strawpush.data.replay`); nothing here imports :mod:`strawpush.data`.
"""

from __future__ import annotations

import importlib
from typing import Any

from strawpush.robots.base import Observation, Robot, TactileFrame, TactileSensor
from strawpush.robots.config import (
    CalibrationConfig,
    CameraConfig,
    FrankaConfig,
    Limits,
    PushConfig,
    ReplayConfig,
    SimRobotConfig,
    SimSensorConfig,
    Workspace,
)

_LAZY = {
    "sim": ("SimRobot", "SimTactileSensor"),  # the MuJoCo testbed
    "franka": ("FrankaRobot",),  # the real arm (franky-control)
    "safety": ("RobotError", "SafetyStopError"),  # the limits every Franka command passes
    "camera": ("CameraTactileSensor", "SensorError", "SensorStalledError"),  # OpenCV
    "replay": ("ReplayEpisode", "ReplayRobot", "ReplaySensor"),  # episodes played back
}
_MODULE_OF = {name: mod for mod, names in _LAZY.items() for name in names}


def __getattr__(name: str) -> Any:
    mod = _MODULE_OF.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{mod}", __name__), name)


__all__ = [
    "CalibrationConfig",
    "CameraConfig",
    "FrankaConfig",
    "Limits",
    "Observation",
    "PushConfig",
    "ReplayConfig",
    "Robot",
    "SimRobotConfig",
    "SimSensorConfig",
    "TactileFrame",
    "TactileSensor",
    "Workspace",
    *_MODULE_OF,
]
