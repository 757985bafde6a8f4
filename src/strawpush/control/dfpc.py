"""Deep functional predictive control (d-FPC, Nazari et al.).

At every control step the tactile forward model (TFM) is rolled out over the horizon with the
poses the reference push will command next (:func:`~strawpush.core.trajectories.planned_poses`),
the CLM reads the stem location ``s_i`` on each predicted frame, and with the errors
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
naming ``delay`` (:meth:`DFPCConfig.read_frames`).

**Runtime and weights.** The TFM and the CLM run as one ONNX Runtime graph per step
(:class:`~strawpush.models.fast_step.OnnxDFPCStep`); a TFM the graph cannot run (more than one
ConvLSTM cell, a context below 3 frames) is refused. With ``tfm`` and ``clm`` a folder of
exported ONNX files (``strawpush models export``) the step and the CLM run from its
``dfpc_step.onnx`` and ``clm.onnx``, made for one loop delay and horizon (another is a
ConfigError naming ``delay``). On each reset the weights' ``trained_on`` records are compared
with the push's loop and finger (:mod:`strawpush.control.conditions`: the TFM's delay and
finger, the CLM's finger).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from strawpush.control.base import ControlContext, ControlObservation
from strawpush.control.conditions import ConditionWarner, TrainedModel
from strawpush.control.pd import CLMReader
from strawpush.control.perception import onnx_file
from strawpush.core.config import Config, setting
from strawpush.core.errors import ConfigError
from strawpush.core.trajectories import planned_poses
from strawpush.models.weights import exported

__all__ = ["PROFILES", "DFPCConfig", "DFPCController", "dfpc_rate"]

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


def dfpc_rate(config: DFPCConfig, e: np.ndarray, e0: float) -> float:
    """The d-FPC law on the errors ``e`` (e_1 .. e_H; NaN: not read, no term) and ``e_0``:
    ``-sum_i (kp_i e_i + kd_i de_i)`` clipped to ``max_rate``."""
    de = e - np.concatenate([[e0], e[:-1]])
    kp, kd = np.asarray(config.kp), np.asarray(config.kd)
    a = -(np.sum(kp * np.nan_to_num(e)) + np.sum(kd * np.nan_to_num(de)))
    return float(np.clip(a, -config.max_rate, config.max_rate))


class DFPCController(CLMReader):
    """d-FPC on a TFM (``tfm``: run folder / checkpoint / loaded model; None = shipped) and a
    CLM (the same, or a :class:`~strawpush.control.perception.ContactEstimator`), or on the
    files of an exported folder (both ``tfm`` and ``clm``; module docstring)."""

    name = "dfpc"

    def __init__(self, config: DFPCConfig | None = None, tfm: Any = None, clm: Any = None):
        from strawpush.models.checkpoints import LoadedModel, load_model  # loads torch
        from strawpush.models.fast_step import OnnxDFPCStep, supports  # loads torch and onnx

        super().__init__(config or DFPCConfig(), clm)
        #: the exported ``dfpc_step.onnx`` the step runs from (None: built from the TFM)
        self.file = onnx_file("tfm", tfm)
        self._file_step: OnnxDFPCStep | None = None
        if self.file is not None:
            est = self.estimator.file
            if est is None or est.parent.resolve() != self.file.parent.resolve():
                raise ConfigError(
                    f"d-FPC runs its step from {self.file}, which holds its CLM: give clm the "
                    f"same folder ({self.file.parent}), not {self.estimator.source}",
                    param="clm",
                )
            self._file_step = OnnxDFPCStep.load(self.file)
            entry = exported(self.file)
            self._file_delay = int(entry["metadata"]["delay_frames"])
            rec = entry["weights"]["tfm"]["trained_on"]
            #: the TFM, where it came from and what it was trained under (its net None when
            #: the step runs from a file)
            self.tfm = LoadedModel(None, str(self.file), rec, {})  # type: ignore[arg-type]
        else:
            self.tfm = load_model("tfm", tfm)
            if self.estimator.net is None:
                raise ConfigError(
                    f"d-FPC builds its step from the TFM's and the CLM's weights, and the CLM "
                    f"is the exported {self.estimator.source}: give tfm the same folder",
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
        tfm_model = TrainedModel("TFM", self.tfm.source, self.tfm.trained_on)
        self.conditions = ConditionWarner([tfm_model, *self.conditions.models])
        self.last_prediction_mm = np.full(self.config.horizon, np.nan)
        #: the loop delay [frames] the reads are shifted by, the horizon steps read and the
        #: step graph of each shift (None: no gains, nothing to predict)
        self.shift = -1
        self._steps: dict[int, Any] = {}
        self._set_shift(self._file_delay if self.file is not None else 0)

    def _set_shift(self, shift: int) -> None:
        """Read the frames where an action decided now takes effect, ``shift`` frames on (a
        ConfigError naming ``delay`` when they pass the horizon, or when a step read from a
        file decodes others)."""
        from strawpush.models.fast_step import OnnxDFPCStep  # loads torch and onnx

        c = self.config
        read = c.read_frames(shift)
        if shift == self.shift:
            return
        fs = self._file_step
        if fs is not None and (fs.horizon != c.horizon or (len(read) and fs.read != read.tolist())):
            raise ConfigError(
                f"{self.file} decodes horizon frames {fs.read} of {fs.horizon} (exported for "
                f"a loop delay of {self._file_delay} frames); d-FPC's gains under this loop "
                f"delay of {shift} frames read {read.tolist()} of {c.horizon}: export the "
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
                self._steps[shift] = OnnxDFPCStep(tfm, clm, read.tolist(), c.horizon)  # type: ignore[arg-type]
        self._step, self._read, self.shift = self._steps[shift], read, shift

    def reset(self, context: ControlContext) -> None:
        self._set_shift(context.delay.total_frames)
        super().reset(context)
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
        e = (tr.reference_mm - s) / L
        e0 = (tr.reference_mm - s0) / L
        if self.shift:  # e_i: frame t + D + i; e_0: frame t + D
            d = self.shift
            e0, e = e[d - 1], np.concatenate([e[d:], np.full(d, np.nan)])
        return dfpc_rate(c, e, e0)
