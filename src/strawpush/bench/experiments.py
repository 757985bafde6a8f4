"""The paper's experiments in simulation: Tables I-III, open loop vs PD vs d-FPC.

* **Table I** - single stem, linear push (1-DOF along base y), contact zones 1, 2, 3.
* **Table II** - linear vs circular (3-DOF: y, z and the 45-degree wrist turn) pushes, single
  stem, zones 1, 2, 3.
* **Table III** - cluster (five berries), linear and circular pushes, zone 3.

Each case runs ``trials`` seeded trials per controller. Trial ``i`` of a case draws its scene
variation from ``(seed, i)`` (:meth:`strawpush.core.trials.TrialDraw.draw`, which ``record --robot
sim`` episode ``i`` draws too): the contact offset along the cone axis (+-1 mm), the plant's
position (``jitter`` 2 mm) and the stem stiffness (+-10 %); every controller of a case sees the
same variations. Each trial's metrics (:mod:`strawpush.bench.metrics`) are computed twice: from
the simulator's ground-truth location (``gt``) and from the CLM's estimate on the recorded frames
(``clm``: what the paper could measure on the real robot; the same shipped CLM for every
controller, run after the trial, outside the timed control step).

A trial where the stem is never touched, or whose physics fails, is marked (``status``) and left
out of the means; the table counts them. A trial does not warn that the weights were trained
under other conditions (:class:`~strawpush.core.errors.TrainingConditionWarning`): the run
does, once (:func:`strawpush.bench.run.warn_conditions`), not each of its worker processes.

``BenchConfig.delay`` (a :class:`~strawpush.core.delays.DelayConfig`; None: ``ideal``)
runs every trial through the loop delay model (``run_push(..., delay=...)``); a trial record
names it (``delay``) when it is not ideal. The privileged controllers
(:data:`~strawpush.control.registry.PRIVILEGED`, the oracles) get the simulator through
:class:`~strawpush.control.oracle.SimHandle` here, the sim trial, and nowhere else; their records
carry ``privileged: true`` and the oracle's mean rollout time per control step.

``BenchConfig.variant`` (:mod:`strawpush.bench.variants`: ``stem_soft``,
``stem_stiffness=x0.5,berry_mass=0.04`` ...; None: the nominal scene) sets scene keys over
``scene`` for every trial: ``stem_stiffness`` and ``contact_offset`` as the centres of the
per-trial variation, the others as they are; a trial record names it (``variant``).
"""

from __future__ import annotations

import functools
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from strawpush.bench.metrics import trial_metrics
from strawpush.bench.variants import parse_variant
from strawpush.control.base import run_push
from strawpush.control.dfpc import DFPCController
from strawpush.control.oracle import SimHandle
from strawpush.control.perception import ContactEstimator
from strawpush.control.registry import controller_entry, is_privileged, make_controller
from strawpush.core.config import setting
from strawpush.core.delays import DelayConfig, delay_from
from strawpush.core.errors import ConfigError, PhysicsError, TrainingConditionWarning
from strawpush.core.trials import TrialDraw
from strawpush.scene.config import StemConfig
from strawpush.sim.camera import CameraModel, camera_from
from strawpush.task.push import PushTask, TaskOptions

__all__ = [
    "MAX_TRIALS",
    "TABLES",
    "BenchConfig",
    "Case",
    "TrialSpec",
    "cases_for",
    "check_controllers",
    "controller_list",
    "run_trial",
    "table_list",
    "trial_options",
]


@dataclass(frozen=True)
class Case:
    table: str
    scene: str
    trajectory: str
    zone: int

    @property
    def key(self) -> str:
        return f"{self.table}/{self.scene}/{self.trajectory}/zone{self.zone}"


TABLES = ("I", "II", "III")
#: the most seeded trials per case and controller (every trial's file is looked for up front)
MAX_TRIALS = 10_000


