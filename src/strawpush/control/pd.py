"""PD tactile servoing on the CLM's current location estimate (the paper's baseline).

``e_t = (s_ref - s_t) / L`` (the location error normalised by the finger length ``L``, as the
authors' labels are), ``de_t = e_t - e_t-1`` per frame, and the residual rate

    a_t = -(kp * e_t + kd * de_t)            [rad/s]

A stem sliding toward the tip (``s`` grows) gives ``e < 0`` and a positive rate, which turns the
tip toward the stem and pushes the contact back. ``s_ref`` is the mean CLM estimate over
``ref_frames`` frames starting ``settle`` frames after contact is first seen (the first frames of
a contact barely deform the membrane and are read poorly); the rate is 0 until then. The
authors' gains are ``kp = 10``, ``kd = kp / 8``; the tuned defaults and how they were found are in
docs/controllers.md.

Every controller that reads the CLM (PD, d-FPC, ``oracle_frames``) is a :class:`CLMReader`: on
each reset it compares the CLM's ``trained_on`` finger with the push's
(:mod:`strawpush.control.conditions`; the CLM reads each frame on its own, so its training
loop's delay is not compared) and warns once per controller and finger.

On a steady contact the CLM's estimate moves by about 0.1 mm from frame to frame
(docs/results.md); a derivative term turns that into rate noise.
:class:`AlphaBeta` (``smooth_alpha`` / ``smooth_beta``) is the constant-velocity alpha-beta filter
(a steady-state Kalman filter for a location moving at a slowly changing rate): per frame it
predicts ``x + v``, then corrects the location by ``alpha`` and the rate by ``beta`` times the
innovation ``z - (x + v)``. It follows a constant rate with no steady lag, unlike a moving
average. ``alpha = 1, beta = 0`` passes the readings through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from strawpush.control.base import ControlContext, Controller, ControlObservation
from strawpush.control.conditions import ConditionWarner, TrainedModel
from strawpush.control.perception import ContactEstimator
from strawpush.core.config import Config, setting
from strawpush.core.errors import ConfigError

__all__ = ["AlphaBeta", "CLMReader", "PDConfig", "PDController", "ReferenceTracker"]


@dataclass(frozen=True)
class PDConfig(Config):
    """Gains [rad/s per unit of normalised location error] and the reference settling."""

    SECTION: ClassVar[str] = "pd"

    kp: float = setting(10.0, lo=0.0)
    kd: float = setting(10.0 / 8.0, lo=0.0)
    settle: int = setting(2, lo=0)
    ref_frames: int = setting(4, lo=1)
    max_rate: float = setting(1.0, lo=0.0, hi=10.0, unit="rad/s")  # |a| clip
    smooth_alpha: float = setting(
        1.0, lo=0.0, hi=1.0, doc="alpha-beta filter on the CLM reading: location gain (1: off)"
    )
    smooth_beta: float = setting(
        0.0, lo=0.0, hi=2.0, doc="alpha-beta filter on the CLM reading: rate gain (0: off)"
    )
    separate: bool = setting(
        False, doc="read the main stem apart from a second contact (control.perception)"
    )


class AlphaBeta:
    """Alpha-beta filter on one reading per frame; NaN (no contact) restarts it.

    Stable for ``0 < alpha <= 1`` and ``0 <= beta < 4 - 2 alpha``; ``beta <= alpha**2 / (2 -
    alpha)`` (the critically damped choice) avoids overshoot.
    """

    def __init__(self, alpha: float, beta: float):
        if not (0.0 < alpha <= 1.0 and 0.0 <= beta < 4.0 - 2.0 * alpha):
            raise ConfigError(
                f"alpha-beta filter: need 0 < alpha <= 1 and 0 <= beta < 4 - 2 alpha (stable), "
                f"got alpha {alpha}, beta {beta}"
            )
        self.alpha, self.beta = float(alpha), float(beta)
        self.reset()

    def reset(self) -> None:
        #: the filtered location and its rate per frame (NaN / 0 before the first reading)
        self.x, self.v = math.nan, 0.0

    def update(self, z: float) -> float:
        """Feed one reading; the filtered location (NaN, and a restart, when ``z`` is NaN)."""
        if not math.isfinite(z):
            self.reset()
        elif not math.isfinite(self.x):
            self.x, self.v = float(z), 0.0
        else:
            pred = self.x + self.v
            r = z - pred
            self.x, self.v = pred + self.alpha * r, self.v + self.beta * r
        return self.x


class ReferenceTracker:
    """Contact detection and the reference location from the CLM estimates:
    :meth:`update` returns the current estimate [mm] (NaN before contact) and sets
    :attr:`reference_mm` once ``ref_frames`` settled estimates are in. With a ``smoother``
    (:class:`AlphaBeta`) the estimate is its output."""

    def __init__(
        self, estimator: ContactEstimator, settle: int, ref_frames: int, separate: bool = False
    ):
        self.estimator, self.settle, self.ref_frames = estimator, settle, ref_frames
        self.smoother: AlphaBeta | None = None
        #: read the main stem apart from a second contact (ContactEstimator.separate)
        self.separate = separate
        self.reset()

    def reset(self) -> None:
        if self.smoother is not None:
            self.smoother.reset()
        self.contact_k: int | None = None
        self._ref: list[float] = []
        self.reference_mm = float("nan")
        self.estimate = float("nan")
        #: the last frame's CLM reading of the whole image [mm], and whether a second contact
        #: was read apart from it (``separate``)
        self.raw, self.second = float("nan"), False
        self._main = float("nan")

    @property
    def ready(self) -> bool:
        return np.isfinite(self.reference_mm)

    def update(self, k: int, image: np.ndarray, location_mm: float | None = None) -> float:
        """Feed frame ``k``; ``location_mm`` skips the CLM call when the caller has it (and
        before contact stands for the image too: contact is seen when it is finite, NaN none).
        Only finite estimates enter the reference."""
        if self.contact_k is None:
            seen = np.isfinite(location_mm) if location_mm is not None else None
            if not (self.estimator.in_contact(image) if seen is None else seen):
                self.estimate = float("nan")
                return self.estimate
            self.contact_k = k
        est = self.estimator
        # the frame's difference image, made once for the CLM and the separation
        d = est.diff(image) if location_mm is None or self.separate else None
        s = float(est.locate_diff_mm(d)[0]) if location_mm is None else float(location_mm)
        self.raw, self.second = s, False
        if self.separate and d is not None:
            apart = est.separate(d, self._main)
            if apart is not None:
                s, self.second = apart, True
            self._main = s
        if self.smoother is not None:
            s = self.smoother.update(s)
        self.estimate = s
        if not self.ready and k - self.contact_k >= self.settle and np.isfinite(s):
            self._ref.append(s)
            if len(self._ref) >= self.ref_frames:
                self.reference_mm = float(np.mean(self._ref))
        return s


class CLMReader(Controller):
    """A controller that reads the CLM on each frame: its :class:`ContactEstimator` (``clm``:
    weights, a loaded CLM or an estimator), its :class:`ReferenceTracker` (``config``'s
    ``settle`` and ``ref_frames``) and the check of its weights' training conditions."""

    #: where the CLM runs (recorded with each benchmark trial)
    backend = "onnxruntime"

    def __init__(self, config: Any, clm: Any):
        self.config = config
        self.estimator = clm if isinstance(clm, ContactEstimator) else ContactEstimator(clm)
        self.tracker = ReferenceTracker(
            self.estimator, config.settle, config.ref_frames, bool(config.separate)
        )
        est = self.estimator
        self.conditions = ConditionWarner([TrainedModel("CLM", est.source, est.trained_on)])

    def reset(self, context: ControlContext) -> None:
        super().reset(context)
        self.conditions.check(context.delay, context.finger, context.loop)
        self.estimator.set_reference(context.reference_image)
        self.tracker.reset()

    def estimate_mm(self) -> float:
        return self.tracker.estimate


class PDController(CLMReader):
    """``a = -(kp e + kd de)`` on the CLM's estimate of the current frame."""

    name = "pd"

    def __init__(self, config: PDConfig | None = None, clm: Any = None):
        super().__init__(config or PDConfig(), clm)
        c = self.config
        if (c.smooth_alpha, c.smooth_beta) != (1.0, 0.0):  # (1, 0) passes readings through
            self.tracker.smoother = AlphaBeta(c.smooth_alpha, c.smooth_beta)
        self._prev_e: float | None = None

    def reset(self, context: ControlContext) -> None:
        super().reset(context)
        self._prev_e = None

    def act(self, obs: ControlObservation) -> float:
        s = self.tracker.update(obs.k, obs.image)
        if not self.tracker.ready:
            return 0.0
        e = (self.tracker.reference_mm - s) / self.context.finger_length_mm
        de = 0.0 if self._prev_e is None else e - self._prev_e
        self._prev_e = e
        c = self.config
        return float(np.clip(-(c.kp * e + c.kd * de), -c.max_rate, c.max_rate))
