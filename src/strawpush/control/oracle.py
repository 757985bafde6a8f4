"""Oracle predictors: d-FPC on the simulator's true future. **Privileged, sim only.**

How much better d-FPC could do with a perfect predictor is what the oracles measure
(docs/controllers.md). They are :class:`~strawpush.control.predictors.Predictor` s of d-FPC
(``dfpc.predictor``), and the controllers ``oracle_dfpc`` and ``oracle_frames`` are d-FPC with
them (:mod:`strawpush.control.registry`): the same gains, reference tracking, law and delay
handling. At every control step they copy the simulation (:class:`SimSnapshot`), push the
planned reference twists through the sim robot for the frames d-FPC reads, read the truth on
each and restore the copy, after which the simulation continues bit-identically.
``oracle`` (:class:`OracleLocations`) reads the **true stem location** of each future frame,
and of the present, so that d-FPC's reference too is the true location ``settle`` frames after
the true first contact, over ``ref_frames`` frames; ``oracle_frames`` (:class:`OracleFrames`)
renders the **true future tactile frames** and reads them with the CLM, as d-FPC reads the
TFM's. The newest image shows the membrane ``sensing_frames`` before the simulator's present
and an action decided now takes effect ``compute_frames`` after it: the rollout starts from the
present, the residuals already decided but not yet applied are replayed in it, and the frames
d-FPC reads (``t + D + i``, ``D`` the loop delay) are taken from it; the oracle's horizon is not
a model's: no delay is too long (``unbounded``).

They need a :class:`SimHandle` (``attach``, through
:meth:`~strawpush.control.dfpc.DFPCController.attach`); without one - a real robot - they refuse
to run. Every table marks them *privileged (sim only)*.
"""

from __future__ import annotations

import copy
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import mujoco
import numpy as np

from strawpush.control.base import ControlContext
from strawpush.control.perception import ContactEstimator
from strawpush.control.predictors import Predictor
from strawpush.core.errors import ConfigError, PhysicsError
from strawpush.core.spatial import residual_twist
from strawpush.robots.sim import SimRobot
from strawpush.sim.physics import Physics

__all__ = [
    "OracleFrames",
    "OracleLocations",
    "OraclePredictor",
    "SimHandle",
    "SimSnapshot",
]

_PLAIN = (np.ndarray, float, int, bool, str, tuple, list, dict, deque, type(None))


@dataclass
class SimHandle:
    """What an oracle needs of the simulator: the sim robot (and its physics), the contact line
    (``pivot_finger``, ``facing``) and, for ``oracle_frames``, a renderer of pin travels."""

    robot: SimRobot
    pivot_finger: np.ndarray
    facing: int = 1
    render: Callable[[np.ndarray], np.ndarray] | None = None

    @property
    def physics(self) -> Physics:
        return self.robot.physics

    @classmethod
    def from_task(cls, task: Any) -> SimHandle:
        """The handle of a :class:`~strawpush.task.push.PushTask`: renders without noise,
        through the sensor's camera when it has one (its optics and codec, not its noise:
        :meth:`~strawpush.sim.camera.TactileCamera.expected`)."""
        renderer, cam = task.sensor.renderer, task.sensor.camera

        def render(travel: np.ndarray) -> np.ndarray:
            img = renderer.render(travel, rng=None)
            return img if cam is None else cam.expected(img)

        return cls(
            task.robot,
            np.asarray(task.pivot_finger, dtype=float),
            int(task.scene_config.facing),
            render,
        )


def _stateful(robot: Any) -> list[Any]:
    """``robot`` and what it wraps (``inner``, ``actuation``: a delay model's lagged robot)."""
    out: list[Any] = []
    todo = [robot]
    while todo:
        o = todo.pop()
        if o is None or any(o is x for x in out):
            continue
        out.append(o)
        todo += [vars(o).get(a) for a in ("inner", "actuation") if hasattr(o, "__dict__")]
    return out


