"""A dry-run robot: a simulated franky module and a simulated tactile camera.

``strawpush record --robot franka --dry-run`` runs the whole hardware path - the device config
file, :class:`~strawpush.robots.franka.FrankaRobot` and
:class:`~strawpush.robots.camera.CameraTactileSensor` with all their checks, the operator
prompts and the recording - against :func:`simulated_franky` and :class:`SimulatedCapture`
(both made by :class:`DryRun`) instead of the lab's devices, so a user can rehearse before the
lab (docs/hardware.md). Not simulated: the arm's dynamics and latencies (a command takes effect
at once), franky's own reflexes and errors, the camera's real latency and contact with a stem
(the simulated membrane is never touched: a dry run's tactile images show no contact).
"""

from __future__ import annotations

import threading
import time
import types
from collections.abc import Callable
from typing import Any, ClassVar

import mujoco
import numpy as np

from strawpush.core.constants import TACTILE_FPS
from strawpush.core.errors import ConfigError
from strawpush.core.spatial import integrate_pose, matrix_to_pose, pose_to_matrix
from strawpush.robots.config import DEFAULT_TCP, CameraConfig, FrankaConfig
from strawpush.sim.camera import PROFILES

__all__ = [
    "HOME",
    "SOURCE",
    "DryRun",
    "SimulatedCapture",
    "SimulatedRobot",
    "membrane_frames",
    "simulated_franky",
]

#: What a dry run's recordings say they are (the episodes' ``source``, ``devices.source``).
SOURCE = "dry-run"
#: The simulated arm's finger pose at connect when ``franka.home_pose`` is not set.
HOME = np.array([0.45, 0.0, 0.40, 0.0, 0.0, 0.0])
#: cv2 property ids the capture answers (cv2.CAP_PROP_FRAME_WIDTH, _HEIGHT, _FPS)
CAP_WIDTH, CAP_HEIGHT, CAP_FPS = 3, 4, 5
#: distinct noisy frames a capture cycles through (no two in a row are equal)
POOL = 8


# --- franky --------------------------------------------------------------------------------
class Duration:
    """franky's ``Duration(ms)``: a positive whole number of milliseconds."""

    def __init__(self, ms: int):
        if not isinstance(ms, int) or ms <= 0:
            raise TypeError(f"Duration takes a positive int of milliseconds, got {ms!r}")
        self.ms = ms


class Twist:
    """franky's ``Twist(linear, angular)`` [m/s, rad/s]."""

    def __init__(self, linear: Any = (0.0, 0.0, 0.0), angular: Any = (0.0, 0.0, 0.0)):
        self.linear, self.angular = np.array(linear, float), np.array(angular, float)


class CartesianVelocityMotion:
    """franky's velocity motion: ``target`` (a Twist) held for ``duration`` (a Duration)."""

    def __init__(self, target: Twist, duration: Duration | None = None, *args: Any, **kw: Any):
        if not isinstance(target, Twist) or not isinstance(duration, Duration):
            raise TypeError("CartesianVelocityMotion(Twist(...), Duration(ms)) expected")
        self.target, self.duration = target, duration


class CartesianVelocityStopMotion:
    """franky's planned stop of a velocity motion."""


class Affine:
    """franky's ``Affine(translation, quaternion_xyzw)``; ``matrix`` is the 4x4 transform."""

    def __init__(self, translation: Any = (0.0, 0.0, 0.0), quaternion: Any = (0, 0, 0, 1.0)):
        x, y, z, w = np.asarray(quaternion, float)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, np.array([w, x, y, z]))
        self.matrix = np.eye(4)
        self.matrix[:3, :3] = R.reshape(3, 3)
        self.matrix[:3, 3] = translation


class CartesianMotion:
    """franky's blocking Cartesian motion to ``target`` (an Affine)."""

    def __init__(self, target: Affine, reference_type: Any = None):
        self.target = target


