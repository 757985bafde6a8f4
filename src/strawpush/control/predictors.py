"""What d-FPC predicts with: the stem locations [mm] over its horizon from the past and the
planned poses, behind one interface (:class:`Predictor`), chosen by ``dfpc.predictor``
(:func:`strawpush.control.dfpc.predictor_class`):

* ``tfm`` (the default, the paper's): the TFM rolls the frames out in image space and the CLM
  reads them, as one ONNX Runtime graph per step (:class:`TFMPredictor`);
* ``location``: a small MLP in location space on the CLM's readings of the last frames and the
  measured and planned poses (:class:`LocationPredictor`, :mod:`strawpush.models.locpred`);
* ``copy_last``: the newest reading held over the horizon (:class:`CopyLast`);
* ``oracle`` and ``oracle_frames`` (privileged, sim only: :mod:`strawpush.control.oracle`): the
  true future locations, and the true future frames read by the CLM, from a rollout of the
  simulator under the planned twists (the controllers ``oracle_dfpc`` / ``oracle_frames``);
* a user's own: a ``module:Class`` path to a :class:`Predictor` subclass (built as
  ``cls(horizon)``) or an entry point of ``strawpush.predictors``, resolved as controllers are.

Per push :meth:`Predictor.reset`; per frame :meth:`Predictor.observe` (the newest image, its
CLM reading, NaN before contact, and the measured pose) and, once the reference is known,
:meth:`Predictor.predict_mm` on the planned poses. :meth:`Predictor.look` (observe) and
:meth:`Predictor.step` (observe and predict, the TFM in one graph call) may make the frame's
reading themselves; :meth:`Predictor.decided` hears the rate d-FPC chose. A predictor object
also goes to :class:`~strawpush.control.dfpc.DFPCController` as ``predictor=``.
"""

from __future__ import annotations

import abc
from collections import deque
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from strawpush.control.base import ControlContext
from strawpush.control.conditions import TrainedModel
from strawpush.control.perception import ContactEstimator, onnx_file
from strawpush.core.errors import ConfigError
from strawpush.models.weights import exported

__all__ = ["CopyLast", "LocationPredictor", "Predictor", "TFMPredictor"]


class Predictor(abc.ABC):
    """Predicts the stem location [mm] at each of the ``horizon`` next frames."""

    name: ClassVar[str] = "predictor"
    #: reads the simulator's future (sim only): its d-FPC is privileged
    privileged: ClassVar[bool] = False
    #: predicts any frame ahead, not only ``horizon``: no loop delay is too long for it
    unbounded: ClassVar[bool] = False
    #: :meth:`predict_mm` gives the newest frame too (frames t .. t+n, not t+1 .. t+n): e_0
    #: reads it in a loop without delay, instead of the tracker's reading
    includes_present: ClassVar[bool] = False
    #: d-FPC's CLM reads its frames (else the CLM's training conditions are not compared)
    reads_clm: ClassVar[bool] = True

    def __init__(self, horizon: int):
        self.horizon = int(horizon)
        #: the learned models it runs besides the CLM (compared with the push's loop)
        self.models: list[TrainedModel] = []

    def prepare(self, read: np.ndarray, shift: int) -> None:
        """The 0-based horizon steps d-FPC reads under a loop delay of ``shift`` frames (on
        construction and on each reset); the others may stay NaN."""
        self.read, self.shift = read, int(shift)

    @abc.abstractmethod
    def reset(self, context: ControlContext, estimator: ContactEstimator) -> None:
        """A new push (the estimator's reference set): forget the past."""

    @abc.abstractmethod
    def observe(self, image: np.ndarray, ee_pose: np.ndarray, reading_mm: float) -> None:
        """The newest frame, its CLM reading [mm] (NaN before contact) and measured pose."""

    @property
    @abc.abstractmethod
    def ready(self) -> bool:
        """Enough of the past observed to predict."""

    @abc.abstractmethod
    def predict_mm(self, plan: np.ndarray) -> np.ndarray:
        """(horizon,) locations [mm] of the next frames given the planned poses (horizon, 6)."""

    def look(self, image: np.ndarray, ee_pose: np.ndarray, read: Callable) -> float:
        """Observe the newest frame; its reading (``read(None)``: the tracker's CLM call;
        ``read(mm)`` passes a reading made here: the tracker's result either way)."""
        s0 = read(None)
        self.observe(image, ee_pose, s0)
        return s0

    def step(
        self, image: np.ndarray, ee_pose: np.ndarray, plan: np.ndarray, read: Callable
    ) -> tuple[float, np.ndarray]:
        """Observe the newest frame and predict: its reading (:meth:`look`) and the prediction
        (NaN: not ready)."""
        s0 = self.look(image, ee_pose, read)
        return s0, self.predict_mm(plan) if self.ready else np.full(self.horizon, np.nan)

    def decided(self, rate: float) -> None:  # noqa: B027 - an optional hook, a no-op here
        """The rate [rad/s] d-FPC decided on this frame (ignored here; the oracles replay those
        a compute delay still holds back)."""