class SimSnapshot:
    """A copy of the simulation that :meth:`restore` puts back exactly: the whole ``MjData``
    (``mj_copyData``: a superset of ``mj_getState(mjSTATE_FULLPHYSICS)`` with the actuator
    targets, the solver's warm start and the derived quantities the next reads see) and the
    plain attributes of the robot and what it wraps (arrays, numbers, containers: the IK's joint
    command ``_q_cmd``, an actuation lag's state; a random generator's state in place)."""

    def __init__(self, robot: SimRobot, driver: Any = None):
        self.physics = robot.physics
        self._objects = _stateful(driver if driver is not None else robot)
        self._data = mujoco.MjData(robot.physics.model)
        self._saved: list[tuple[Any, dict[str, Any], dict[str, Any]]] = []

    def save(self) -> None:
        p = self.physics
        mujoco.mj_copyData(self._data, p.model, p.data)
        self._saved = []
        for o in self._objects:
            attrs = vars(o).items()
            plain = {k: copy.deepcopy(v) for k, v in attrs if isinstance(v, _PLAIN)}
            rngs = {
                k: copy.deepcopy(v.bit_generator.state)
                for k, v in attrs
                if isinstance(v, np.random.Generator)
            }
            self._saved.append((o, plain, rngs))

    def restore(self) -> None:
        p = self.physics
        mujoco.mj_copyData(p.data, p.model, self._data)
        for o, plain, rngs in self._saved:
            for k, v in plain.items():
                setattr(o, k, copy.deepcopy(v))
            for k, state in rngs.items():
                getattr(o, k).bit_generator.state = copy.deepcopy(state)


class OraclePredictor(Predictor):
    """The rollout shared by the oracle predictors (subclasses read its frames).

    :meth:`predict_mm` gives frames ``t .. t+n`` (``includes_present``), ``t`` the newest
    image's: the rollout starts from the simulator's present, ``sensing_frames`` after it, and
    reads the frames d-FPC reads (``read``, and the present in a loop without delay)."""

    privileged = True
    unbounded = True
    includes_present = True
    #: where it runs (recorded with each benchmark trial)
    backend: ClassVar[str] = "simulator"

    def __init__(self, horizon: int):
        super().__init__(horizon)
        self._handle: SimHandle | None = None
        #: wall time of each rollout (copy, roll out, restore) [s]
        self.rollout_s: list[float] = []

    def attach(self, handle: SimHandle | None) -> None:
        """The simulator to roll out (None: detach)."""
        self._handle = handle

    def reset(self, context: ControlContext, estimator: ContactEstimator) -> None:
        h = self._handle
        if not isinstance(h, SimHandle) or not isinstance(h.robot, SimRobot):
            raise ConfigError(
                f"the {self.name} predictor is privileged (sim only): it rolls the simulator "
                "forward, so it needs a SimHandle of a SimRobot (attach()); it cannot run on "
                f"{'a real robot' if h is None else type(getattr(h, 'robot', h)).__name__}",
                param="controller",
            )
        self.sim, self.context, self.estimator = h, context, estimator
        # the robot the loop drives, when run_push says (a delay model's lagged robot around
        # the sim robot): the rollout goes through its actuation too; else the sim robot's
        drv = context.extra.get("robot")
        self._driver = drv if drv is not None and h.robot in _stateful(drv) else h.robot
        self.snapshot = SimSnapshot(h.robot, self._driver)
        self.sensing = context.delay.sensing_frames
        self.compute = context.delay.compute_frames
        #: the rollout frames read (0: the present, ``sensing`` frames after the newest image)
        frames = {int(m) + 1 - self.sensing for m in self.read}
        if not self.shift:  # e_0: the present, read from the simulator too
            frames.add(0)
        self.frames = sorted(frames)
        self._rates: list[float] = []
        self.rollout_s = []

    def observe(self, image: np.ndarray, ee_pose: np.ndarray, reading_mm: float) -> None:
        pass  # no past: it reads the simulator

    def decided(self, rate: float) -> None:
        self._rates.append(rate)

    def _pending(self, k: int, j: int) -> float:
        """The residual the robot will be sent at step ``k + j``: one decided before step ``k``
        that the compute delay still holds back, else 0 (the plan: zero residual)."""
        i = k + j - self.compute
        return self._rates[i] if 0 <= i < len(self._rates) and i < k else 0.0

    def rollout(self, read: Callable[[int], float]) -> np.ndarray:
        """The planned twists from this step (``k``: the rates decided since reset) pushed
        through the sim robot; ``read(j)`` after frame ``j`` (1-based; ``read(0)`` before the
        first). Returns the readings (n + 1,), the simulation restored. A rollout that blows
        the physics up reads NaN from there on."""
        k, n = len(self._rates), self.frames[-1] if self.frames else 0
        out = np.full(n + 1, np.nan)
        h, traj = self.sim, self.context.trajectory
        t0 = time.perf_counter()
        self.snapshot.save()
        try:
            out[0] = read(0)
            for j in range(n):
                step = k + j
                tw = traj.twist[step] if step < traj.n_steps else np.zeros(6)
                a = self._pending(k, j)
                if a:
                    tw = tw + residual_twist(a, h.physics.ee_pose(), h.pivot_finger, h.facing)
                self._driver.send_action(tw)
                out[j + 1] = read(j + 1)
        except PhysicsError:
            pass
        finally:
            self.snapshot.restore()
        self.rollout_s.append(time.perf_counter() - t0)
        return out

    def frames_mm(self, out: np.ndarray) -> np.ndarray:
        """Rollout readings (:meth:`rollout`) as frames ``t ..`` of the newest image."""
        s = np.full(max(self.horizon, int(self.read[-1]) + 1) + 1, np.nan)
        s[self.sensing : self.sensing + len(out)] = out[: len(s) - self.sensing]
        return s

    def mean_rollout_ms(self) -> float:
        return 1000.0 * float(np.mean(self.rollout_s)) if self.rollout_s else float("nan")


