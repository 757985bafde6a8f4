"""Rigs: a robot + tactile sensor pair and how each recorded episode is set up on it.

A :class:`Rig` opens its devices (``with rig:``), describes them for the dataset's
``meta/info.json`` (:meth:`Rig.config`) and sets up episode ``i`` (``with rig.episode(i) as ep``:
the episode's :class:`~strawpush.task.loop.PushSetup`, everything
:func:`strawpush.control.run_push` needs; leaving it stops the robot):

* :class:`SimRig`: the MuJoCo testbed, a fresh :class:`~strawpush.task.push.PushTask` per
  episode on its finger (:attr:`Rig.finger`), its scene drawn as the benchmark's trial of that
  index, with ground truth from the physics;
* :class:`ReplayRig`: recorded episodes played back in lockstep (the reader of an episode file
  is passed in: the task layer reads no datasets);
* :class:`HardwareRig`: the real Franka and tactile camera, with the operator's prompts.
"""

from __future__ import annotations

import abc
import contextlib
import dataclasses
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from strawpush.core.constants import TACTILE_FPS
from strawpush.core.errors import ConfigError
from strawpush.core.trajectories import Trajectory, make_trajectory
from strawpush.robots import camera as camera_module
from strawpush.robots.config import (
    CameraConfig,
    FrankaConfig,
    PushConfig,
    ReplayConfig,
    SimRobotConfig,
    SimSensorConfig,
)
from strawpush.robots.franka import FrankaRobot
from strawpush.robots.replay import ReplayEpisode, ReplayRobot, ReplaySensor
from strawpush.scene.config import StemConfig
from strawpush.scene.finger import FingerGeometry
from strawpush.task.finger import Finger
from strawpush.task.loop import PushSetup
from strawpush.task.push import PushTask, TaskOptions

__all__ = [
    "DEVICE_PAIRS",
    "HardwareRig",
    "ReplayRig",
    "Rig",
    "SimRig",
    "sim_task",
]

#: The robot kinds, and the sensor each one runs with.
DEVICE_PAIRS: dict[str, str] = {"sim": "sim", "replay": "replay", "franka": "camera"}


class Rig(abc.ABC):
    """A robot + sensor pair and how each episode is set up on it."""

    robot_kind: str = ""
    sensor_kind: str = ""
    source: str = "sim"  # "sim", "real" or "dry-run": what the labels and images are
    #: the simulated finger, recorded with the dataset; None: not drawn here (the images are
    #: replayed, or the real camera's)
    finger: Finger | None = None

    def __enter__(self) -> Rig:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self) -> None:  # noqa: B027 - optional hook
        pass

    def close(self) -> None:  # noqa: B027 - optional hook
        pass

    @property
    def fps(self) -> float:
        return TACTILE_FPS

    @abc.abstractmethod
    def config(self) -> dict[str, Any]:
        """The device configs that decide the content (saved in meta/info.json)."""

    @abc.abstractmethod
    def episode(self, index: int) -> contextlib.AbstractContextManager[PushSetup]:
        """Set up episode ``index``; leaving the context stops the robot."""


def sim_task(
    options: TaskOptions, rng: np.random.Generator, noise_std: float = 0.0, camera: Any = None
) -> PushTask:
    """The :class:`PushTask` of ``options``; its sensor's random draws come from ``rng`` (one draw
    seeds them), its images get Gaussian pixel noise of ``noise_std`` grey levels and go through
    the tactile ``camera`` (:func:`~strawpush.sim.camera.camera_from`; None: ideal)."""
    seeded = np.random.default_rng(rng.integers(0, 2**63 - 1))
    return PushTask(options, rng=seeded, camera=camera, noise_std=noise_std)