class SimulatedRobot:
    """franky's ``Robot(host)``, simulated. Each module's ``Robot`` is a subclass that knows
    its start pose (``start``: the end-effector 4x4), control period (``dt``) and the list
    every robot it makes is appended to (``registry``: the module's ``robots``).

    ``log`` holds every command: ``("velocity", t, ee_twist, T_before, duration_ms)``,
    ``("stop", t)``, ``("hard_stop", t)``, ``("join", t)``, ``("cartesian", t, T_target,
    dynamics_factor)`` (``t`` monotonic [s]); ``T`` is the end-effector pose now.
    """

    start: ClassVar[np.ndarray] = np.eye(4)
    dt: ClassVar[float] = 1.0 / TACTILE_FPS
    registry: ClassVar[list[SimulatedRobot]] = []

    def __init__(self, host: str):
        self.host = host
        self.log: list[tuple] = []
        self.T = self.start.copy()
        self.recovered = 0
        self.relative_dynamics_factor = 1.0
        self._lock = threading.Lock()
        self.registry.append(self)

    def recover_from_errors(self) -> None:
        self.recovered += 1

    def move(self, motion: Any, asynchronous: bool = False, relative_dynamics_factor: Any = None):
        with self._lock:
            t = time.monotonic()
            if isinstance(motion, CartesianVelocityMotion):
                if not asynchronous:
                    raise TypeError("a velocity motion is sent with asynchronous=True")
                tw = np.concatenate([motion.target.linear, motion.target.angular])
                self.log.append(("velocity", t, tw, self.T.copy(), motion.duration.ms))
                self.T = pose_to_matrix(integrate_pose(matrix_to_pose(self.T), tw, self.dt))
            elif isinstance(motion, CartesianVelocityStopMotion):
                self.log.append(("stop", t))
            elif isinstance(motion, CartesianMotion):
                self.log.append(("cartesian", t, motion.target.matrix, relative_dynamics_factor))
                self.T = motion.target.matrix.copy()
            else:
                raise TypeError(f"the simulated franky cannot run a {type(motion).__name__}")

    def join_motion(self) -> None:
        self.log.append(("join", time.monotonic()))

    def stop(self) -> None:
        self.log.append(("hard_stop", time.monotonic()))

    @property
    def current_cartesian_state(self) -> Any:
        ee = types.SimpleNamespace(matrix=self.T.copy())
        return types.SimpleNamespace(pose=types.SimpleNamespace(end_effector_pose=ee))

    @property
    def current_joint_state(self) -> Any:
        return types.SimpleNamespace(position=[0.1] * 7, velocity=[0.0] * 7)


def simulated_franky(
    dt: float = 1.0 / TACTILE_FPS, finger: Any = HOME, tcp: Any = DEFAULT_TCP
) -> types.ModuleType:
    """A stand-in for the ``franky`` module (pass it as ``FrankaRobot(backend=...)``): its
    ``Robot`` starts with the finger frame at ``finger`` (``tcp``: the finger in the end
    effector's frame) and integrates each velocity command for ``dt`` [s]; ``mod.robots``
    holds every Robot made."""
    mod = types.ModuleType("franky")
    robots: list[SimulatedRobot] = []
    start = pose_to_matrix(finger) @ np.linalg.inv(pose_to_matrix(tcp))
    robot = type("Robot", (SimulatedRobot,), {"start": start, "dt": dt, "registry": robots})
    mod.__dict__.update(
        robots=robots,
        Robot=robot,
        Duration=Duration,
        Twist=Twist,
        CartesianVelocityMotion=CartesianVelocityMotion,
        CartesianVelocityStopMotion=CartesianVelocityStopMotion,
        Affine=Affine,
        CartesianMotion=CartesianMotion,
    )
    return mod


