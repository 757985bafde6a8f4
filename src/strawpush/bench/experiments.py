"""The paper's experiments in simulation: Tables I-III, open loop vs PD vs d-FPC.

* **Table I** - single stem, linear push (1-DOF along base y), contact zones 1, 2, 3.
* **Table II** - linear vs circular (3-DOF: y, z and the 45-degree wrist turn) pushes, single
  stem, zones 1, 2, 3.
* **Table III** - cluster (five berries), linear and circular pushes, zone 3.

Each case runs ``trials`` seeded trials per controller. Trial ``i`` of a case draws its scene
variation from ``(seed, i)``: the contact offset along the cone axis (+-1 mm), the plant's
position (``jitter`` 2 mm) and the stem stiffness (+-10 %); every controller of a case sees the
same variations. Each trial's metrics (:mod:`strawpush.bench.metrics`) are computed twice: from
the simulator's ground-truth location (``gt``) and from the CLM's estimate on the recorded frames
(``clm``: what the paper could measure on the real robot; the same shipped CLM for every
controller, run after the trial, outside the timed control step).

A trial where the stem is never touched, or whose physics fails, is marked (``status``) and left
out of the means; the table counts them. A trial does not warn that the weights were trained
under other conditions (:class:`~strawpush.core.errors.TrainingConditionWarning`): the run
does, once (:func:`strawpush.bench.run.warn_conditions`), not each of its worker processes.

``BenchConfig.delay`` (a :class:`~strawpush.core.delays.DelayConfig` as a dict; None: ``ideal``)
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

import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from strawpush.bench.metrics import trial_metrics
from strawpush.bench.variants import parse_variant
from strawpush.control.oracle import SimHandle
from strawpush.control.perception import ContactEstimator
from strawpush.control.registry import is_privileged, make_controller
from strawpush.control.runner import run_push
from strawpush.core.config import check_int
from strawpush.core.delays import DelayConfig, delay_from
from strawpush.core.errors import ConfigError, PhysicsError, TrainingConditionWarning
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
    "run_trial",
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


def _table_cases(table: str, zones: Sequence[int]) -> list[Case]:
    if table == "I":
        return [Case("I", "single", "linear", z) for z in zones]
    if table == "II":
        return [Case("II", "single", t, z) for t in ("linear", "circular") for z in zones]
    if table == "III":
        return [Case("III", "cluster", t, 3) for t in ("linear", "circular")]
    raise ConfigError(f"unknown table {table!r}; choose from I, II, III", param="tables")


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
        out += _table_cases(t, zones)
    return out


@dataclass(frozen=True)
class BenchConfig:
    """Controllers (name -> settings), trials per case, seed and weights."""

    controllers: dict[str, dict[str, Any]] = field(
        default_factory=lambda: {"open_loop": {}, "pd": {}, "dfpc": {}}
    )
    trials: int = 5
    seed: int = 0
    clm: str | None = None
    tfm: str | None = None
    offset_mm: float = 1.0
    jitter_m: float = 0.002
    stiffness_spread: float = 0.1
    #: TaskOptions fields set for every trial (e.g. {"membrane_stiffness": 80.0}); a sweep's
    #: scene parameters. ``stem_stiffness`` here is the centre of the +-spread draw.
    scene: dict[str, Any] = field(default_factory=dict)
    #: the loop delay (DelayConfig fields); None: ``ideal`` (and not recorded: the loop as it was)
    delay: dict[str, Any] | None = None
    #: a scene variant (:func:`~strawpush.bench.variants.parse_variant`); None: the nominal scene
    variant: str | None = None
    #: the tactile camera (CameraModel fields, :mod:`strawpush.sim.camera`); None: ``ideal``
    camera: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        check_int("trials", self.trials, 1, MAX_TRIALS)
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
        if self.delay is not None:
            d = delay_from(dict(self.delay))
            object.__setattr__(self, "delay", None if d.is_ideal else d.to_dict())
        if self.camera is not None:
            c = camera_from(dict(self.camera))
            object.__setattr__(self, "camera", None if c.is_ideal else c.to_dict())
        v = parse_variant(self.variant)
        object.__setattr__(self, "variant", None if v is None else v.spec)
        if v is not None:
            try:  # the variant's values in their declared ranges (e.g. berry_mass 5-80 g)
                TaskOptions.from_dict({**self.scene, **v.resolve(self.scene)})
            except ConfigError as e:
                raise ConfigError(f"variant {v.spec!r}: {e}", param="variant") from None

    @property
    def variant_settings(self) -> dict[str, float]:
        """The scene values the variant sets (key -> value; empty for the nominal scene)."""
        v = parse_variant(self.variant)
        return {} if v is None else v.resolve(self.scene)

    @property
    def camera_model(self) -> CameraModel:
        """The tactile camera of every trial (``ideal`` when none is set)."""
        return camera_from(None if self.camera is None else dict(self.camera))

    @property
    def delay_config(self) -> DelayConfig:
        """The loop delay of every trial (``ideal`` when none is set)."""
        return delay_from(None if self.delay is None else dict(self.delay))


@dataclass(frozen=True)
class TrialSpec:
    case: Case
    controller: str
    trial: int


def trial_options(case: Case, trial: int, cfg: BenchConfig):
    """The TaskOptions of trial ``trial`` of ``case`` (identical for every controller)."""
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, trial, 4242]))
    var = cfg.variant_settings
    offset = rng.uniform(-cfg.offset_mm, cfg.offset_mm) / 1000.0
    centre = float(var.get("stem_stiffness", cfg.scene.get("stem_stiffness", StemConfig.stiffness)))
    stiff = centre * (1 + rng.uniform(-cfg.stiffness_spread, cfg.stiffness_spread))
    extra = {k: v for k, v in cfg.scene.items() if k != "stem_stiffness"}
    extra.update({k: v for k, v in var.items() if k not in ("stem_stiffness", "contact_offset")})
    if "contact_offset" in var:  # the variant's offset is the centre of the +-offset_mm draw
        extra["contact_offset"] = float(offset) + var["contact_offset"]
    return TaskOptions.from_dict(
        {
            "trajectory": case.trajectory,
            "scene": case.scene,
            "zone": case.zone,
            "contact_offset": float(offset),
            "jitter": cfg.jitter_m,
            "stem_stiffness": float(stiff),
            "seed": int(rng.integers(0, 2**31 - 1)),
            **extra,
        }
    )


_CONTROLLER_CACHE: dict[tuple, Any] = {}
_ESTIMATOR: dict[Any, Any] = {}


def _controller(name: str, cfg: BenchConfig):
    settings = cfg.controllers.get(name)
    if settings is None:
        raise ConfigError(f"controller {name!r} is not configured in this benchmark")
    key = (name, repr(sorted(settings.items())), cfg.clm, cfg.tfm)
    if key not in _CONTROLLER_CACHE:
        _CONTROLLER_CACHE[key] = make_controller(name, clm=cfg.clm, tfm=cfg.tfm, **settings)
    return _CONTROLLER_CACHE[key]


def _estimator(cfg: BenchConfig):
    if cfg.clm not in _ESTIMATOR:
        _ESTIMATOR[cfg.clm] = ContactEstimator(cfg.clm)
    return _ESTIMATOR[cfg.clm]


def run_trial(spec: TrialSpec, cfg: BenchConfig, threads: int = 1) -> dict[str, Any]:
    """Run one trial; returns its record: spec, status, metrics ``gt`` and ``clm``, series."""
    import torch  # the models' threads: the trial list and configs must not load torch

    torch.set_num_threads(threads)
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
    task = PushTask(options, camera=cfg.camera_model)
    privileged = is_privileged(spec.controller)
    if privileged:  # the oracle rolls this simulation forward (sim only)
        ctrl.attach(SimHandle.from_task(task))
    try:
        delay = None if cfg.delay is None else cfg.delay_config  # None: the ideal loop
        with warnings.catch_warnings():  # the run warned of them once (module docstring)
            warnings.simplefilter("ignore", TrainingConditionWarning)
            log = run_push(task.setup, ctrl, keep_images=True, delay=delay)
    except PhysicsError as e:
        rec.update(status="failed", error=str(e), wall_s=time.perf_counter() - t0)
        return rec
    finally:
        if privileged:
            ctrl.attach(None)
    if cfg.delay is not None:
        rec["delay"] = cfg.delay
    if cfg.camera is not None:
        rec["camera"] = cfg.camera
    if cfg.variant is not None:
        rec["variant"] = cfg.variant
    if privileged:
        rec["privileged"] = True
        rec["rollout_ms_mean"] = ctrl.mean_rollout_ms()
    L = task.finger_length_mm
    gt = np.array([c.location_mm if c.in_contact else np.nan for c in log.truth[1:]])
    est = _estimator(cfg)
    est.set_reference(log.reference_image)
    assert log.tactile is not None and log.reference_image is not None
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
