"""The push task: a scene, a reference push and a residual wrist rotation about the contact line.

:class:`PushTask` joins a :class:`~strawpush.sim.physics.Physics`, a
:class:`~strawpush.robots.SimRobot`, a :class:`~strawpush.robots.SimTactileSensor` and a reference
:class:`~strawpush.core.trajectories.Trajectory`. Each :meth:`PushTask.step` is one 60 Hz tactile
frame: the reference twist of that frame plus the residual rotation rate ``a`` [rad/s] about the
**contact line** - the finger-frame ``z`` axis through the reference contact point (the initial
contact, known from the task definition, not from the simulator's ground truth) - is sent to the
robot, the physics advances, and the ground truth is read for labels and metrics.

The options (:class:`TaskOptions`, also ``StemPushEnv.reset(options=...)``) are the push keys of
:class:`~strawpush.core.push.PushSettings` (``direction`` -1: the finger mounted turned 180
degrees about its axis, the plants mirrored), the scene keys and ``finger`` (a
:class:`~strawpush.task.finger.Finger` or a dict of its keys over the base's; the defaults are
the finger the shipped weights were trained on, the old one is ``finger={"membrane": "pins",
"dots": "pins"}``). Files record them as :meth:`TaskOptions.to_record` writes them.

The tactile camera and the loop's delays are not scene options: ``PushTask(options,
camera="real", delay="lab")`` puts the camera (:class:`~strawpush.sim.camera.CameraModel`,
docs/tactile.md) between the renderer and every image the sensor delivers, the reference
included, and applies the delays (:class:`~strawpush.core.delays.DelayConfig`, docs/delays.md;
a fixed ``compute_frames`` on the residual) to :meth:`PushTask.step`. :meth:`PushTask.step`
drives :attr:`PushTask.loop`, a :class:`~strawpush.task.loop.PushLoop`: the one loop
:func:`strawpush.control.run_push` drives too, so a task stepped by hand with a controller's
rates is that controller's push bit for bit. :attr:`PushTask.setup` (a
:class:`~strawpush.task.loop.PushSetup`) is what ``run_push(task.setup, controller)`` runs; its
devices stay undelayed, and ``run_push`` takes its own ``delay=``.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple

import numpy as np

from strawpush.core import constants as C
from strawpush.core.delays import DelayConfig, delay_from
from strawpush.core.errors import ConfigError
from strawpush.core.push import PushSettings
from strawpush.core.trajectories import Trajectory, make_trajectory
from strawpush.robots.sim import SimRobot, SimTactileSensor
from strawpush.scene import (
    DEFAULT_CLUSTER,
    BerrySpec,
    MembraneConfig,
    SceneConfig,
    StemConfig,
    build_model,
)
from strawpush.sim.camera import CameraModel, TactileCamera
from strawpush.sim.physics import ContactState, Physics
from strawpush.task.finger import Finger
from strawpush.task.loop import PushLoop, PushSetup

__all__ = ["PushTask", "StepResult", "TaskOptions"]


@dataclass(frozen=True)
class TaskOptions(PushSettings):
    """A push to run: the reference push and the scene variant.

    The push keys (``trajectory``, ``direction``, ``distance``, ``angle``, ``duration``,
    ``hold``) are those of :class:`~strawpush.core.push.PushSettings`, with their declared
    ranges; the scene keys have their types checked here and their values by the scene's own
    configs (:meth:`scene_config`), whose messages name them (``stem.stiffness``).
    """

    SECTION: ClassVar[str] = "options"

    scene: str = "single"
    zone: int = 3
    stem_stiffness: float = StemConfig.stiffness
    stem_damping: float = StemConfig.damping
    berry_mass: float | None = None
    membrane_stiffness: float = MembraneConfig.stiffness
    #: the finger: membrane model, dot pattern, image backend
    finger: Finger = field(default_factory=Finger)
    #: None: the model's own friction (``MODEL_FRICTION``: pins 0.12, shear 0.3)
    membrane_friction: float | None = None
    n_berries: int | None = None
    berry_positions: tuple[tuple[float, float, float], ...] | None = None
    contact_offset: float = 0.0
    jitter: float = 0.0
    seed: int = 0

    def _check(self) -> None:
        super()._check()
        if self.berry_positions == ():
            raise ConfigError("options.berry_positions must list one (dx, dy, dz) at least")
        n_max = len(DEFAULT_CLUSTER) if self.berry_positions is None else len(self.berry_positions)
        if self.n_berries is not None and not (1 <= self.n_berries <= n_max):
            raise ConfigError(f"n_berries must be in [1, {n_max}], got {self.n_berries!r}")
        self.scene_config()  # validates the scene parameters

    @classmethod
    def from_dict(  # type: ignore[override]
        cls, options: dict[str, Any] | None, base: TaskOptions | None = None
    ) -> TaskOptions:
        """Options from a dict (over ``base``, default: the defaults; ``finger`` a dict of the
        keys changed on the base's); unknown keys are an error naming the allowed ones."""
        base = base or cls()
        if options is not None and not isinstance(options, dict):
            raise ConfigError(
                f"options must be a dict of option keys, got {type(options).__name__}: {options!r}",
                param="options",
            )
        if not options:
            return base
        unknown = sorted(set(options) - set(cls.field_names()))
        if unknown:
            raise ConfigError(
                f"unknown option(s) {unknown}; allowed: {', '.join(cls.field_names())}"
            )
        if isinstance(options.get("finger"), dict):
            options = {**options, "finger": base.finger.replace(**options["finger"])}
        return dataclasses.replace(base, **options)

    def to_record(self) -> dict[str, Any]:
        """The options as an episode's or a trial's ``options`` record them: the fields, the
        finger's as ``membrane_model``, ``tactile_style`` and ``tactile_renderer`` (the names
        the files have always had)."""
        out: dict[str, Any] = {}
        for k, v in dataclasses.asdict(self).items():
            if k == "finger":
                out["membrane_model"] = v["membrane"]
            else:
                out[k] = v
        out.update(tactile_style=self.finger.dots, tactile_renderer=self.finger.renderer)
        if self.finger.unit != "nominal":  # recorded only off the design (older files lack it)
            out["finger_unit"] = self.finger.unit
        return out

    @classmethod
    def from_record(cls, record: dict[str, Any]) -> TaskOptions:
        """The options an episode's or a trial's ``options`` record (:meth:`to_record`)."""
        rec = dict(record)
        names = {
            "membrane": "membrane_model",
            "dots": "tactile_style",
            "renderer": "tactile_renderer",
            "unit": "finger_unit",
        }
        finger = {k: rec.pop(v) for k, v in names.items() if v in rec}
        return cls.from_dict({**rec, "finger": finger})

    def scene_config(self) -> SceneConfig:
        """The scene variant of these options (which checks the scene keys)."""
        berries = DEFAULT_CLUSTER
        if self.berry_positions is not None:
            berries = _berries_at(self.berry_positions)
        if self.n_berries is not None:
            berries = berries[: self.n_berries]
        return SceneConfig(
            kind=self.scene,
            zone=self.zone,
            berries=berries,
            stem=StemConfig(stiffness=self.stem_stiffness, damping=self.stem_damping),
            membrane=self.finger.membrane_config(self.membrane_stiffness, self.membrane_friction),
            berry_mass=self.berry_mass,
            contact_offset=self.contact_offset,
            jitter=self.jitter,
            seed=self.seed,
            facing=self.direction,
        )


def _berries_at(positions: tuple[tuple[float, float, float], ...]) -> tuple[BerrySpec, ...]:
    """BerrySpecs at the given anchor offsets [(dx, dy, dz) m] from the main stem's anchor.

    The first entry is the main berry (normally (0, 0, 0)); masses and stem lengths follow the
    default cluster's, cycling when more berries are given.
    """
    refs = [DEFAULT_CLUSTER[i % len(DEFAULT_CLUSTER)] for i in range(len(positions))]
    return tuple(
        BerrySpec(dx, dy, dz, ref.mass, ref.length_scale)
        for (dx, dy, dz), ref in zip(positions, refs, strict=True)
    )


class StepResult(NamedTuple):
    """One tactile frame of a push."""

    image: np.ndarray  # (64, 64, 3) uint8
    ee_pose: np.ndarray  # (6,)
    twist: np.ndarray  # (6,) twist actually sent (reference + residual, clipped)
    contact: ContactState  # ground truth (labels and metrics only)
    done: bool  # the reference trajectory is complete


_model_for = functools.lru_cache(maxsize=16)(build_model)  # one model per scene variant


class PushTask:
    """Runs one reference push with a residual wrist rotation about the contact line."""

    def __init__(
        self,
        options: TaskOptions | None = None,
        rng: np.random.Generator | None = None,
        delay: DelayConfig | str | dict | None = None,
        camera: CameraModel | str | dict | None = None,
        noise_std: float = 0.0,
    ):
        self.options = options or TaskOptions()
        cfg = self.options.scene_config()
        self.scene_config = cfg
        self.physics = Physics(_model_for(cfg))
        self.robot = SimRobot(self.physics)
        finger = self.options.finger
        # the sensor's renderer: the finger's image style, with pixel noise of ``noise_std``
        # grey levels, drawn by its backend
        renderer = finger.make_renderer(self.physics.geometry, finger.style(noise_std=noise_std))
        #: the tactile camera's model (:mod:`strawpush.sim.camera`); its draws are seeded by
        #: the task's seed (``options.seed``)
        self.camera = finger.camera(camera)
        cam = None if self.camera.is_ideal else TactileCamera(self.camera, self.options.seed)
        self.sensor = SimTactileSensor(self.physics, renderer, rng=rng, camera=cam)
        self.robot.connect()
        self.sensor.connect()
        self.delay = delay_from(delay)
        self._loop: PushLoop | None = None  # step() and observe(): made on first use
        g = self.physics.geometry
        # The reference contact point (finger frame): where the stem first touches, by design.
        self.reference_location = g.zone_location(cfg.zone) + cfg.contact_offset
        #: the push, ready to run (:func:`strawpush.control.run_push`); the ground truth is the
        #: physics' contact state; ``attrs``: what a recording notes of the episode
        o = self.options
        self.setup = PushSetup(
            robot=self.robot,
            sensor=self.sensor,
            trajectory=self._reference(),
            pivot_finger=g.contact_point(self.reference_location, cfg.facing, cfg.stem.radius),
            facing=cfg.facing,
            finger_length_mm=1000.0 * g.length,
            truth=self.physics.contact_state,
            finger=finger,
            loop="sim",
            attrs={
                "options": o.to_record(),
                "finger": finger.to_dict(),
                "scene_config_kind": o.scene,
                "trajectory": o.trajectory,
                "direction": o.direction,
                "nominal_zone": o.zone,
                "reference_location_mm": self.reference_location_mm,
            },
        )

    @property
    def trajectory(self) -> Trajectory:
        """The reference push."""
        return self.setup.trajectory

    @property
    def pivot_finger(self) -> np.ndarray:
        """The reference contact point (finger frame [m]): the contact line goes through it."""
        return self.setup.pivot_finger

    @property
    def reference_location_mm(self) -> float:
        return 1000.0 * self.reference_location

    @property
    def finger_length_mm(self) -> float:
        return self.setup.finger_length_mm

    def _reference(self) -> Trajectory:
        o = self.options
        common: dict[str, Any] = {"direction": o.direction, "duration": o.duration, "hold": o.hold}
        if o.trajectory == "linear":
            common["distance"] = o.distance
        elif o.trajectory == "planner":
            common["distance"] = o.distance
            common["rng"] = np.random.default_rng(np.random.SeedSequence([o.seed, 7919]))
        else:  # circular: an arc about the main stem's anchor
            common["angle"] = o.angle
            common["pivot"] = self.physics.plant_anchor(0)
        return make_trajectory(o.trajectory, self.physics.ee_pose(), **common)

    @property
    def loop(self) -> PushLoop:
        """The push loop :meth:`step` and :meth:`observe` drive (:class:`~strawpush.task.loop.
        PushLoop`, the one ``run_push`` drives too), made on first use from :attr:`setup` under
        :attr:`delay`; it reads the first image then."""
        if self._loop is None:
            if self.delay.compute_from_timing:
                raise ConfigError(
                    "delay.compute_from_timing needs a timed controller (run_push); a task "
                    "stepped directly (the env) takes a fixed delay.compute_frames",
                    param="delay",
                )
            # the ground truth is read per step (StepResult.contact), not logged
            self._loop = PushLoop(dataclasses.replace(self.setup, truth=None), self.delay)
        return self._loop

    @property
    def k(self) -> int:
        """Commands sent so far."""
        return 0 if self._loop is None else self._loop.k

    def _result(self, sent: np.ndarray) -> StepResult:
        loop = self.loop
        return StepResult(
            loop.frame.image, loop.obs.ee_pose, sent, self.physics.contact_state(), loop.done
        )

    def observe(self) -> StepResult:
        """The current frame (the first one before any :meth:`step`)."""
        return self._result(np.zeros(6))

    def step(self, residual_rate: float = 0.0) -> StepResult:
        """Advance one tactile frame with residual wrist rotation rate ``residual_rate`` [rad/s]."""
        r = float(residual_rate)
        if not np.isfinite(r):
            raise ConfigError(f"residual rotation rate must be finite, got {residual_rate!r}")
        return self._result(self.loop.step(r))

    @property
    def control_dt(self) -> float:
        return 1.0 / C.TACTILE_FPS