# --- the camera ----------------------------------------------------------------------------
def membrane_frames(
    width: int, height: int, camera: CameraConfig, n: int = POOL, seed: int = 0
) -> list[np.ndarray]:
    """``n`` raw ``height x width`` BGR frames of the untouched simulated membrane, as the
    ``real`` camera model delivers them (native resolution, noise, MJPEG), placed where
    ``camera.crop`` (default: the centred square) and ``camera.rotate`` expect the membrane."""
    import cv2  # OpenCV: only when a dry-run camera opens

    from strawpush.sim.tactile import TactileRenderer  # imports OpenCV

    m = PROFILES["real"]
    s = min(width, height)
    x, y, w, h = camera.crop or ((width - s) // 2, (height - s) // 2, s, s)
    if x + w > width or y + h > height:
        raise ConfigError(
            f"camera.crop {list(camera.crop or ())} exceeds the {width}x{height} dry-run frame"
        )
    turn = {90: cv2.ROTATE_90_COUNTERCLOCKWISE, 180: cv2.ROTATE_180, 270: cv2.ROTATE_90_CLOCKWISE}
    img: Any = TactileRenderer().reference.astype(np.float32)
    if camera.rotate:
        img = cv2.rotate(img, turn[camera.rotate])
    clean = cv2.resize(img, (w, h), interpolation=cv2.INTER_CUBIC)
    sd = np.sqrt(np.maximum(clean, 0.0) * (m.shot_noise**2 / 255.0) + m.read_noise**2)
    rng = np.random.default_rng(seed)
    frames: list[np.ndarray] = []
    for _ in range(n):
        raw = np.zeros((height, width, 3), np.uint8)
        noisy = clean + sd * rng.standard_normal(clean.shape, dtype=np.float32)
        raw[y : y + h, x : x + w] = np.clip(noisy, 0, 255).round().astype(np.uint8)
        _, buf = cv2.imencode(".jpg", raw, [cv2.IMWRITE_JPEG_QUALITY, m.jpeg_quality])
        frames.append(np.asarray(cv2.imdecode(buf, cv2.IMREAD_COLOR)))
    return frames


class SimulatedCapture:
    """A live ``cv2.VideoCapture`` stand-in: ``read()`` blocks until the next frame is due
    (``fps`` frames/s, or the rate the camera set) and returns ``frame(n)`` for frame ``n``
    (1, 2, ...; default: :func:`membrane_frames` of ``camera``, cycled, at the size the camera
    asked for, else the ``real`` model's native square or what ``camera.crop`` needs).
    ``times[n - 1]`` is when frame ``n``
    was delivered (monotonic clock); ``props`` what the camera set."""

    def __init__(
        self,
        fps: float = TACTILE_FPS,
        frame: Callable[[int], np.ndarray] | None = None,
        camera: CameraConfig | None = None,
    ):
        self.fps = fps
        self.n = 0
        self.frame = frame or self._membrane
        self.camera = camera or CameraConfig()
        self.times: list[float] = []
        self.released = False
        self.props: dict[int, float] = {}
        self._pool: list[np.ndarray] | None = None
        self._due: float | None = None

    def isOpened(self) -> bool:
        return not self.released

    def set(self, prop: int, value: float) -> bool:
        self.props[prop] = value
        if prop == CAP_FPS and value > 0:
            self.fps = float(value)
        return True

    def get(self, prop: int) -> float:
        return self.fps if prop == CAP_FPS else float(self.props.get(prop, 0.0))

    def read(self) -> tuple[bool, np.ndarray | None]:
        """Frame ``n + 1``, once it is due (a driver delivering at ``fps``)."""
        img = self.frame(self.n + 1)  # made while the next frame is being exposed
        now = time.monotonic()
        self._due = max(now, (self._due or now) + 1.0 / self.fps)
        time.sleep(max(0.0, self._due - now))
        self.n += 1
        self.times.append(time.monotonic())
        return True, img

    def _membrane(self, n: int) -> np.ndarray:
        if self._pool is None:
            side = PROFILES["real"].native_px  # or as large as camera.crop needs
            x, y, cw, ch = self.camera.crop or (0, 0, side, side)
            w = int(self.props.get(CAP_WIDTH) or max(side, x + cw))
            h = int(self.props.get(CAP_HEIGHT) or max(side, y + ch))
            self._pool = membrane_frames(w, h, self.camera)
        return self._pool[n % len(self._pool)]

    def release(self) -> None:
        self.released = True


# --- one dry run ---------------------------------------------------------------------------
class DryRun:
    """The simulated devices of one dry run of ``franka`` and ``camera``: :attr:`franky` (pass
    as ``backend``) starts at ``franka.home_pose`` (default :data:`HOME`) and integrates at
    ``franka.control_dt``; :meth:`capture` (pass as ``capture_factory``) opens a
    :class:`SimulatedCapture` at ``camera.fps`` (default 60 frames/s)."""

    def __init__(self, franka: FrankaConfig | None = None, camera: CameraConfig | None = None):
        self.franka = franka or FrankaConfig()
        self.camera = camera or CameraConfig()
        home = self.franka.home_pose if self.franka.home_pose is not None else HOME
        self.franky = simulated_franky(self.franka.control_dt, home, self.franka.tcp)
        self.captures: list[SimulatedCapture] = []

    def capture(self, source: int | str) -> SimulatedCapture:
        """A simulated capture in place of ``cv2.VideoCapture(source)``."""
        cap = SimulatedCapture(self.camera.fps or TACTILE_FPS, camera=self.camera)
        self.captures.append(cap)
        return cap
