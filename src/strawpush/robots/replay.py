"""Recorded episodes played back through the Robot / TactileSensor interfaces, in lockstep.

A :class:`ReplayEpisode` holds one episode of a push dataset (simulated or real) as plain arrays,
with a frame cursor shared by a :class:`ReplayRobot` and a :class:`ReplaySensor`: frame ``k`` is
what the sensor reads and the robot observes, and every ``send_action`` advances it by one frame
(the schema's row ``k + 1`` is the state after command ``k``). The robot records the commands
instead of obeying them, so a controller and the CLM/TFM run offline on real or synthetic logs
and their commands compare with the logged ones. The reference image is frame 0; observations
carry NaN joints (the schema has none). Reading an episode file or a dataset folder is the data
layer's (:mod:`strawpush.data.replay`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from strawpush.core.errors import ConfigError, StrawpushError
from strawpush.core.trajectories import Trajectory
from strawpush.robots.base import Observation, Robot, TactileFrame, TactileSensor

__all__ = [
    "REPLAY_KEYS",
    "LoggedLabels",
    "ReplayEndError",
    "ReplayEpisode",
    "ReplayRobot",
    "ReplaySensor",
]

#: The per-frame arrays a replay plays back (keys of the push dataset schema).
REPLAY_KEYS: tuple[str, ...] = (
    "timestamp",
    "ee_pose",
    "tactile",
    "twist",
    "planned_pose",
    "stem_location_mm",
    "zone",
    "contact_force",
    "in_contact",
    "neighbour_force",
    "neighbour_location_mm",
)


class ReplayEndError(StrawpushError, RuntimeError):
    """A replayed robot was commanded past the last frame of its episode."""


class LoggedLabels(NamedTuple):
    """The logged ground truth of one frame (field names as ``sim.ContactState``)."""

    location_mm: float
    zone: int
    force: float
    in_contact: bool
    other_force: float
    other_location_mm: float


class ReplayEpisode:
    """One recorded push episode in memory, with the frame cursor shared by robot and sensor.

    Args:
        arrays: the episode's per-frame arrays (:data:`REPLAY_KEYS`, one row per frame).
        meta: its metadata (``fps``, ``source``, ``ground_truth``, ... as the recorder wrote).
        path: where it was read from (for messages and provenance), if anywhere.
    """

    def __init__(
        self,
        arrays: Mapping[str, np.ndarray],
        meta: Mapping[str, Any] | None = None,
        path: Path | str | None = None,
    ):
        self.path = Path(path) if path is not None else None
        where = str(self.path) if self.path is not None else "the episode"
        missing = [k for k in REPLAY_KEYS if k not in arrays]
        if missing:
            raise ConfigError(f"replay: {where} lacks the array(s) {missing}")
        self.arrays = {k: np.asarray(v) for k, v in arrays.items()}
        self.meta: dict[str, Any] = dict(meta or {})
        n = len(self.arrays["timestamp"])
        if n < 2:
            raise ConfigError(f"replay: {where} has {n} frame(s); a replay needs at least 2")
        short = [k for k in REPLAY_KEYS if len(self.arrays[k]) != n]
        if short:
            raise ConfigError(f"replay: {where}: {short} do not have one row per frame ({n})")
        self.n_frames = n
        fps = self.meta.get("fps")
        if not (isinstance(fps, (int, float)) and fps > 0):
            dt = float(np.median(np.diff(self.arrays["timestamp"])))
            fps = 1.0 / dt if dt > 0 else 60.0
        self.fps = float(fps)
        self.k = 0

    @property
    def source(self) -> str:
        """``sim`` or ``real`` as the recorder wrote it (``sim`` for generated episodes)."""
        return str(self.meta.get("source", "sim"))

    @property
    def has_ground_truth(self) -> bool:
        """False for real recordings, whose label keys are placeholders."""
        return bool(self.meta.get("ground_truth", self.source != "real"))

    @property
    def logged_commands(self) -> np.ndarray:
        """The twists the recording sent, (n_frames - 1, 6): command ``k`` led to frame k+1."""
        return self.arrays["twist"][1:].copy()

    def trajectory(self) -> Trajectory:
        """The logged commands as a reference push (kind ``replay``)."""
        n = self.n_frames - 1
        t = np.arange(n) / self.fps
        return Trajectory(
            "replay", t, self.arrays["planned_pose"][:n].copy(), self.logged_commands, self.fps
        )

    def labels(self) -> LoggedLabels:
        """Logged ground truth of the current frame."""
        a, k = self.arrays, self.k
        return LoggedLabels(
            float(a["stem_location_mm"][k]),
            int(a["zone"][k]),
            float(a["contact_force"][k]),
            bool(a["in_contact"][k]),
            float(a["neighbour_force"][k]),
            float(a["neighbour_location_mm"][k]),
        )


class ReplayRobot(Robot):
    """Observes the logged poses; each command advances the episode by one frame.

    ``commands``: every twist sent (after the speed clip), in order.
    """

    def __init__(self, episode: ReplayEpisode):
        super().__init__()
        self.episode = episode
        self.commands: list[np.ndarray] = []

    def _connect(self) -> None:
        self.episode.k = 0  # rewound
        self.commands = []

    def get_observation(self) -> Observation:
        self._require_connected()
        ep = self.episode
        nan = np.full(7, np.nan)
        return Observation(
            float(ep.arrays["timestamp"][ep.k]), ep.arrays["ee_pose"][ep.k].copy(), nan, nan.copy()
        )

    def send_action(self, twist: np.ndarray) -> np.ndarray:
        self._require_connected()
        sent = self.clip_twist(twist)
        ep = self.episode
        if ep.k >= ep.n_frames - 1:
            raise ReplayEndError(
                f"replay of {ep.path or 'the episode'} ended: it has {ep.n_frames} frames, so "
                f"at most {ep.n_frames - 1} commands"
            )
        self.commands.append(sent)
        ep.k += 1
        return sent


class ReplaySensor(TactileSensor):
    """Reads the logged tactile image of the episode's current frame."""

    def __init__(self, episode: ReplayEpisode):
        super().__init__()
        self.episode = episode

    def read(self) -> TactileFrame:
        self._require_connected()
        ep = self.episode
        return TactileFrame(ep.arrays["tactile"][ep.k].copy(), float(ep.arrays["timestamp"][ep.k]))

    def reference(self) -> np.ndarray:
        return self.episode.arrays["tactile"][0].copy()
