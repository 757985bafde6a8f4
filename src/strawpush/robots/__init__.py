"""Robots and tactile sensors behind one interface, for simulation and (later) real hardware.

Hardware SDKs are never imported here; real devices live in their own modules, imported lazily.
"""

from .base import Observation, Robot, TactileFrame, TactileSensor
from .sim import SimRobot, SimTactileSensor

__all__ = ["Observation", "Robot", "SimRobot", "SimTactileSensor", "TactileFrame", "TactileSensor"]
