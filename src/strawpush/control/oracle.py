"""Oracle predictors: the d-FPC law on the simulator's true future. **Privileged, sim only.**

How much better d-FPC could do with a perfect predictor is what the oracles measure
(docs/controllers.md). At every control step they copy the simulation (:class:`SimSnapshot`),
push the planned reference twists through the sim robot for the frames the gains read, read the
truth on each and restore the copy, after which the simulation continues bit-identically.
``oracle_dfpc`` reads the **true stem location** of each future frame (its reference the true
location ``settle`` frames after the true first contact, over ``ref_frames`` frames);
``oracle_frames`` renders the **true future tactile frames** and reads them with the CLM, as
d-FPC reads the TFM's. Both apply :func:`~strawpush.control.dfpc.dfpc_rate` with
:class:`DFPCConfig`'s gains. Under a loop delay the action decided now takes effect
``compute_frames`` frames on, and the rollout starts from the simulator's present: the errors
are read ``compute_frames`` further on, and the residuals already decided but not yet applied
are replayed in the rollout (the oracle's horizon is not a model's: no delay is too long).

They need a :class:`SimHandle` (:meth:`OracleController.attach`); without one - a real robot -
they refuse to run. Every table marks them *privileged (sim only)*.
"""

from __future__ import annotations

import copy
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from strawpush.control.base import ControlContext, Controller, ControlObservation
from strawpush.control.dfpc import DFPCConfig, dfpc_rate
from strawpush.control.pd import CLMReader
from strawpush.core.errors import ConfigError, PhysicsError
from strawpush.core.spatial import residual_twist
from strawpush.robots.sim import SimRobot
from strawpush.sim.physics import Physics