class SimRig(Rig):
    """The MuJoCo testbed: episode ``i`` is a fresh :class:`~strawpush.task.push.PushTask` in zone
    ``zones[i % len(zones)]``, its scene drawn as the benchmark's trial ``i``
    (:meth:`~strawpush.core.trials.TrialDraw.draw`: contact offset, stem stiffness, the task's seed;
    the scene jitter ``sim.jitter_m``), its sensor's draws from ``SeedSequence([seed, i])``."""

    robot_kind = sensor_kind = "sim"
    source = "sim"
    finger: Finger

    def __init__(self, sim: SimRobotConfig, sensor: SimSensorConfig, finger: Finger | None = None):
        self.sim, self.sensor_cfg = sim, sensor
        self.finger = finger or Finger()

    def config(self) -> dict[str, Any]:
        return {"sim": self.sim.to_dict(), "sim_sensor": self.sensor_cfg.to_dict()}

    def task_options(self, index: int) -> tuple[TaskOptions, np.random.Generator]:
        """Episode ``index``'s options and the generator its sensor's draws come from."""
        s = self.sim
        rng = np.random.default_rng(np.random.SeedSequence([s.seed, index]))
        draw = s.draw(index, StemConfig.stiffness)
        opts = TaskOptions(
            trajectory=s.trajectory,
            scene=s.scene,
            zone=s.zones[index % len(s.zones)],
            direction=s.direction,
            distance=s.distance,
            angle=s.angle,
            duration=s.duration,
            hold=s.hold,
            jitter=s.jitter_m,
            finger=self.finger,
            **draw,
        )
        return opts, rng

    @contextlib.contextmanager
    def episode(self, index: int) -> Iterator[PushSetup]:
        opts, rng = self.task_options(index)
        task = sim_task(opts, rng, self.sensor_cfg.noise_std, self.sensor_cfg.camera)
        try:
            yield task.setup
        finally:
            task.robot.disconnect()
            task.sensor.disconnect()


class ReplayRig(Rig):
    """Recorded episodes in lockstep: episode ``i`` plays ``config.episode + i``.

    ``load(path, episode)`` reads one recorded episode as a
    :class:`~strawpush.robots.replay.ReplayEpisode` (the data layer's
    :func:`strawpush.data.replay.read_episode`: the task layer reads no files).
    """

    robot_kind = sensor_kind = "replay"

    def __init__(self, cfg: ReplayConfig, load: Callable[[Path | str, int], ReplayEpisode]):
        self.cfg = cfg
        self._load = load
        first = load(cfg.path, cfg.episode)
        self.source = first.source
        self._fps = first.fps

    @property
    def fps(self) -> float:
        return self._fps

    def config(self) -> dict[str, Any]:
        d = self.cfg.to_dict()
        d["path"] = str(Path(self.cfg.path).resolve())
        return {"replay": d}

    @contextlib.contextmanager
    def episode(self, index: int) -> Iterator[PushSetup]:
        ep = self._load(self.cfg.path, self.cfg.episode + index)
        m = ep.meta
        facing = int(m.get("direction", 1)) if m.get("direction") in (1, -1) else 1
        pivot, loc = m.get("pivot_finger"), m.get("reference_location_mm")
        if pivot is None:  # a generated episode: the contact line as its PushTask had it
            if not isinstance(loc, (int, float)):
                raise ConfigError(
                    f"{ep.path or self.cfg.path}: the episode records neither its contact line "
                    "(pivot_finger) nor its reference contact (reference_location_mm); record "
                    "or generate it again with this strawpush",
                    param="replay",
                )
            pivot = FingerGeometry().contact_point(float(loc) / 1000.0, facing, StemConfig.radius)
        robot, sensor = ReplayRobot(ep), ReplaySensor(ep)
        attrs = {
            "replayed_from": str(Path(ep.path or self.cfg.path).resolve()),
            "replayed_source": ep.source,
            "trajectory": m.get("trajectory", "replay"),
            "direction": facing,
            "nominal_zone": m.get("nominal_zone"),
            "reference_location_mm": m.get("reference_location_mm"),
        }
        with robot, sensor:
            yield PushSetup(
                robot=robot,
                sensor=sensor,
                trajectory=ep.trajectory(),
                pivot_finger=np.asarray(pivot, dtype=float),
                facing=facing,
                finger_length_mm=float(m.get("finger_length_mm", 50.0)),
                truth=ep.labels if ep.has_ground_truth else None,
                loop="replay",
                attrs=attrs,
            )


