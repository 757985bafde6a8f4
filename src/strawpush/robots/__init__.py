"""Robots and tactile sensors behind one interface, for simulation, real hardware and replay.

``base`` (the interfaces) and ``config`` (typed device configs) are light. The implementations
are imported on first use, so importing this package pulls in neither MuJoCo and OpenCV (sim,
camera) nor a hardware SDK (franky is imported in ``FrankaRobot.connect``)::

    sim.py     SimRobot, SimTactileSensor        the MuJoCo testbed
    franka.py  FrankaRobot                       the real arm (franky-control)
    safety.py  SafetyFilter, SafetyStopError     the limits every Franka command passes
    camera.py  CameraTactileSensor               the real tactile camera (OpenCV)
    replay.py  ReplayRobot, ReplaySensor         recorded episodes played back in lockstep
    dryrun.py  DryRun, simulated_franky          a simulated franky and camera (record --dry-run)

Reading recorded episodes from files is the data layer's (:mod:`strawpush.data.replay`:
``read_episode``, ``open_replay``); nothing here imports :mod:`strawpush.data`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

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

if TYPE_CHECKING:
    from strawpush.robots.camera import CameraTactileSensor, SensorError, SensorStalledError
    from strawpush.robots.franka import FrankaRobot
    from strawpush.robots.replay import ReplayEpisode, ReplayRobot, ReplaySensor
    from strawpush.robots.safety import RobotError, SafetyStopError
    from strawpush.robots.sim import SimRobot, SimTactileSensor

_LAZY = {
    "SimRobot": "sim",
    "SimTactileSensor": "sim",
    "FrankaRobot": "franka",
    "RobotError": "safety",
    "SafetyStopError": "safety",
    "CameraTactileSensor": "camera",
    "SensorError": "camera",
    "SensorStalledError": "camera",
    "ReplayEpisode": "replay",
    "ReplayRobot": "replay",
    "ReplaySensor": "replay",
}


def __getattr__(name: str) -> Any:
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{mod}", __name__), name)


__all__ = [
    "CalibrationConfig",
    "CameraConfig",
    "CameraTactileSensor",
    "FrankaConfig",
    "FrankaRobot",
    "Limits",
    "Observation",
    "PushConfig",
    "ReplayConfig",
    "ReplayEpisode",
    "ReplayRobot",
    "ReplaySensor",
    "Robot",
    "RobotError",
    "SafetyStopError",
    "SensorError",
    "SensorStalledError",
    "SimRobot",
    "SimRobotConfig",
    "SimSensorConfig",
    "SimTactileSensor",
    "TactileFrame",
    "TactileSensor",
    "Workspace",
]