class CopyLast(Predictor):
    """The newest reading held over the horizon (the predictor that knows nothing)."""

    name = "copy_last"

    def reset(self, context: ControlContext, estimator: ContactEstimator) -> None:
        self.last = float("nan")

    def observe(self, image: np.ndarray, ee_pose: np.ndarray, reading_mm: float) -> None:
        self.last = float(reading_mm)

    @property
    def ready(self) -> bool:
        return bool(np.isfinite(self.last))

    def predict_mm(self, plan: np.ndarray) -> np.ndarray:
        return np.full(self.horizon, self.last)


class LocationPredictor(Predictor):
    """The learned location predictor (``weights``: run folder / ``.pt``; None the shipped
    one), run in numpy: a few dense layers on the last ``context`` readings and poses."""

    name = "location"

    def __init__(self, horizon: int, weights: Any = None):
        from strawpush.models.checkpoints import load_model  # loads torch
        from strawpush.models.locpred import features, numpy_mlp  # loads torch

        super().__init__(horizon)
        m = load_model("locpred", weights)
        net: Any = m.net
        if net.horizon != self.horizon:
            raise ConfigError(
                f"the location predictor {m.source} predicts {net.horizon} frames, d-FPC's "
                f"horizon is {self.horizon}: train one for this horizon (--set horizon=...)",
                param="predictor",
            )
        self.context = int(net.context)
        self._run, self._features = numpy_mlp(net), features
        self.models = [TrainedModel("location predictor", m.source, m.trained_on)]
        self.source = m.source

    def reset(self, context: ControlContext, estimator: ContactEstimator) -> None:
        self._loc: deque[float] = deque(maxlen=self.context)
        self._pose: deque[np.ndarray] = deque(maxlen=self.context)

    def observe(self, image: np.ndarray, ee_pose: np.ndarray, reading_mm: float) -> None:
        self._loc.append(float(reading_mm))
        self._pose.append(np.asarray(ee_pose, dtype=float))

    @property
    def ready(self) -> bool:
        return len(self._loc) == self.context and bool(np.isfinite(self._loc).all())

    def predict_mm(self, plan: np.ndarray) -> np.ndarray:
        loc = np.asarray(self._loc)
        x = self._features(loc, np.asarray(self._pose), np.asarray(plan, dtype=float))
        return loc[-1] + self._run(x)