def cases_for(tables: Sequence[str], zones: Sequence[int] = (1, 2, 3)) -> list[Case]:
    """The cases of the given tables (Table II's linear rows are Table I's pushes again)."""
    for z in zones:
        if z not in (1, 2, 3):
            raise ConfigError(f"zones must be 1, 2 or 3, got {z!r}", param="zones")
    out: list[Case] = []
    for t in tables:
        if t == "I":
            out += [Case("I", "single", "linear", z) for z in zones]
        elif t == "II":
            out += [Case("II", "single", tr, z) for tr in ("linear", "circular") for z in zones]
        elif t == "III":
            out += [Case("III", "cluster", tr, 3) for tr in ("linear", "circular")]
        else:
            raise ConfigError(f"unknown table {t!r}; choose from I, II, III", param="tables")
    return out


def table_list(s: str) -> list[str]:
    """``"I,II"`` -> ``["I", "II"]``; ConfigError unless a non-empty comma list of I, II, III."""
    ts = [x.strip().upper() for x in s.split(",") if x.strip()]
    if not ts or any(t not in TABLES for t in ts):
        raise ConfigError(f"tables must be a comma list of I, II, III; got {s!r}", param="tables")
    return ts


def controller_list(s: str) -> list[str]:
    """``"open_loop,pd,my_lab.ctrl:Mine"`` -> the names, each once; ConfigError for an empty
    list or a name :func:`~strawpush.control.registry.controller_entry` cannot resolve."""
    names = list(dict.fromkeys(x.strip() for x in s.split(",") if x.strip()))
    if not names:
        raise ConfigError(
            f"controllers must be a comma list of names; got {s!r}", param="controllers"
        )
    for n in names:
        controller_entry(n)
    return names


@dataclass(frozen=True)
class BenchConfig(TrialDraw):
    """Controllers (name -> settings), trials per case, the trials' draw (seed and spreads,
    :class:`~strawpush.core.trials.TrialDraw`), weights and every trial's scene, loop and
    camera; checked on construction (the registry resolves every controller name)."""

    SECTION: ClassVar[str] = "bench"

    #: name -> settings (fields of its config class); a name the registry resolves
    controllers: dict[str, dict[str, Any]] = field(
        default_factory=lambda: {"open_loop": {}, "pd": {}, "dfpc": {}}
    )
    trials: int = setting(5, lo=1, hi=MAX_TRIALS, doc="seeded trials per case")
    clm: str | None = setting(None, doc="CLM run folder or .pt (null: the shipped weights)")
    tfm: str | None = setting(None, doc="TFM run folder or .pt (null: the shipped weights)")
    #: TaskOptions fields set for every trial (e.g. {"membrane_stiffness": 80.0}); a sweep's
    #: scene parameters. ``stem_stiffness`` here is the centre of the +-spread draw.
    scene: dict[str, Any] = field(default_factory=dict)
    #: the loop delay; None (or an ideal one): ``ideal``, and not recorded (the loop as it was)
    delay: DelayConfig | None = None
    variant: str | None = setting(
        None,
        doc="scene variant: a name (stem_soft, stem_stiff, berry_40g, membrane_soft, "
        "membrane_stiff, contact_tip) or settings, e.g. stem_stiffness=x0.5,berry_mass=0.04,"
        "contact_offset=+0.003 (xF: a factor on the default, +D: a shift; null: nominal)",
    )
    #: the tactile camera (:mod:`strawpush.sim.camera`); None (or an ideal one): ``ideal``
    camera: CameraModel | None = None

    def _check(self) -> None:
        for name, settings in self.controllers.items():
            controller_entry(name)  # a built-in, registered, module:Class or entry-point name
            if not isinstance(settings, dict):
                raise ConfigError(
                    f"bench.controllers.{name} must be a table of settings, got {settings!r}",
                    param="controllers",
                )
        allowed = set(TaskOptions.field_names()) - {"trajectory", "scene", "zone", "seed"}
        bad = sorted(set(self.scene) - allowed)
        if bad:
            raise ConfigError(
                f"unknown scene settings {bad}; allowed: {sorted(allowed)}", param="scene"
            )
        try:  # the values in their declared ranges, before any trial allocates anything
            TaskOptions.from_dict(dict(self.scene))
        except ConfigError as e:
            raise ConfigError(f"scene settings: {e}", param="scene") from None
        if self.delay is not None and self.delay.is_ideal:
            object.__setattr__(self, "delay", None)
        if self.camera is not None and self.camera.is_ideal:
            object.__setattr__(self, "camera", None)
        v = parse_variant(self.variant)
        object.__setattr__(self, "variant", None if v is None else v.spec)
        if v is not None:
            try:  # the variant's values in their declared ranges (e.g. berry_mass 5-80 g)
                TaskOptions.from_dict({**self.scene, **v.resolve(self.scene)})
            except ConfigError as e:
                raise ConfigError(f"variant {v.spec!r}: {e}", param="variant") from None

    def with_settings(self, values: dict[str, Any]) -> BenchConfig:
        """A copy with ``CTRL.KEY`` / ``scene.KEY`` values set (``pd.kp``, ``scene.hold``): the
        one reading of such names (``bench --set``, a sweep's points)."""
        ctrls = {k: dict(v) for k, v in self.controllers.items()}
        scene = dict(self.scene)
        for name, v in values.items():
            head, _, key = name.partition(".")
            if not key or (head != "scene" and head not in ctrls):
                raise ConfigError(
                    f"setting {name!r} names neither scene nor a controller of this run "
                    f"({', '.join(ctrls)}); give scene.KEY or CTRL.KEY",
                    param="settings",
                )
            (scene if head == "scene" else ctrls[head])[key] = v
        return self.replace(controllers=ctrls, scene=scene)

    @property
    def variant_settings(self) -> dict[str, float]:
        """The scene values the variant sets (key -> value; empty for the nominal scene)."""
        v = parse_variant(self.variant)
        return {} if v is None else v.resolve(self.scene)

    @property
    def delay_config(self) -> DelayConfig:
        """The loop delay of every trial (``ideal`` when none is set)."""
        return delay_from(self.delay)


