"""One error hierarchy for strawpush, so callers can catch everything with ``StrawpushError``
(and the one warning class of its own, :class:`TrainingConditionWarning`)."""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "ControllerError",
    "DatasetError",
    "ExecutionError",
    "PhysicsError",
    "SceneError",
    "SensorError",
    "StrawpushError",
    "TrainingConditionWarning",
]


class StrawpushError(Exception):
    """Base class of every error strawpush raises on purpose."""


class ConfigError(StrawpushError, ValueError):
    """A parameter was out of range or of the wrong kind; the message says what is allowed.

    ``param`` names the library parameter at fault (``"workers"``, ``"episodes"``), so a front
    end can map it to its own spelling (the CLI prints the flag, ``--workers``); messages name
    parameters, never CLI flags.
    """

    def __init__(self, message: str, *, param: str | None = None):
        super().__init__(message)
        self.param = param


class ControllerError(StrawpushError, RuntimeError):
    """A controller raised, or its ``act`` returned something other than a real finite number
    (bool, text, None, NaN, inf); the message names the controller and the step."""


class SensorError(StrawpushError, RuntimeError):
    """The tactile camera could not be opened or read, or delivered a frame it must not."""


class SceneError(StrawpushError):
    """A scene (XML or MjSpec variant) could not be built or compiled."""


class PhysicsError(StrawpushError, RuntimeError):
    """The simulation became unstable (NaN, huge velocities, MuJoCo warnings)."""


class DatasetError(StrawpushError):
    """A dataset folder or file is missing, foreign, corrupted or cannot be written."""


class ExecutionError(StrawpushError):
    """Tasks could not be run: backend not installed, cluster unreachable, workers kept dying."""


class TrainingConditionWarning(UserWarning):
    """Learned weights run under conditions other than those they were trained under: a TFM
    trained on data recorded under another loop delay than the one it runs in, a model trained
    on images of another finger (``trained_on`` in the weights' config,
    :mod:`strawpush.models.trained_on`; :mod:`strawpush.control.conditions` warns)."""