class TFMPredictor(Predictor):
    """The TFM + CLM (image space) as one ONNX Runtime step graph per loop delay, built from
    the weights or read from an exported folder (:mod:`strawpush.control.dfpc`)."""

    name = "tfm"

    def __init__(self, horizon: int, tfm: Any, estimator: ContactEstimator):
        from strawpush.models.checkpoints import LoadedModel, load_model  # loads torch
        from strawpush.models.fast_step import OnnxDFPCStep, supports  # loads torch and onnx

        super().__init__(horizon)
        self.estimator = estimator
        #: the exported ``dfpc_step.onnx`` the step runs from (None: built from the TFM)
        self.file = onnx_file("tfm", tfm)
        self._file_step: OnnxDFPCStep | None = None
        self.file_delay = 0
        if self.file is not None:
            est = estimator.file
            if est is None or est.parent.resolve() != self.file.parent.resolve():
                raise ConfigError(
                    f"d-FPC runs its step from {self.file}, which holds its CLM: give clm the "
                    f"same folder ({self.file.parent}), not {estimator.source}",
                    param="clm",
                )
            self._file_step = OnnxDFPCStep.load(self.file)
            entry = exported(self.file)
            self.file_delay = int(entry["metadata"]["delay_frames"])
            rec = entry["weights"]["tfm"]["trained_on"]
            #: the TFM, where it came from and what it was trained under (its net None when
            #: the step runs from a file)
            self.tfm = LoadedModel(None, str(self.file), rec, {})  # type: ignore[arg-type]
        else:
            self.tfm = load_model("tfm", tfm)
            if estimator.net is None:
                raise ConfigError(
                    f"d-FPC builds its step from the TFM's and the CLM's weights, and the CLM "
                    f"is the exported {estimator.source}: give tfm the same folder",
                    param="tfm",
                )
            why = supports(self.tfm.net)  # type: ignore[arg-type]
            if why:
                raise ConfigError(
                    f"d-FPC runs its TFM as one ONNX Runtime step, and {self.tfm.source} "
                    f"cannot: {why}; train a TFM with one cell (hidden=[n]) and a context of 3 "
                    "or more",
                    param="tfm",
                )
        self.models = [TrainedModel("TFM", self.tfm.source, self.tfm.trained_on)]
        self._steps: dict[int, Any] = {}

    def prepare(self, read: np.ndarray, shift: int) -> None:
        """The step graph of this loop delay (a ConfigError naming ``delay`` when a step read
        from a file decodes other frames)."""
        from strawpush.models.fast_step import OnnxDFPCStep  # loads torch and onnx

        fs, h = self._file_step, self.horizon
        if fs is not None and (fs.horizon != h or (len(read) and fs.read != read.tolist())):
            raise ConfigError(
                f"{self.file} decodes horizon frames {fs.read} of {fs.horizon} (exported for "
                f"a loop delay of {self.file_delay} frames); d-FPC's gains under this loop "
                f"delay of {shift} frames read {read.tolist()} of {h}: export the "
                f"models for this loop and these gains (strawpush models export --delay, --set)",
                param="delay",
            )
        if shift not in self._steps:
            if not len(read):
                self._steps[shift] = None
            elif fs is not None:
                self._steps[shift] = fs
            else:
                tfm, clm = self.tfm.net, self.estimator.net
                self._steps[shift] = OnnxDFPCStep(tfm, clm, read.tolist(), h)  # type: ignore[arg-type]
        self._step, self.read = self._steps[shift], read

    def reset(self, context: ControlContext, estimator: ContactEstimator) -> None:
        if self._step is not None:
            self._step.reset()
            self._step.set_reference(context.reference_image)

    def observe(self, image: np.ndarray, ee_pose: np.ndarray, reading_mm: float) -> None:
        self._step.observe(image, ee_pose)

    @property
    def ready(self) -> bool:
        return bool(self._step.ready)

    def predict_mm(self, plan: np.ndarray) -> np.ndarray:
        s = np.full(self.horizon, np.nan)
        s[self.read] = self._step.predict_mm(plan)
        return s

    def step(
        self, image: np.ndarray, ee_pose: np.ndarray, plan: np.ndarray, read: Callable
    ) -> tuple[float, np.ndarray]:
        """One ONNX Runtime call observes the frame, predicts, and reads it and them."""
        if not self._step.can_step:
            return super().step(image, ee_pose, plan, read)
        mm = self._step.step(image, ee_pose, plan)
        s = np.full(self.horizon, np.nan)
        s[self.read] = mm[1:]
        return read(float(mm[0])), s