def check_controllers(cfg: BenchConfig) -> None:
    """Build every controller of ``cfg`` once (cached for the trials of this process), so that
    a bad setting, missing weights or gains past d-FPC's horizon under the delay fail before
    the first trial."""
    for name in cfg.controllers:
        ctrl = _controller(name, cfg)
        if isinstance(ctrl, DFPCController):  # (an oracle predictor has no horizon to pass)
            ctrl.config.read_frames(cfg.delay_config.total_frames, not ctrl.predictor.unbounded)


@dataclass(frozen=True)
class TrialSpec:
    case: Case
    controller: str
    trial: int


def trial_options(case: Case, trial: int, cfg: BenchConfig):
    """The TaskOptions of trial ``trial`` of ``case`` (identical for every controller)."""
    var = cfg.variant_settings
    centre = float(var.get("stem_stiffness", cfg.scene.get("stem_stiffness", StemConfig.stiffness)))
    draw = cfg.draw(trial, centre)
    extra = {k: v for k, v in cfg.scene.items() if k != "stem_stiffness"}
    extra.update({k: v for k, v in var.items() if k not in ("stem_stiffness", "contact_offset")})
    if "contact_offset" in var:  # the variant's offset is the centre of the +-offset_mm draw
        extra["contact_offset"] = draw["contact_offset"] + var["contact_offset"]
    return TaskOptions.from_dict(
        {
            "trajectory": case.trajectory,
            "scene": case.scene,
            "zone": case.zone,
            "contact_offset": draw["contact_offset"],
            "jitter": cfg.jitter_m,
            "stem_stiffness": draw["stem_stiffness"],
            "seed": draw["seed"],
            **extra,
        }
    )


_CONTROLLER_CACHE: dict[tuple, Any] = {}