__all__ = [
    "OracleController",
    "OracleDFPC",
    "OracleFrames",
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


class OracleController(Controller):
    """The rollout and the d-FPC law shared by the oracles (subclasses read the frames)."""

    privileged = True
    backend = "simulator"

    def __init__(self, config: DFPCConfig | None = None):
        cfg = self.config = config or DFPCConfig()
        self._kp, self._kd = np.asarray(cfg.kp), np.asarray(cfg.kd)
        self._handle: SimHandle | None = None
        self.shift = 0
        self.last_prediction_mm = np.full(cfg.horizon, np.nan)
        #: wall time of each rollout (copy, roll out, restore) [s]
        self.rollout_s: list[float] = []

    def attach(self, handle: SimHandle | None) -> None:
        """The simulator to roll out (None: detach)."""
        self._handle = handle

    def reset(self, context: ControlContext) -> None:
        super().reset(context)
        h = self._handle
        if not isinstance(h, SimHandle) or not isinstance(h.robot, SimRobot):
            raise ConfigError(
                f"{self.name} is privileged (sim only): it rolls the simulator forward, so it "
                "needs a SimHandle of a SimRobot (attach()); it cannot "
                f"run on {'a real robot' if h is None else type(getattr(h, 'robot', h)).__name__}",
                param="controller",
            )
        self.sim = h
        # the robot the loop drives, when run_push says (a delay model's lagged robot around
        # the sim robot): the rollout goes through its actuation too; else the sim robot's
        drv = context.extra.get("robot")
        self._driver = drv if drv is not None and h.robot in _stateful(drv) else h.robot
        self.snapshot = SimSnapshot(h.robot, self._driver)
        self.shift = context.delay.compute_frames
        self._rates: list[float] = []
        self.rollout_s = []
        self.last_prediction_mm = np.full(self.config.horizon, np.nan)

    # --- the rollout ------------------------------------------------------------------------
    def _needed(self) -> int:
        """Frames to roll out: up to the last one a gain reads, ``shift`` frames on."""
        kp, kd = self._kp, self._kd
        used = np.flatnonzero((kp != 0) | (kd != 0))
        return 0 if len(used) == 0 else int(used[-1]) + 1 + self.shift

    def _pending(self, k: int, j: int) -> float:
        """The residual the robot will be sent at step ``k + j``: one decided before step ``k``
        that the compute delay still holds back, else 0 (the plan: zero residual)."""
        i = k + j - self.shift
        return self._rates[i] if 0 <= i < len(self._rates) and i < k else 0.0

    def rollout(self, k: int, read: Callable[[int], float]) -> np.ndarray:
        """The planned twists of steps ``k ..`` pushed through the sim robot; ``read(j)`` after
        frame ``j`` (1-based; ``read(0)`` before the first). Returns the readings (n + 1,), the
        simulation restored. A rollout that blows the physics up reads NaN from there on."""
        n = self._needed()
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

    def law(self, reference_mm: float, s: np.ndarray) -> float:
        """The d-FPC law on the locations ``s`` (frames 0..n of the rollout)."""
        H, D = self.config.horizon, self.shift
        L = self.context.finger_length_mm
        e_all = (reference_mm - s) / L
        e = np.full(H, np.nan)
        m = min(H, len(s) - 1 - D)
        e[:m] = e_all[D + 1 : D + 1 + m]
        self.last_prediction_mm = reference_mm - e * L
        return dfpc_rate(self.config, e, e_all[D])

    def decided(self, a: float) -> float:
        self._rates.append(a)
        return a

    def mean_rollout_ms(self) -> float:
        return 1000.0 * float(np.mean(self.rollout_s)) if self.rollout_s else float("nan")


class OracleDFPC(OracleController):
    """The d-FPC law on the true future stem locations (module docstring)."""

    name = "oracle_dfpc"

    def reset(self, context: ControlContext) -> None:
        super().reset(context)
        self._first: int | None = None
        self._ref: list[float] = []
        self._estimate = float("nan")

    @property
    def reference_mm(self) -> float | None:
        return float(np.mean(self._ref)) if len(self._ref) >= self.config.ref_frames else None

    def _truth(self, j: int = 0) -> float:
        c = self.sim.physics.contact_state()
        return c.location_mm if c.in_contact else float("nan")

    def act(self, obs: ControlObservation) -> float:
        c = self.config
        s0 = self._truth()
        self._estimate = s0
        if self.reference_mm is None:  # the true first contact, settled, averaged
            if self._first is None and np.isfinite(s0):
                self._first = obs.k
            if self._first is not None and obs.k >= self._first + c.settle and np.isfinite(s0):
                self._ref.append(s0)
            return self.decided(0.0)
        ref = self.reference_mm
        return self.decided(self.law(ref, self.rollout(obs.k, self._truth)))

    def estimate_mm(self) -> float:
        return self._estimate


class OracleFrames(OracleController, CLMReader):
    """The d-FPC law on the true future tactile frames, read by the CLM (module docstring)."""

    name = "oracle_frames"

    def __init__(self, config: DFPCConfig | None = None, clm: Any = None):
        super().__init__(config)
        CLMReader.__init__(self, self.config, clm)

    def reset(self, context: ControlContext) -> None:
        super().reset(context)  # the rollout's, then the CLM reader's
        if self.sim.render is None:
            raise ConfigError(
                "oracle_frames renders the true future frames: its SimHandle needs render",
                param="controller",
            )

    def act(self, obs: ControlObservation) -> float:
        tr = self.tracker
        tr.update(obs.k, obs.image)
        if not tr.ready:
            return self.decided(0.0)
        frames: list[np.ndarray] = []
        wanted = self._wanted()
        draw = self.sim.render
        assert draw is not None  # checked in reset(): oracle_frames needs a renderer

        def render(j: int) -> float:
            if j in wanted:
                frames.append(draw(self.sim.physics.pin_travel()))
            return 0.0

        self.rollout(obs.k, render)
        s = np.full(self._needed() + 1, np.nan)
        if frames:
            idx = [j for j in sorted(wanted) if j < len(s)][: len(frames)]
            s[idx] = self.estimator.locate_mm(np.stack(frames))
        return self.decided(self.law(tr.reference_mm, s))

    def _wanted(self) -> set[int]:
        """Rollout frames the law reads: e_i (frame shift + i) and e_0 (frame shift)."""
        kp, kd, D = self._kp, self._kd, self.shift
        used = np.flatnonzero((kp != 0) | (kd != 0)) + 1
        want = {int(i) + D for i in used}
        want |= {int(i) - 1 + D for i in np.flatnonzero(kd != 0) + 1}
        return want
