"""Deep functional predictive control (d-FPC, Nazari et al.).

At every control step the tactile forward model (TFM) is rolled out over the horizon with the
poses the reference push will command next (:func:`~strawpush.control.base.planned_poses`), the
CLM reads the stem location ``s_i`` on each predicted frame, and with the errors
``e_i = (s_ref - s_i) / L`` (normalised by the finger length ``L``; ``e_0`` is the current
frame's) and their steps ``de_i = e_i - e_i-1``

    a_res = -sum_i (kp_i * e_i + kd_i * de_i),    i = 1 .. H          [rad/s]

is added to the reference as a wrist rotation rate about the contact line. ``kp``/``kd`` are
per-horizon-step gains (length H); a zero gain skips nothing in the TFM (the rollout is
autoregressive, in its latent space) but only the frames whose errors enter the sum are
decoded and read by the CLM. Before the
reference location is known (contact seen and settled, as for PD) and while fewer than
``context`` frames are in, the rate is 0.

**Delays.** With a known loop delay ``D = context.delay.total_frames`` (sensing + compute
frames, :class:`~strawpush.core.delays.DelayConfig`), the action decided on the newest frame
takes effect ``D`` frames after it, so the errors are read where it acts: ``e_i`` is the
prediction of frame ``t + D + i`` (and ``e_0`` that of ``t + D``; the current frame's when
``D = 0``). The predicted frames must cover the delay: a delay that pushes the frames the gains
read past the horizon is a ConfigError naming ``delay`` (:meth:`DFPCConfig.read_frames`). With
the ``ideal`` profile (``D = 0``) nothing changes.

**Training conditions.** On :meth:`DFPCController.reset` the weights' ``trained_on`` records
are compared with the push's loop and finger (:mod:`strawpush.control.conditions`: the TFM's
delay and finger, the CLM's finger); a mismatch warns once per controller and condition
(:class:`~strawpush.core.errors.TrainingConditionWarning`). :attr:`DFPCController.trained_on`
holds the records (None: not recorded).

**Runtime.** The TFM and the CLM run as one ONNX Runtime graph per step
(:class:`~strawpush.models.fast_step.OnnxDFPCStep`, ~1.5x faster than PyTorch on one core);
while the controller waits for contact each frame is encoded into the context window once. A
TFM the graph cannot run (more than one ConvLSTM cell, a context below 3 frames) is refused.
With ``tfm`` and ``clm`` a folder of exported ONNX files (``strawpush models export``) the
controller runs the step and the CLM from its ``dfpc_step.onnx`` and ``clm.onnx``
(:meth:`~strawpush.models.fast_step.OnnxDFPCStep.load`) instead of building them; the step
file decodes the frames of one loop delay and horizon, and another is a ConfigError naming
``delay``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from strawpush.control.base import ControlContext, Controller, ControlObservation
from strawpush.control.conditions import ConditionWarner, TrainedModel, trained_model
from strawpush.control.pd import ReferenceTracker
from strawpush.control.perception import ContactEstimator, onnx_file
from strawpush.core.config import Config, setting
from strawpush.core.delays import DelayConfig, delay_from
from strawpush.core.errors import ConfigError
from strawpush.core.trajectories import planned_poses
from strawpush.models.weights import exported

__all__ = ["DFPCConfig", "DFPCController", "context_delay"]


def _gains(name: str, v: Any, horizon: int) -> tuple[float, ...]:
    try:
        g = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a list of {horizon} numbers, got {v!r}") from None
    if len(g) != horizon:
        raise ConfigError(f"{name} must have one gain per horizon step ({horizon}), got {len(g)}")
    if not all(np.isfinite(x) and x >= 0 for x in g):
        raise ConfigError(f"{name} gains must be finite and >= 0, got {v!r}")
    return g


def context_delay(context: ControlContext) -> DelayConfig:
    """The loop delay a controller is told of (``context.delay``; ``ideal`` when none)."""
    return delay_from(getattr(context, "delay", None))


PROFILES = ("uniform", "ramp", "late", "early", "last")


def _profile(name: str, h: int) -> np.ndarray:
    """Weights over the horizon steps 1..h summing to 1."""
    i = np.arange(1, h + 1, dtype=float)
    if name == "uniform":
        w = np.ones(h)
    elif name == "ramp":  # grows with the step
        w = i
    elif name == "late":  # the second half only
        w = (i > h / 2).astype(float)
    elif name == "early":  # the first half only
        w = (i <= max(1, h // 2)).astype(float)
    elif name == "last":
        w = (i == h).astype(float)
    else:
        raise ConfigError(f"unknown gain profile {name!r}; choose from {', '.join(PROFILES)}")
    return w / w.sum()


@dataclass(frozen=True)
class DFPCConfig(Config):
    """Per-horizon-step gains and the reference settling (see the module docstring).

    The field rules are :func:`~strawpush.core.config.setting` calls; ``_check`` adds what they
    cannot say: the gain profile, one gain per horizon step, ``kp_sum`` / ``kd_sum`` spread over
    the horizon."""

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
    profile: str = "uniform"

    def _check(self) -> None:
        w = _profile(self.profile, self.horizon)
        if self.kp_sum is not None:
            object.__setattr__(self, "kp", tuple(self.kp_sum * w))
        if self.kd_sum is not None:
            object.__setattr__(self, "kd", tuple(self.kd_sum * w))
        object.__setattr__(self, "kp", _gains("kp", self.kp, self.horizon))
        object.__setattr__(self, "kd", _gains("kd", self.kd, self.horizon))

    def read_frames(self, shift: int = 0) -> np.ndarray:
        """The predicted frames (0-based horizon steps) d-FPC decodes and reads when its action
        takes effect ``shift`` frames after the newest image: ``e_i`` enters the sum for ``kp_i``
        or ``kd_i`` (frame ``i + shift``), ``e_i-1`` for ``kd_i`` (and ``e_0``, frame ``shift``,
        for ``kd_1`` when ``shift > 0``). A ConfigError naming ``delay`` when they pass the
        horizon."""
        kp, kd = np.asarray(self.kp), np.asarray(self.kd)
        need = (kp != 0) | (kd != 0)
        need_prev = np.zeros_like(need)
        need_prev[:-1] = kd[1:] != 0
        read = np.flatnonzero(need | need_prev) + shift
        if shift > 0 and kd[0] != 0:
            read = np.concatenate([[shift - 1], read])
        if len(read) and read[-1] >= self.horizon:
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


class DFPCController(Controller):
    """d-FPC on a TFM (``tfm``: run folder / checkpoint / loaded model; None = shipped) and a
    CLM (same; or a :class:`ContactEstimator`), or on the files of an exported folder (both
    ``tfm`` and ``clm``; module docstring)."""

    name = "dfpc"
    #: where the models run (module docstring; recorded with each benchmark trial)
    backend = "onnxruntime"

    def __init__(
        self, config: DFPCConfig | None = None, tfm: Any = None, clm: Any = None, **overrides: Any
    ):
        from strawpush.models.checkpoints import load_model  # loads torch
        from strawpush.models.fast_step import supports  # loads torch and onnx

        cfg = config or DFPCConfig()
        if overrides:
            cfg = DFPCConfig(**{**cfg.__dict__, **overrides})
        self.config = cfg
        self.estimator = clm if isinstance(clm, ContactEstimator) else ContactEstimator(clm)
        #: the exported ``dfpc_step.onnx`` the step runs from (None: built from the TFM)
        self.file = onnx_file("tfm", tfm)
        #: the TFM, where it came from and what it was trained under (its net None when the
        #: step runs from a file)
        self.tfm = self._file_tfm() if self.file is not None else load_model("tfm", tfm)
        if self.file is None and self.estimator.net is None:
            raise ConfigError(
                f"d-FPC builds its step from the TFM's and the CLM's weights, and the CLM is the "
                f"exported {self.estimator.source}: give tfm the same folder",
                param="tfm",
            )
        why = None if self.file is not None else supports(self.tfm.net)  # type: ignore[arg-type]
        if why:
            raise ConfigError(
                f"d-FPC runs its TFM as one ONNX Runtime step, and {self.tfm.source} cannot: "
                f"{why}; train a TFM with one cell (hidden=[n]) and a context of 3 or more",
                param="tfm",
            )
        self.tracker = ReferenceTracker(self.estimator, cfg.settle, cfg.ref_frames)
        #: the weights' training conditions, checked against each push's (module docstring)
        self.conditions = ConditionWarner(
            [
                TrainedModel("TFM", self.tfm.source, self.tfm.trained_on),
                trained_model("CLM", self.estimator),
            ]
        )
        self._kp, self._kd = np.asarray(cfg.kp), np.asarray(cfg.kd)
        self.last_prediction_mm = np.full(cfg.horizon, np.nan)
        #: the loop delay [frames] the reads are shifted by, the horizon steps read and the
        #: step graph of each shift (None: no gains, nothing to predict)
        self.shift = -1
        self._steps: dict[int, Any] = {}
        self._set_shift(self._file_delay if self.file is not None else 0)

    def _file_tfm(self) -> Any:
        """The step of :attr:`file` (loaded once; the CLM must be its folder's) and the
        TFM's record."""
        from strawpush.models.checkpoints import LoadedModel  # loads torch
        from strawpush.models.fast_step import OnnxDFPCStep  # loads torch and onnx

        assert self.file is not None
        est = self.estimator.file
        if est is None or est.parent.resolve() != self.file.parent.resolve():
            raise ConfigError(
                f"d-FPC runs its step from {self.file}, which holds its CLM: give clm the same "
                f"folder ({self.file.parent}), not {self.estimator.source}",
                param="clm",
            )
        self._file_step = OnnxDFPCStep.load(self.file)
        entry = exported(self.file)
        self._file_delay = int(entry["metadata"]["delay_frames"])
        rec = entry["weights"]["tfm"]["trained_on"]
        return LoadedModel(None, str(self.file), rec, {})  # type: ignore[arg-type]

    def _set_shift(self, shift: int) -> None:
        """Read the frames where an action decided now takes effect, ``shift`` frames on
        (a ConfigError naming ``delay`` when they pass the horizon)."""
        from strawpush.models.fast_step import OnnxDFPCStep  # loads torch and onnx

        c = self.config
        read = c.read_frames(shift)
        if shift == self.shift:
            return
        if self.file is not None:
            self._check_file(shift, read)
            self._steps[shift] = self._file_step if len(read) else None
        if shift not in self._steps:
            tfm, clm = self.tfm.net, self.estimator.net
            step = OnnxDFPCStep(tfm, clm, read.tolist(), c.horizon) if len(read) else None  # type: ignore[arg-type]
            self._steps[shift] = step
        self._step, self._read, self.shift = self._steps[shift], read, shift

    def _check_file(self, shift: int, read: np.ndarray) -> None:
        step, c = self._file_step, self.config
        if step.horizon != c.horizon or (len(read) and step.read != read.tolist()):
            raise ConfigError(
                f"{self.file} decodes horizon frames {step.read} of {step.horizon} (exported for "
                f"a loop delay of {self._file_delay} frames); d-FPC's gains under this loop "
                f"delay of {shift} frames read {read.tolist()} of {c.horizon}: export the "
                f"models for this loop and these gains (strawpush models export --delay, --set)",
                param="delay",
            )

    @property
    def trained_on(self) -> dict[str, dict | None]:
        """``{"tfm": ..., "clm": ...}``: what the weights were trained under (None: unknown)."""
        return self.conditions.trained_on

    def reset(self, context: ControlContext) -> None:
        super().reset(context)
        self._set_shift(context_delay(context).total_frames)
        self.conditions.check_context(context)
        self.estimator.set_reference(context.reference_image)
        self.tracker.reset()
        if self._step is not None:
            self._step.reset()
            self._step.set_reference(context.reference_image)
        self.last_prediction_mm = np.full(self.config.horizon, np.nan)

    def act(self, obs: ControlObservation) -> float:
        c = self.config
        tr, step, est = self.tracker, self._step, self.estimator
        if step is None:  # no gains: the rate is 0
            tr.update(obs.k, obs.image)
            return 0.0
        s = np.full(c.horizon, np.nan)
        if tr.ready and step.can_step:
            # running: one ONNX Runtime call observes the frame, predicts and reads it and them
            plan = planned_poses(self.context.trajectory, obs.k, obs.commanded_pose, c.horizon)
            mm = step.step(obs.image, obs.ee_pose, plan)
            s0 = tr.update(obs.k, obs.image, location_mm=float(mm[0]))
            s[self._read] = mm[1:]
        else:  # waiting: the frame goes into the window
            step.observe(obs.image, obs.ee_pose)
            s0 = tr.update(obs.k, obs.image)
            if not tr.ready or not step.ready:
                return 0.0
            # the reference was fixed on this frame: its prediction from the window
            plan = planned_poses(self.context.trajectory, obs.k, obs.commanded_pose, c.horizon)
            s[self._read] = step.predict_mm(plan, est.locate_diff_mm, est.reference)
        self.last_prediction_mm = s
        L = self.context.finger_length_mm
        e = (self.tracker.reference_mm - s) / L
        e0 = (self.tracker.reference_mm - s0) / L
        if self.shift:  # e_i: frame t + D + i; e_0: frame t + D
            d = self.shift
            e0, e = e[d - 1], np.concatenate([e[d:], np.full(d, np.nan)])
        e_prev = np.concatenate([[e0], e[:-1]])
        de = e - e_prev
        a = -(np.sum(self._kp * np.nan_to_num(e)) + np.sum(self._kd * np.nan_to_num(de)))
        return float(np.clip(a, -c.max_rate, c.max_rate))

    def estimate_mm(self) -> float:
        return self.tracker.estimate