class HardwareRig(Rig):
    """The real Franka and tactile camera.

    Before each episode: brake, move back to the home pose (``franka.home_pose``, or where the
    robot was when the recording started), ask the operator to reset the stem (unless
    ``prompt`` is None), take a fresh reference image with the membrane untouched, and refuse
    to start if the tactile stream is stale. The reference push must stay inside the workspace.

    ``backend`` (a franky module) and ``capture_factory`` (the camera's ``cv2.VideoCapture``)
    replace the devices: :class:`~strawpush.robots.dryrun.DryRun` passes its simulated ones,
    with ``source`` ``"dry-run"`` (the episodes' and the device config's ``source``).
    """

    robot_kind, sensor_kind = "franka", "camera"
    source = "real"

    def __init__(
        self,
        franka: FrankaConfig,
        camera: CameraConfig,
        push: PushConfig,
        prompt: Callable[[str], Any] | None = input,
        backend: Any = None,
        capture_factory: Callable[[int | str], Any] | None = None,
        source: str = "real",
    ):
        self.franka, self.camera, self.push = franka, camera, push
        self.prompt = prompt
        self._backend = backend
        self._capture_factory = capture_factory
        self.source = source
        self.robot: Any = None
        self.sensor: Any = None
        self.home: np.ndarray | None = None

    @property
    def fps(self) -> float:
        return 1.0 / self.franka.control_dt

    def config(self) -> dict[str, Any]:
        devices = {
            "franka": self.franka.to_dict(),
            "camera": self.camera.to_dict(),
            "push": self.push.to_dict(),
        }
        return devices if self.source == "real" else {"source": self.source, **devices}

    def open(self) -> None:
        # looked up when the rig opens (tests swap in a camera double)
        self.sensor = camera_module.CameraTactileSensor(self.camera, self._capture_factory)
        self.robot = FrankaRobot(self.franka, backend=self._backend)
        self.sensor.connect()
        try:
            self.robot.connect()
            self.robot.attach_sensor(self.sensor)
            hp = self.franka.home_pose
            self.home = (
                np.asarray(hp, dtype=float)
                if hp is not None
                else self.robot.get_observation().ee_pose
            )
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        try:
            if self.robot is not None:
                self.robot.disconnect()  # always stops
        finally:
            if self.sensor is not None:
                self.sensor.disconnect()

    def _contact_m(self) -> float:
        if self.push.contact_mm is not None:
            return self.push.contact_mm / 1000.0
        return FingerGeometry().zone_location(self.push.zone)

    def trajectory(self, start: np.ndarray) -> Trajectory:
        p = self.push
        kw: dict[str, Any] = {"duration": p.duration, "hold": p.hold, "fps": self.fps}
        if p.trajectory == "linear":
            kw["distance"] = p.distance
        else:
            kw["angle"] = p.angle
        traj = make_trajectory(
            p.trajectory,
            start,
            pivot=None if p.pivot is None else np.asarray(p.pivot),
            direction=p.direction,
            **kw,
        )
        ws = self.franka.workspace
        out = [k for k in range(traj.n_steps) if not ws.contains(traj.pose[k])]
        if out:
            k = out[0]
            raise ConfigError(
                f"the reference push leaves the workspace box at step {k} "
                f"({traj.pose[k, :3].round(4).tolist()} m; lo={list(ws.lo)}, hi={list(ws.hi)}); "
                "shorten the push or move franka.home_pose"
            )
        return traj

    @contextlib.contextmanager
    def episode(self, index: int) -> Iterator[PushSetup]:
        robot, sensor = self.robot, self.sensor
        assert self.home is not None
        robot.move_to(self.home)
        if self.prompt is not None:
            self.prompt(
                f"episode {index}: place the stem at the finger's "
                f"{'zone ' + str(self.push.zone) if self.push.contact_mm is None else 'contact'}"
                ", nothing touching the membrane; Enter to push (Ctrl-C stops) "
            )
        sensor.capture_reference()
        robot.require_ready()  # refuses a stale tactile stream before anything moves
        start = robot.get_observation().ee_pose
        traj = self.trajectory(start)
        facing = self.push.direction
        pivot = FingerGeometry().contact_point(
            self._contact_m(), facing, self.push.stem_radius_mm / 1000.0
        )
        attrs = {
            "trajectory": self.push.trajectory,
            "direction": facing,
            "nominal_zone": self.push.zone if self.push.contact_mm is None else None,
            "reference_location_mm": 1000.0 * self._contact_m(),
            "start_pose": start.tolist(),
        }
        try:
            yield PushSetup(
                robot=robot,
                sensor=sensor,
                trajectory=traj,
                pivot_finger=pivot,
                facing=facing,
                loop="real",
                period_s=self.franka.control_dt,
                attrs=attrs,
            )
        except BaseException:
            robot.stop("episode failed")
            raise
        else:
            robot.stop("episode end")
            # run_push returned, so every command was sent in time: a watchdog stop now came
            # after the last command (a slow loop tail), not during the push
            if robot.fault is not None and robot.fault.startswith("watchdog"):
                attrs["watchdog_after_last_command"] = robot.fault
                robot.clear_fault()
        finally:
            attrs["camera_stats"] = dataclasses.asdict(sensor.stats)
            attrs["safety_stops"] = [dataclasses.asdict(s) for s in robot.stops]
