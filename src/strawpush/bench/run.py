"""``strawpush bench``: the paper's Tables I-III in simulation, with tables, CSV, JSON and plots.

Every trial is written as soon as it finishes to ``OUT/trials/<table>_<scene>_<trajectory>_
zone<z>_<controller>_<trial>.json`` (atomically, :func:`run_trials`), so an interrupted
benchmark resumes where it stopped when the same command is run again; a different configuration
in the same folder is refused, and so is a trial file that lacks a key of the record or one of
its metrics (:func:`read_trial`: delete it, or the folder, and rerun). At the end the report is
written (:mod:`strawpush.bench.report`): ``OUT/results.json`` (every trial and the aggregates),
``OUT/trials.csv`` (one row per trial and metric source), ``OUT/table.md`` (mean +- std per case
and controller, like the paper's tables) and ``OUT/plots/<case>.png`` (stem location and residual
rate over time for trial 0 of every controller, like the paper's Figs. 4 and 5).

``delay`` (a profile name, ``"sensing_frames=3,compute_frames=2"`` or a DelayConfig) runs the
trials through the loop delay model; a non-ideal delay is part of the folder's configuration
(``bench_config.json``, ``results.json``), so resuming with another one is refused. d-FPC's
gains must fit its horizon after the delay (:meth:`~strawpush.control.dfpc.DFPCConfig.read_frames`):
checked before the first trial. The privileged controllers (the oracles: sim only) are marked in
every table and file.

Weights trained under another loop delay or finger than the trials run under
(:mod:`strawpush.control.conditions`) are warned of here, once per run, before the trials; the
trials themselves (in worker processes or not) do not repeat it.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from strawpush.bench.experiments import (
    TABLES,
    BenchConfig,
    Case,
    TrialSpec,
    cases_for,
    check_controllers,
    run_trial,
    trial_options,
)
from strawpush.bench.metrics import METRIC_KEYS
from strawpush.bench.report import write_report
from strawpush.control.registry import weights_warner
from strawpush.core.delays import delay_from
from strawpush.core.errors import DatasetError
from strawpush.core.files import make_dir, plain, read_json, write_json_atomic
from strawpush.core.parallel import run_tasks
from strawpush.models.weights import weights_path
from strawpush.sim.camera import camera_from
from strawpush.task.push import TaskOptions

__all__ = [
    "TRIAL_KEYS",
    "TRIAL_REMEDY",
    "bench_config",
    "read_trial",
    "run_bench",
    "run_trials",
    "trial_items",
    "trial_path",
    "warn_conditions",
]

#: what to do about a finished trial's file that cannot be read (a truncated or foreign file)
TRIAL_REMEDY = "delete it and rerun the same command to run that trial again"
#: what every trial record holds; a finished one (not ``failed``) also every metric of
#: :data:`~strawpush.bench.metrics.METRIC_KEYS` under ``gt`` and ``clm``
TRIAL_KEYS = ("table", "case", "scene", "trajectory", "zone", "controller", "trial", "status")
TRIAL_STATUSES = ("ok", "untouched", "failed")


def _lacks(rec: Any) -> str | None:
    """The first thing a trial record lacks (:data:`TRIAL_KEYS`, a known status, a finished
    trial's metrics), in words; None when it holds them all."""
    if not isinstance(rec, dict):
        return "the record (it is not a JSON object)"
    for k in TRIAL_KEYS:
        if k not in rec:
            return k
    if rec["status"] not in TRIAL_STATUSES:
        return f"a known status ({', '.join(TRIAL_STATUSES)}; it says {rec['status']!r})"
    if rec["status"] == "failed":  # no metrics: left out of the means, counted
        return None
    for src in ("gt", "clm"):
        if not isinstance(rec.get(src), dict):
            return src
        for k in METRIC_KEYS:
            if k not in rec[src]:
                return f"{src}.{k}"
    return None


def read_trial(path: Path) -> dict:
    """The record of a finished trial's file, checked: a DatasetError naming the file and the
    first key it lacks (:func:`_lacks`: a file from an older strawpush or another program; no
    trial is aggregated with a metric missing), saying to delete it or the folder and rerun."""
    rec = read_json(path, TRIAL_REMEDY)
    missing = _lacks(rec)
    if missing is not None:
        raise DatasetError(
            f"{path}: the trial record lacks {missing} (written by an older strawpush or "
            f"another program); delete it, or the folder {path.parent.parent}, and rerun the "
            "same command to run the trials again"
        )
    return rec


# --------------------------------------------------------------------------------------------
# the trials of a folder, and the workers that run them (top-level, picklable: run_tasks)
# --------------------------------------------------------------------------------------------
def trial_path(out: Path, spec: TrialSpec) -> Path:
    """The file of one finished trial in the benchmark folder ``out``."""
    c = spec.case
    ctrl = spec.controller.replace(":", "-")  # module:Class names: no ':' in file names
    name = f"{c.table}_{c.scene}_{c.trajectory}_zone{c.zone}_{ctrl}_{spec.trial}.json"
    return out / "trials" / name


def trial_items(
    cases: Sequence[Case], controllers: Sequence[str], trials: int, tables: Sequence[str]
) -> list[TrialSpec]:
    """Every trial to run, once each: Table II's linear pushes are Table I's when both tables
    are asked for."""
    items: dict[TrialSpec, None] = {}
    for c in cases:
        shared = c.table == "II" and c.trajectory == "linear" and "I" in tables
        case = Case("I", c.scene, c.trajectory, c.zone) if shared else c
        for ctrl in controllers:
            for i in range(trials):
                items[TrialSpec(case, ctrl, i)] = None
    return list(items)


_WORKER: dict[str, Any] = {}


def _init_worker(cfgs: list[BenchConfig]) -> None:
    _WORKER.update(cfgs=cfgs)


def _run_one(job: tuple[int, str, TrialSpec]) -> tuple[int, dict]:
    i, out, spec = job
    path = trial_path(Path(out), spec)
    if path.exists():  # idempotent: a retried task returns the finished trial
        return i, read_trial(path)
    rec = run_trial(spec, _WORKER["cfgs"][i])
    write_json_atomic(path, rec)
    return i, rec


def run_trials(
    folders: Sequence[tuple[Path, BenchConfig, Sequence[TrialSpec]]],
    progress: bool = True,
    desc: str = "trials",
    **parallel: Any,
) -> list[list[dict]]:
    """The records of the trials of every ``(folder, config, trials)``, per folder: read from
    the trial's file, or run and written there (resume), all folders' trials in one pool
    (``parallel``: the backend, workers and address of
    :func:`strawpush.core.parallel.run_tasks`). A benchmark is one folder, a sweep one per
    point."""
    records: list[list[dict]] = [[] for _ in folders]
    todo = []
    for i, (out, _, specs) in enumerate(folders):
        for spec in specs:
            path = trial_path(out, spec)
            if path.exists():
                records[i].append(read_trial(path))
            else:
                todo.append((i, str(out), spec))
    done = sum(map(len, records))
    cfgs = [cfg for _, cfg, _ in folders]
    bar = tqdm(total=done + len(todo), initial=done, desc=desc, unit="trial", disable=not progress)
    try:
        for i, rec in run_tasks(
            _run_one, todo, initializer=_init_worker, initargs=(cfgs,), **parallel
        ):
            records[i].append(rec)
            bar.set_postfix_str(f"{rec['case']} {rec['controller']}")
            bar.update()
    finally:
        bar.close()
    return records


# --------------------------------------------------------------------------------------------
# the configuration of a benchmark folder
# --------------------------------------------------------------------------------------------
def _weights_sha(kind: str, spec: str | None) -> str | None:
    """Content hash of the weights a benchmark uses (the shipped file when ``spec`` is None),
    so a resumed benchmark notices new weights behind the same path."""
    p = weights_path(kind, spec)  # what the loaders read
    if not p.is_file():
        return None
    with open(p, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()[:16]


def _dfpc_ident(settings: dict, tfm: str | None) -> dict:
    """d-FPC's settings with the hash of the weights its predictor reads."""
    if settings.get("predictor") == "location":
        return {**settings, "locpred_sha256": _weights_sha("locpred", settings.get("locpred"))}
    return {**settings, "tfm_sha256": _weights_sha("tfm", tfm)}


def _config_id(cfg: BenchConfig) -> dict:
    d = plain(cfg.to_dict())
    d.pop("trials", None)  # more trials may be added to a finished run
    if d.get("variant") is not None:  # the values it resolved to (a changed default is
        d["variant_settings"] = cfg.variant_settings  # another scene)
    finger = d["finger"] = TaskOptions.from_dict(dict(cfg.scene)).finger.to_dict()
    ctrls = d.pop("controllers")
    d["clm_sha256"] = _weights_sha("clm", cfg.clm)
    h = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
    ident_ctrls = {k: (_dfpc_ident(v, cfg.tfm) if k == "dfpc" else v) for k, v in ctrls.items()}
    config = {**d, "finger": finger, "controllers": ctrls}
    return {"config": config, "hash": h, "controllers": ident_ctrls}


def _check_resume(meta: Path, ident: dict) -> dict:
    """The folder's recorded configuration, merged with ``ident``; DatasetError when the
    common settings (seed, weights, scene variation) or a controller's settings differ."""
    if not meta.exists():
        return ident
    old = read_json(meta, "delete it (or use a new output folder) and rerun")
    if old.get("hash") != ident["hash"]:
        raise DatasetError(
            f"{meta.parent} holds a benchmark with another configuration (seed, weights, "
            "scene settings, finger, variant or delay differ); use a new output folder"
        )
    prev = old.get("controllers", {})
    for name, settings in ident["controllers"].items():
        if name in prev and prev[name] != settings:
            raise DatasetError(
                f"{meta.parent} holds {name!r} trials run with another configuration "
                f"({prev[name]} vs {settings}); use a new output folder"
            )
    merged = {**prev, **ident["controllers"]}
    return {**ident, "controllers": merged, "config": {**ident["config"], "controllers": merged}}


# --------------------------------------------------------------------------------------------
# the run
# --------------------------------------------------------------------------------------------
def warn_conditions(cfgs: Sequence[BenchConfig], cases: Sequence[Case]) -> list[str]:
    """Warn (:class:`~strawpush.core.errors.TrainingConditionWarning`) once for each weights'
    training condition that the trials of ``cfgs`` (one benchmark, or a sweep's points: the same
    weights) run outside of: their loop delay, and the finger of their scene; the messages."""
    if not cfgs or not cases:
        return []
    warner = weights_warner(list(cfgs[0].controllers), clm=cfgs[0].clm, tfm=cfgs[0].tfm)
    out: list[str] = []
    for cfg in cfgs:
        out += warner.check(cfg.delay_config, trial_options(cases[0], 0, cfg).finger.to_dict())
    return out


def run_bench(
    out: Path,
    cfg: BenchConfig,
    tables: Sequence[str] = TABLES,
    zones: Sequence[int] = (1, 2, 3),
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    progress: bool = True,
    plots: bool = True,
    quiet: bool = False,
    cases: Sequence[Case] | None = None,
) -> dict:
    """Run (or resume) the benchmark into ``out``; returns the results dict. ``cases``: run
    these instead of every case of ``tables`` and ``zones`` (a sweep's selection)."""
    out = Path(out)
    cases = list(cases) if cases is not None else cases_for(tables, zones)
    make_dir(out, "out")
    ident = _config_id(cfg)
    meta = out / "bench_config.json"
    write_json_atomic(meta, _check_resume(meta, ident))
    items = trial_items(cases, list(cfg.controllers), cfg.trials, tables)
    warn_conditions([cfg], cases)
    (records,) = run_trials(
        [(out, cfg, items)], progress, backend=backend, workers=workers, address=address
    )
    return write_report(out, records, ident["config"], tables, plots=plots, quiet=quiet)


def bench_config(
    controllers: Sequence[str],
    settings: dict[str, Any] | None = None,
    delay: Any = None,
    camera: Any = None,
    **fields: Any,
) -> BenchConfig:
    """The :class:`BenchConfig` of ``controllers`` with their ``settings`` (``CTRL.KEY`` /
    ``scene.KEY`` -> value, as ``bench --set`` reads them with
    :func:`~strawpush.core.config.parse_set`; ``scene.KEY``: a TaskOptions field
    for every trial, e.g. ``membrane_stiffness`` or ``finger`` (``{"dots": "pins"}``)), the
    loop ``delay`` (:func:`~strawpush.core.delays.delay_from`: a profile, fields or a
    DelayConfig), the tactile ``camera`` (:func:`~strawpush.sim.camera.camera_from`) and any
    other BenchConfig ``fields`` (``trials``, ``seed``, ``variant``, ...: their defaults are
    the config's); every controller is built once up front
    (:func:`~strawpush.bench.experiments.check_controllers`)."""
    cfg = BenchConfig(
        controllers={c: {} for c in controllers},
        delay=delay_from(delay),
        camera=camera_from(camera),
        **fields,
    ).with_settings(settings or {})
    check_controllers(cfg)
    return cfg
