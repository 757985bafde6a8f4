"""The device configs, one :class:`~strawpush.core.config.Config` per device: checked on
construction, every error naming the key (``franka.limits.max_linear_speed``). The keys of a
reference push are :class:`~strawpush.core.push.PushSettings`', which ``[push]`` and ``[sim]``
extend.

A device config file (JSON or TOML) has one section per device kind, plus ``push`` for the
reference push of a real robot; ``strawpush record --robot franka --sensor camera`` reads the
``franka``, ``camera`` and ``push`` sections and ignores the others::

    [franka]
    host = "172.16.0.2"
    [franka.limits]
    max_linear_speed = 0.08
    [franka.workspace]
    lo = [0.30, -0.20, 0.25]
    hi = [0.65, 0.20, 0.55]
    [camera]
    source = 0
    crop = [80, 0, 480, 480]
    [push]
    trajectory = "linear"
    distance = 0.06

Nothing here imports a hardware SDK, OpenCV or MuJoCo.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    try:
        import tomli as tomllib  # type: ignore[no-redef]
    except ModuleNotFoundError:
        tomllib = None  # type: ignore[assignment]

from strawpush.core.config import Config, setting
from strawpush.core.constants import MAX_NOISE_STD
from strawpush.core.errors import ConfigError
from strawpush.core.push import PushSettings
from strawpush.core.trials import TrialDraw
from strawpush.sim.camera import camera_setting

__all__ = [
    "SECTIONS",
    "CalibrationConfig",
    "CameraConfig",
    "FrankaConfig",
    "Limits",
    "PushConfig",
    "ReplayConfig",
    "SimRobotConfig",
    "SimSensorConfig",
    "Workspace",
    "load_config_file",
]


# --- real robot ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Limits(Config):
    """Speed and acceleration limits applied to every command, in the finger frame (the twist
    at the finger-frame origin, base axes). Acceleration limits bound the change between two
    consecutive commands: ``|v_k - v_{k-1}| <= max_linear_accel * control_dt``."""

    SECTION: ClassVar[str] = "franka.limits"

    max_linear_speed: float = setting(0.10, lo=0.001, hi=0.5, unit="m/s")
    max_angular_speed: float = setting(0.8, lo=0.001, hi=2.5, unit="rad/s")
    max_linear_accel: float = setting(1.0, lo=0.01, hi=10.0, unit="m/s^2")
    max_angular_accel: float = setting(6.0, lo=0.01, hi=30.0, unit="rad/s^2")


@dataclass(frozen=True)
class Workspace(Config):
    """Axis-aligned box (base frame) the finger-frame origin must stay in [m]. A command that
    would leave it is cut per axis so the finger brakes within the acceleration limit and stops
    at the wall; a finger already outside may only move back toward the box."""

    SECTION: ClassVar[str] = "franka.workspace"

    lo: tuple[float, float, float] = setting((0.25, -0.30, 0.15), lo=-1.2, hi=1.2, unit="m")
    hi: tuple[float, float, float] = setting((0.75, 0.30, 0.70), lo=-1.2, hi=1.2, unit="m")

    def _check(self) -> None:
        for i, axis in enumerate("xyz"):
            if not self.lo[i] < self.hi[i]:
                raise ConfigError(
                    f"franka.workspace: lo[{i}] ({self.lo[i]}) must be below hi[{i}] "
                    f"({self.hi[i]}) on the {axis} axis"
                )

    def contains(self, p: Any, margin: float = 0.0) -> bool:
        return all(self.lo[i] - margin <= float(p[i]) <= self.hi[i] + margin for i in range(3))


#: Finger frame (camera lens) in the flange frame, as in the simulated scene
#: (``scene.FINGER_MOUNT`` and ``FINGER_IN_FLANGE``: a rotation of pi about flange x).
DEFAULT_TCP = (0.02, 0.0, 0.06, math.pi, 0.0, 0.0)


@dataclass(frozen=True)
class FrankaConfig(Config):
    """The real Franka over franky-control.

    host: the robot's FCI address. control_dt: the control period [s] (one tactile frame).
    tcp: finger frame in the frame franky reports as ``end_effector_pose`` (the flange when
    Desk's end-effector is "none") as ``[x y z roll pitch yaw]`` [m, rad], extrinsic xyz.
    watchdog_timeout: stop the robot when no command arrived for this long [s]; also the
    duration franky holds each velocity command before it brakes by itself.
    max_frame_age: refuse to move, and stop, when the tactile image is older than this [s].
    dynamics_factor: franky's relative dynamics factor (Ruckig smoothing within the robot's
    own limits). home_pose: finger pose the robot returns to before each episode (None: the
    pose it is at when the recording starts). move_speed: factor of the return motions.
    """

    SECTION: ClassVar[str] = "franka"

    host: str = "172.16.0.2"
    control_dt: float = setting(1.0 / 60.0, lo=0.001, hi=0.2, unit="s")
    limits: Limits = field(default_factory=Limits)
    workspace: Workspace = field(default_factory=Workspace)
    tcp: tuple[float, float, float, float, float, float] = setting(DEFAULT_TCP, lo=-4.0, hi=4.0)
    watchdog_timeout: float = setting(0.035, lo=0.002, hi=0.5, unit="s")
    max_frame_age: float = setting(0.1, lo=0.005, hi=2.0, unit="s")
    dynamics_factor: float = setting(0.2, lo=0.01, hi=1.0)
    home_pose: tuple[float, float, float, float, float, float] | None = setting(
        None, lo=-4.0, hi=4.0
    )
    move_speed: float = setting(0.05, lo=0.01, hi=0.3)

    def _check(self) -> None:
        if not self.host.strip():
            raise ConfigError("franka.host must be the robot's address, got an empty string")
        if self.watchdog_timeout < self.control_dt:
            raise ConfigError(
                f"franka.watchdog_timeout ({self.watchdog_timeout} s) must be at least one "
                f"control period (franka.control_dt = {self.control_dt} s)"
            )
        if self.home_pose is not None and not self.workspace.contains(self.home_pose):
            raise ConfigError(
                f"franka.home_pose {list(self.home_pose[:3])} is outside the workspace box "
                f"lo={list(self.workspace.lo)} hi={list(self.workspace.hi)}"
            )


# --- real tactile camera ---------------------------------------------------------------------
@dataclass(frozen=True)
class CameraConfig(Config):
    """A TacTip-style tactile camera read with OpenCV ``VideoCapture``.

    source: a device index (0), a stream URL (``rtsp://...``, ``http://...``) or a video file.
    width / height / fps: capture settings requested from a device (None: its defaults); for a
    video file, fps is the playback rate (None: the file's own rate). realtime: play a file at
    that rate (False: as fast as it decodes). loop: restart a file at its end (else the end of
    the file is a stall). crop: ``[x, y, w, h]`` of the membrane in the raw frame [px] (None:
    the centred square). rotate: degrees clockwise applied after the crop. mask_radius: black
    out everything outside a centred circle of this radius, a fraction of half the cropped side
    (None: no mask); hides the sensor base and the housing. reference_frames: frames whose
    per-pixel median is the reference image (taken at connect and by capture_reference()).
    stall_timeout: read() raises when the newest frame is older than this [s]. open_timeout:
    time to wait for the first frame at connect [s].

    The content of every frame is checked too (a fault stops the stream: ``read()`` and
    ``frame_age()`` raise, so a robot watching it stops). frozen_frames: this many consecutive
    bit-identical 64x64 images are a frozen camera (a live sensor's noise changes every frame;
    30 is 0.5 s at 60 frames/s). dark_level: an image whose brightest pixel is below this grey
    level is black (the LEDs are off or the lens is covered: no dots to see; 0 turns it off).
    The raw frame size must stay that of the first frame.
    """

    SECTION: ClassVar[str] = "camera"

    source: int | str = 0
    width: int | None = setting(None, lo=16, hi=8192, unit="px")
    height: int | None = setting(None, lo=16, hi=8192, unit="px")
    fps: float | None = setting(None, lo=1.0, hi=1000.0, unit="frames/s")
    realtime: bool = True
    loop: bool = False
    crop: tuple[int, int, int, int] | None = setting(None, lo=0, hi=8192, unit="px")
    rotate: int = setting(0, choices=(0, 90, 180, 270))
    mask_radius: float | None = setting(None, lo=0.1, hi=1.5)
    reference_frames: int = setting(15, lo=1, hi=300)
    stall_timeout: float = setting(0.25, lo=0.01, hi=10.0, unit="s")
    open_timeout: float = setting(5.0, lo=0.1, hi=60.0, unit="s")
    frozen_frames: int = setting(30, lo=2, hi=100_000, unit="frames")
    dark_level: int = setting(16, lo=0, hi=255, unit="grey levels")

    def _check(self) -> None:
        if self.crop is not None and (self.crop[2] < 4 or self.crop[3] < 4):
            raise ConfigError(f"camera.crop [x, y, w, h] needs w, h >= 4 px, got {list(self.crop)}")
        if isinstance(self.source, int) and self.source < 0:
            raise ConfigError(f"camera.source device index must be >= 0, got {self.source}")
        if isinstance(self.source, str) and not self.source.strip():
            raise ConfigError("camera.source must be a device index, a URL or a video file path")

    @property
    def source_kind(self) -> str:
        """``device``, ``stream`` or ``file``."""
        s = self.source
        if isinstance(s, int) or s.isdigit():
            return "device"
        return "stream" if "://" in s else "file"


# --- simulation and replay -------------------------------------------------------------------
@dataclass(frozen=True)
class SimRobotConfig(TrialDraw, PushSettings):
    """The simulated robot: the scene and reference push of each recorded episode.

    zones: contact zones cycled over the episodes (episode i gets ``zones[i % len(zones)]``);
    seed, offset_mm, jitter_m, stiffness_spread: episode i's scene is drawn as the benchmark's
    trial i (:class:`~strawpush.core.trials.TrialDraw`, whose keys these are: the contact
    offset, the stem stiffness and the task's seed - the neighbours' jitter, the planner push -,
    with the benchmark's defaults), its sensor's draws (pixel noise) from
    ``SeedSequence([seed, i])``. The push keys are :class:`~strawpush.core.push.PushSettings`
    (those of :class:`~strawpush.task.push.TaskOptions`).
    """

    SECTION: ClassVar[str] = "sim"

    scene: str = setting("single", choices=("single", "cluster"), doc="one stem or the cluster")
    zones: tuple[int, ...] = setting(
        (1, 2, 3), lo=1, hi=3, doc="contact zones cycled over the episodes"
    )

    def _check(self) -> None:
        super()._check()
        if not self.zones:
            raise ConfigError("sim.zones must list at least one of 1, 2, 3")


@dataclass(frozen=True)
class SimSensorConfig(Config):
    """The simulated tactile sensor: pixel noise and the camera model, seeded per episode."""

    SECTION: ClassVar[str] = "sim_sensor"

    noise_std: float = setting(
        0.0, lo=0.0, hi=MAX_NOISE_STD, unit="grey levels", doc="tactile pixel noise std"
    )
    camera: str = camera_setting()


@dataclass(frozen=True)
class ReplayConfig(Config):
    """Play recorded episodes back: ``path`` is a dataset folder or one episode file;
    ``episode`` the first episode index to play (episode i of a recording plays
    ``episode + i``)."""

    SECTION: ClassVar[str] = "replay"

    path: str = ""
    episode: int = setting(0, lo=0, hi=10**6)

    def _check(self) -> None:
        if not self.path:
            raise ConfigError(
                "replay.path is required: a dataset folder or an episode .h5 file "
                "(--replay PATH or [replay] path = ... in the config file)"
            )


# --- the reference push on the real robot ----------------------------------------------------
@dataclass(frozen=True)
class PushConfig(PushSettings):
    """The reference push of a real-robot episode (the sim draws it from its scene instead).

    Beyond :class:`~strawpush.core.push.PushSettings` (whose trajectory may be linear or
    circular here: planner is a data-collection profile of the simulator), zone: the
    finger zone the stem is placed at (its reference contact point, the pivot of the residual
    rotation) or contact_mm to give it in mm from the lens. pivot: the arc's centre (the stem
    anchor) in the base frame [m], needed by circular.
    """

    SECTION: ClassVar[str] = "push"

    #: the trajectories a real robot can run (not the simulator's planner profile)
    KINDS: ClassVar[tuple[str, ...]] = ("linear", "circular")

    zone: int = setting(3, lo=1, hi=3)
    contact_mm: float | None = setting(None, lo=0.0, hi=200.0, unit="mm")
    stem_radius_mm: float = setting(1.2, lo=0.1, hi=10.0, unit="mm")
    pivot: tuple[float, float, float] | None = setting(None, lo=-2.0, hi=2.0, unit="m")

    def _check(self) -> None:
        super()._check()
        if self.trajectory not in self.KINDS:
            raise ConfigError(
                f"push.trajectory must be one of {', '.join(self.KINDS)}; got "
                f"{self.trajectory!r} (planner is a profile of the simulator)",
                param="trajectory",
            )
        if self.trajectory == "circular" and self.pivot is None:
            raise ConfigError(
                "push.pivot [x, y, z] (the stem anchor, base frame, m) is required for a "
                "circular push"
            )


# --- CLM calibration on the real sensor ------------------------------------------------------
@dataclass(frozen=True)
class CalibrationConfig(Config):
    """The CLM calibration plan for the real sensor (``strawpush record --calibration``): the
    same grid as ``strawpush generate clm`` - ``locations`` rod positions ``spacing_mm`` apart
    along the cone axis, centred on the membrane, on each face (angle around the axis) and at
    each penetration depth. frames: new camera frames whose median is one sample."""

    SECTION: ClassVar[str] = "calibration"

    locations: int = setting(10, lo=1, hi=100)
    spacing_mm: float = setting(5.0, lo=0.05, hi=50.0, unit="mm")
    faces_deg: tuple[float, ...] = setting((-60.0, -30.0, 0.0, 30.0, 60.0), lo=-90.0, hi=90.0)
    penetrations_mm: tuple[float, ...] = setting((1.0, 2.0, 3.0), lo=0.1, hi=10.0, unit="mm")
    frames: int = setting(5, lo=1, hi=100)
    samples_per_shard: int = setting(30, lo=1, hi=100_000)

    def _check(self) -> None:
        if not self.faces_deg or not self.penetrations_mm:
            raise ConfigError("calibration.faces_deg and penetrations_mm need one value at least")


#: Sections of a device config file and their configs.
SECTIONS: dict[str, type[Config]] = {
    "sim": SimRobotConfig,
    "sim_sensor": SimSensorConfig,
    "franka": FrankaConfig,
    "camera": CameraConfig,
    "replay": ReplayConfig,
    "push": PushConfig,
    "calibration": CalibrationConfig,
}


def load_config_file(path: Path | str) -> dict[str, dict[str, Any]]:
    """Read a JSON (``.json``) or TOML (``.toml``) device config file into its sections.

    Unknown sections are an error naming the allowed ones; the sections themselves (a table of
    known keys) are checked when their configs are built (``SECTIONS[name].from_dict(...)``).
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file {p} does not exist")
    text = p.read_text()
    if p.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except ValueError as e:
            raise ConfigError(f"config file {p} is not valid JSON: {e}") from e
    elif p.suffix.lower() == ".toml":
        if tomllib is None:  # pragma: no cover - Python 3.10 without tomli
            raise ConfigError(
                "TOML config files need Python >= 3.11 or `pip install tomli`; or use JSON"
            )
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"config file {p} is not valid TOML: {e}") from e
    else:
        raise ConfigError(f"config file {p} must end in .json or .toml")
    if not isinstance(data, dict):
        raise ConfigError(f"config file {p} must hold a table of sections")
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise ConfigError(
            f"config file {p}: unknown section(s) {unknown}; allowed: {', '.join(SECTIONS)}"
        )
    return data