def _controller(name: str, cfg: BenchConfig):
    settings = cfg.controllers.get(name)
    if settings is None:
        raise ConfigError(f"controller {name!r} is not configured in this benchmark")
    key = (name, repr(sorted(settings.items())), cfg.clm, cfg.tfm)
    if key not in _CONTROLLER_CACHE:
        _CONTROLLER_CACHE[key] = make_controller(name, clm=cfg.clm, tfm=cfg.tfm, **settings)
    return _CONTROLLER_CACHE[key]


@functools.cache
def _estimator(clm: str | None) -> ContactEstimator:
    return ContactEstimator(clm)


def run_trial(spec: TrialSpec, cfg: BenchConfig) -> dict[str, Any]:
    """Run one trial, its models on one torch thread; returns its record: spec, status,
    metrics ``gt`` and ``clm``, series."""
    import torch  # the models' threads: the trial list and configs must not load torch

    torch.set_num_threads(1)
    options = trial_options(spec.case, spec.trial, cfg)
    rec: dict[str, Any] = {
        "table": spec.case.table,
        "case": spec.case.key,
        "scene": spec.case.scene,
        "trajectory": spec.case.trajectory,
        "zone": spec.case.zone,
        "controller": spec.controller,
        "trial": spec.trial,
        "options": {k: v for k, v in options.to_record().items() if v is not None},
    }
    ctrl = _controller(spec.controller, cfg)
    t0 = time.perf_counter()
    task = PushTask(options, camera=camera_from(cfg.camera))
    privileged = is_privileged(spec.controller) or bool(getattr(ctrl, "privileged", False))
    if privileged:  # the oracle rolls this simulation forward (sim only)
        ctrl.attach(SimHandle.from_task(task))
    try:
        with warnings.catch_warnings():  # the run warned of them once (module docstring)
            warnings.simplefilter("ignore", TrainingConditionWarning)
            log = run_push(task.setup, ctrl, keep_images=True, delay=cfg.delay)  # None: ideal
    except PhysicsError as e:
        rec.update(status="failed", error=str(e), wall_s=time.perf_counter() - t0)
        return rec
    finally:
        if privileged:
            ctrl.attach(None)
    if cfg.delay is not None:
        rec["delay"] = cfg.delay.to_dict()
    if not task.camera.is_ideal:  # the camera asked for, or the finger unit's own
        rec["camera"] = task.camera.to_dict()
    if cfg.variant is not None:
        rec["variant"] = cfg.variant
    if privileged:
        rec["privileged"] = True
        rec["rollout_ms_mean"] = ctrl.mean_rollout_ms()
    L = task.finger_length_mm
    gt = np.array([c.location_mm if c.in_contact else np.nan for c in log.truth[1:]])
    assert log.tactile is not None and log.reference_image is not None
    est = _estimator(cfg.clm)
    est.set_reference(log.reference_image)
    frames = log.tactile[1:]
    touched = np.array([est.in_contact(f) for f in frames])
    clm = np.full(len(frames), np.nan)
    if touched.any():
        clm[touched] = est.locate_mm(frames[touched])
    rate = log.rate[1:]
    rec["status"] = "ok" if np.isfinite(gt).any() else "untouched"
    rec["gt"] = trial_metrics(gt, rate, log.compute_s, L)
    rec["clm"] = trial_metrics(clm, rate, log.compute_s, L)
    rec["reference_mm"] = task.reference_location_mm
    rec["finger_length_mm"] = L
    # where the models ran: the compute times depend on it (torch | onnxruntime; none for OL)
    rec["backend"] = getattr(ctrl, "backend", None)
    rec["wall_s"] = time.perf_counter() - t0
    rec["series"] = {
        "t": log.timestamp[1:].tolist(),
        "gt_mm": [None if not np.isfinite(x) else float(x) for x in gt],
        "clm_mm": [None if not np.isfinite(x) else float(x) for x in clm],
        "rate": rate.tolist(),
    }
    return rec