class OracleLocations(OraclePredictor):
    """The true future stem locations (``oracle``; module docstring). Its readings are the
    truth too, so d-FPC's contact and reference are the true ones; it predicts on the steps
    after the reference is fixed (:meth:`step`), not from the past on the frame that fixes it."""

    name = "oracle"
    reads_clm = False

    def _truth(self, j: int = 0) -> float:
        c = self.sim.physics.contact_state()
        return c.location_mm if c.in_contact else float("nan")

    def look(self, image: np.ndarray, ee_pose: np.ndarray, read: Callable) -> float:
        return read(self._truth())

    @property
    def ready(self) -> bool:
        return False  # on the frame that fixes the reference: no prediction (class docstring)

    def predict_mm(self, plan: np.ndarray) -> np.ndarray:
        return self.frames_mm(self.rollout(self._truth))

    def step(
        self, image: np.ndarray, ee_pose: np.ndarray, plan: np.ndarray, read: Callable
    ) -> tuple[float, np.ndarray]:
        return self.look(image, ee_pose, read), self.predict_mm(plan)


class OracleFrames(OraclePredictor):
    """The true future tactile frames read by the CLM (``oracle_frames``; module docstring)."""

    name = "oracle_frames"

    def reset(self, context: ControlContext, estimator: ContactEstimator) -> None:
        super().reset(context, estimator)
        if self.sim.render is None:
            raise ConfigError(
                "oracle_frames renders the true future frames: its SimHandle needs render",
                param="controller",
            )

    @property
    def ready(self) -> bool:
        return True

    def predict_mm(self, plan: np.ndarray) -> np.ndarray:
        frames: list[np.ndarray] = []
        wanted = set(self.frames)
        draw = self.sim.render
        assert draw is not None  # checked in reset(): oracle_frames needs a renderer

        def render(j: int) -> float:
            if j in wanted:
                frames.append(draw(self.sim.physics.pin_travel()))
            return 0.0

        s = np.full(len(self.rollout(render)), np.nan)
        if frames:
            idx = [j for j in self.frames if j < len(s)][: len(frames)]
            s[idx] = self.estimator.locate_mm(np.stack(frames))
        return self.frames_mm(s)
