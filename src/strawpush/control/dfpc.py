"""Deep functional predictive control (d-FPC, Nazari et al.).

At every control step a predictor (:mod:`strawpush.control.predictors`, ``predictor``: the
default ``tfm``, ``location``, ``copy_last``, the privileged ``oracle`` / ``oracle_frames`` or a
user's ``module:Class``, :func:`predictor_class`) gives the stem location ``s_i`` over the horizon
from the past and the poses the reference push will command next
(:func:`~strawpush.core.trajectories.planned_poses`) - by default the tactile forward model
(TFM) rolled out and the CLM reading each predicted frame - and with the errors
``e_i = (s_ref - s_i) / L`` (normalised by the finger length ``L``; ``e_0`` is the current
frame's) and their steps ``de_i = e_i - e_i-1``

    a_res = -sum_i (kp_i * e_i + kd_i * de_i),    i = 1 .. H          [rad/s]

is added to the reference as a wrist rotation rate about the contact line (:func:`dfpc_rate`).
``kp``/``kd`` are per-horizon-step gains (length H); the rollout is autoregressive in the TFM's
latent space, and only the frames whose errors enter the sum are decoded and read by the CLM.
Before the reference location is known (contact seen and settled, as for PD) and while fewer
than ``context`` frames are in, the rate is 0.

**Delays.** With a known loop delay ``D = context.delay.total_frames`` (sensing + compute
frames, :class:`~strawpush.core.delays.DelayConfig`), the action decided on the newest frame
takes effect ``D`` frames after it, so the errors are read where it acts: ``e_i`` is the
prediction of frame ``t + D + i`` (and ``e_0`` that of ``t + D``; the current frame's when
``D = 0``). A delay that pushes the frames the gains read past the horizon is a ConfigError
naming ``delay`` (:meth:`DFPCConfig.read_frames`), except for a predictor of any frame ahead
(the oracles: ``unbounded``).

**Runtime and weights** (the ``tfm`` predictor). The TFM and the CLM run as one ONNX Runtime
graph per step (:class:`~strawpush.models.fast_step.OnnxDFPCStep`; the frames observed while
waiting and the first prediction, too: the TFM runs no other way here); a TFM the graph cannot run
(more than one ConvLSTM cell, a context below 3 frames) is refused. With ``tfm`` and ``clm`` a
folder of exported ONNX files (``strawpush models export``) the step and the CLM run from its
``dfpc_step.onnx`` and ``clm.onnx``, made for one loop delay and horizon (another is a
ConfigError naming ``delay``). On each reset the weights' ``trained_on`` records are compared
with the push's loop and finger (:mod:`strawpush.control.conditions`: the TFM's delay and
finger, the CLM's finger; the location predictor's as the TFM's).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from strawpush.control.base import ControlContext, ControlObservation
from strawpush.control.conditions import ConditionWarner
from strawpush.control.oracle import OracleFrames, OracleLocations, SimHandle
from strawpush.control.pd import CLMReader
from strawpush.control.predictors import CopyLast, LocationPredictor, Predictor, TFMPredictor
from strawpush.core.config import Config, setting
from strawpush.core.errors import ConfigError
from strawpush.core.plugins import checked_class, load_named
from strawpush.core.trajectories import planned_poses

__all__ = [
    "PREDICTORS",
    "PREDICTOR_GROUP",
    "PROFILES",
    "DFPCConfig",
    "DFPCController",
    "dfpc_rate",
    "predictor_class",
]

#: the built-in predictors by ``dfpc.predictor`` name (the oracles privileged: sim only)
PREDICTORS: dict[str, type[Predictor]] = {
    "tfm": TFMPredictor,
    "copy_last": CopyLast,
    "location": LocationPredictor,
    "oracle": OracleLocations,
    "oracle_frames": OracleFrames,
}
#: the entry-point group an installed package registers its predictors under
PREDICTOR_GROUP = "strawpush.predictors"


def predictor_class(name: str) -> type[Predictor]:
    """The predictor class ``dfpc.predictor`` names: a built-in one (:data:`PREDICTORS`), a
    ``module:Class`` or an entry point of :data:`PREDICTOR_GROUP` (a :class:`Predictor`
    subclass, built as ``cls(horizon)``), resolved as controllers are
    (:mod:`strawpush.core.plugins`); else a ConfigError listing what exists."""
    if name in PREDICTORS:
        return PREDICTORS[name]
    obj = load_named(name, "dfpc.predictor", PREDICTOR_GROUP, PREDICTORS, "predictor")
    return checked_class(name, "dfpc.predictor", obj, Predictor)


#: the gain profiles of ``kp_sum`` / ``kd_sum``: weights over the horizon steps ``i`` = 1..h
#: (normalised to sum to 1)
PROFILES = {
    "uniform": lambda i, h: np.ones(h),
    "ramp": lambda i, h: i,  # grows with the step
    "late": lambda i, h: (i > h / 2).astype(float),  # the second half only
    "early": lambda i, h: (i <= max(1, h // 2)).astype(float),  # the first half only
    "last": lambda i, h: (i == h).astype(float),
}


@dataclass(frozen=True)
class DFPCConfig(Config):
    """Per-horizon-step gains and the reference settling (see the module docstring);
    ``_check`` spreads ``kp_sum`` / ``kd_sum`` over the horizon and wants one gain per step."""

    SECTION: ClassVar[str] = "dfpc"

    horizon: int = setting(10, lo=1)
    # tuned defaults (docs/controllers.md): kp = 15, kd = kp / 8 spread over the first half of
    # the horizon after the loop delay (t+D+1 .. t+D+5; the lab loop's D = 4: t+5 .. t+9),
    # the best of kp = 5..30 under the lab loop on the sweep's seeds
    kp: tuple[float, ...] = setting(lo=0.0, factory=lambda: (3.0,) * 5 + (0.0,) * 5)
    kd: tuple[float, ...] = setting(lo=0.0, factory=lambda: (0.375,) * 5 + (0.0,) * 5)
    settle: int = setting(2, lo=0)
    ref_frames: int = setting(4, lo=1)
    max_rate: float = setting(1.0, lo=0.0, hi=10.0, unit="rad/s")
    #: optional shorthand (for sweeps): kp = kp_sum * w, kd = kd_sum * w with the profile's
    #: weights w over the horizon (summing to 1); overrides kp / kd when given
    kp_sum: float | None = setting(None, lo=0.0)
    kd_sum: float | None = setting(None, lo=0.0)
    profile: str = setting("uniform", choices=tuple(PROFILES))
    predictor: str = setting(
        "tfm",
        check=lambda v: predictor_class(v),
        doc=f"what predicts the locations: {', '.join(PREDICTORS)} (control.predictors), a "
        f"module:Class or an entry point of {PREDICTOR_GROUP}",
    )
    separate: bool = setting(
        False,
        doc="read the main stem apart from a second contact (control.perception); the "
        "predictions move by what that changed in the current reading",
    )
    locpred: str | None = setting(
        None, doc="the location predictor's weights: run folder or .pt (null: the shipped)"
    )

    def _check(self) -> None:
        i = np.arange(1, self.horizon + 1, dtype=float)
        w = PROFILES[self.profile](i, self.horizon)
        w = w / w.sum()
        for name in ("kp", "kd"):
            total = getattr(self, f"{name}_sum")
            if total is not None:
                object.__setattr__(self, name, tuple(float(x) for x in total * w))
            n = len(getattr(self, name))
            if n != self.horizon:
                raise ConfigError(
                    f"{name} must have one gain per horizon step ({self.horizon}), got {n}",
                    param=name,
                )

    def read_frames(self, shift: int = 0, bounded: bool = True) -> np.ndarray:
        """The predicted frames (0-based horizon steps) d-FPC decodes and reads when its action
        takes effect ``shift`` frames after the newest image: ``e_i`` enters the sum for ``kp_i``
        or ``kd_i`` (frame ``i + shift``), ``e_i-1`` for ``kd_i`` (and ``e_0``, frame ``shift``,
        for ``kd_1`` when ``shift > 0``). A ConfigError naming ``delay`` when they pass the
        horizon (``bounded``; a predictor of any frame ahead has none)."""
        kp, kd = np.asarray(self.kp), np.asarray(self.kd)
        need = (kp != 0) | (kd != 0)
        need_prev = np.zeros_like(need)
        need_prev[:-1] = kd[1:] != 0
        read = np.flatnonzero(need | need_prev) + shift
        if shift > 0 and kd[0] != 0:
            read = np.concatenate([[shift - 1], read])
        if bounded and len(read) and read[-1] >= self.horizon:
            steps = np.flatnonzero(need) + 1
            raise ConfigError(
                f"a delay longer than d-FPC's horizon: the loop delay of {shift} frames moves the "
                f"frames its gains read (t+{steps[0]}..t+{steps[-1]}) to "
                f"t+{steps[0] + shift}..t+{steps[-1] + shift}, past its horizon of "
                f"{self.horizon} predicted frames; shorten the delay or put the gains on the "
                f"first {max(self.horizon - shift, 0)} horizon steps",
                param="delay",
            )
        return read


def dfpc_rate(config: DFPCConfig, e: np.ndarray, e0: float) -> float:
    """The d-FPC law on the errors ``e`` (e_1 .. e_H; NaN: not read, no term) and ``e_0``:
    ``-sum_i (kp_i e_i + kd_i de_i)`` clipped to ``max_rate``."""
    de = e - np.concatenate([[e0], e[:-1]])
    kp, kd = np.asarray(config.kp), np.asarray(config.kd)
    a = -(np.sum(kp * np.nan_to_num(e)) + np.sum(kd * np.nan_to_num(de)))
    return float(np.clip(a, -config.max_rate, config.max_rate))


class DFPCController(CLMReader):
    """d-FPC on a predictor (``predictor``: a :class:`~strawpush.control.predictors.Predictor`;
    None: the one ``config.predictor`` names, :func:`predictor_class`) and a CLM (run folder /
    checkpoint / loaded model, or a :class:`~strawpush.control.perception.ContactEstimator`).
    The ``tfm`` predictor runs a TFM (``tfm``: run folder / checkpoint / loaded model; None =
    shipped) or the files of an exported folder (both ``tfm`` and ``clm``; module docstring).
    With a privileged predictor (the oracles) it is privileged: :meth:`attach` hands it the
    simulator."""

    name = "dfpc"

    def __init__(
        self,
        config: DFPCConfig | None = None,
        tfm: Any = None,
        clm: Any = None,
        predictor: Predictor | None = None,
    ):
        super().__init__(config or DFPCConfig(), clm)
        c = self.config
        if predictor is None:
            if c.predictor == "tfm":
                predictor = TFMPredictor(c.horizon, tfm, self.estimator)
            elif c.predictor == "location":
                predictor = LocationPredictor(c.horizon, c.locpred)
            else:
                predictor = predictor_class(c.predictor)(c.horizon)
        if predictor.horizon != c.horizon:
            raise ConfigError(
                f"the predictor predicts {predictor.horizon} frames, d-FPC's horizon is "
                f"{c.horizon}",
                param="predictor",
            )
        self.predictor = predictor
        #: the TFM (None: the predictor runs none)
        self.tfm = getattr(predictor, "tfm", None)
        clm_models = self.conditions.models if predictor.reads_clm else []
        self.conditions = ConditionWarner([*predictor.models, *clm_models])
        if not predictor.reads_clm:  # its readings are its own: nothing to read apart
            self.tracker.separate = False
        #: where it runs (recorded with each benchmark trial): the CLM's, or the predictor's
        self.backend = getattr(predictor, "backend", None) or CLMReader.backend
        self.last_prediction_mm = np.full(c.horizon, np.nan)
        #: the loop delay [frames] the reads are shifted by and the horizon steps read
        self.shift = -1
        self._set_shift(getattr(predictor, "file_delay", 0))

    @property
    def privileged(self) -> bool:
        """Whether its predictor reads the simulator's future (sim only)."""
        return self.predictor.privileged

    def attach(self, handle: SimHandle | None) -> None:
        """The simulator a privileged predictor rolls out (None: detach); others read none."""
        getattr(self.predictor, "attach", lambda h: None)(handle)

    def mean_rollout_ms(self) -> float:
        """A privileged predictor's mean rollout time per control step [ms] (NaN: none)."""
        return float(getattr(self.predictor, "mean_rollout_ms", lambda: float("nan"))())

    def _set_shift(self, shift: int) -> None:
        """Read the frames where an action decided now takes effect, ``shift`` frames on (a
        ConfigError naming ``delay`` when they pass the horizon of a bounded predictor)."""
        read = self.config.read_frames(shift, bounded=not self.predictor.unbounded)
        if shift == self.shift:
            return
        self.predictor.prepare(read, shift)
        self._read, self.shift = read, shift

    def reset(self, context: ControlContext) -> None:
        self._set_shift(context.delay.total_frames)
        super().reset(context)
        if len(self._read):
            self.predictor.reset(context, self.estimator)
        self.last_prediction_mm = np.full(self.config.horizon, np.nan)

    def act(self, obs: ControlObservation) -> float:
        a = self._rate(obs)
        self.predictor.decided(a)
        return a

    def _rate(self, obs: ControlObservation) -> float:
        c, tr, p = self.config, self.tracker, self.predictor
        if not len(self._read):  # no gains: the rate is 0
            tr.update(obs.k, obs.image)
            return 0.0
        read = lambda mm: tr.update(obs.k, obs.image, mm)  # noqa: E731 - the predictor's door
        if tr.ready:  # running: the frame observed and the horizon predicted
            plan = planned_poses(self.context.trajectory, obs.k, obs.commanded_pose, c.horizon)
            s0, s = p.step(obs.image, obs.ee_pose, plan, read)
        else:  # waiting: the frame goes into the past
            s0 = p.look(obs.image, obs.ee_pose, read)
            if not tr.ready or not p.ready:
                return 0.0
            # the reference was fixed on this frame: its prediction from the past
            plan = planned_poses(self.context.trajectory, obs.k, obs.commanded_pose, c.horizon)
            s = p.predict_mm(plan)
        if tr.second:  # the predicted frames show the second contact too: the same offset
            s = s + (tr.estimate - tr.raw)
        # the locations of frames t, t+1, ..: the present the reading, or the predictor's own
        s = s if p.includes_present else np.concatenate([[s0], s])
        self.last_prediction_mm = s[1:]
        e = (tr.reference_mm - s) / self.context.finger_length_mm
        # e_i: frame t + D + i; e_0: frame t + D (the present when D = 0)
        d, h = self.shift, c.horizon
        e_h = e[d + 1 : d + 1 + h]
        return dfpc_rate(c, np.concatenate([e_h, np.full(h - len(e_h), np.nan)]), e[d])
