"""``strawpush perf``: speed figures of the testbed, measured on this machine.

* tactile image synthesis (frames/s) for a deformed membrane,
* a whole push - physics, IK and a tactile image per 60 Hz frame - as a real-time factor, for the
  single and cluster scenes and the linear and circular references, for each membrane model
  asked for (default both, "pins" and "shear"; the pushes of the models alternate, so their
  ratio holds while the machine's speed drifts; each with the default dots); ``push`` holds the
  default membrane's ("shear") figures, ``membranes`` every model's and ``membrane_ratio`` each
  model's real-time factor over the default's,
* one IK solve and one physics step.

Run it pinned to one core for the "one core" figures: ``taskset -c 0 strawpush perf``.
The issue targets are >= 1000 tactile frames/s and >= 10x real time for a whole push.
"""

from __future__ import annotations

import itertools
import platform
import time
from typing import Any

import mujoco
import numpy as np
from tqdm import tqdm

from strawpush.core.errors import ConfigError
from strawpush.core.parallel import available_cores
from strawpush.scene.config import MEMBRANE_MODELS, MembraneConfig
from strawpush.sim.tactile import TactileRenderer
from strawpush.task.finger import Finger
from strawpush.task.push import PushTask, TaskOptions

__all__ = ["DEFAULT_MEMBRANE", "membrane_list", "run_perf"]

#: The membrane model whose figures are ``push`` (the default one).
DEFAULT_MEMBRANE: str = MembraneConfig.model
_CASES = tuple(itertools.product(("single", "cluster"), ("linear", "circular")))


def membrane_list(s: str) -> tuple[str, ...]:
    """``"pins,shear"`` -> ``("pins", "shear")``: membrane models, each once, in order."""
    names = tuple(dict.fromkeys(n.strip() for n in str(s).split(",") if n.strip()))
    bad = [n for n in names if n not in MEMBRANE_MODELS]
    if not names or bad:
        raise ConfigError(
            f"membranes must be a comma list of {', '.join(MEMBRANE_MODELS)}; got {s!r}",
            param="membranes",
        )
    return names


def _machine() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores_available": available_cores(), "python": platform.python_version()}


def _tactile_fps(frames: int) -> float:
    r = TactileRenderer()
    rng = np.random.default_rng(0)
    travels = [np.clip(rng.normal(0, 5e-4, r.n_markers), 0, 6e-3) for _ in range(16)]
    for q in travels:
        r.render(q)
    t0 = time.perf_counter()
    for i in range(frames):
        r.render(travels[i % len(travels)])
    return frames / (time.perf_counter() - t0)


def _one_push(options: TaskOptions) -> tuple[float, PushTask]:
    """Real-time factor of one whole push (the model is built, and cached, before timing)."""
    task = PushTask(options)
    t0 = time.perf_counter()
    while task.k < task.trajectory.n_steps:
        task.step(0.0)
    return task.physics.time / (time.perf_counter() - t0), task


def _components(task: PushTask) -> dict[str, float]:
    """One IK solve and one physics step [us] on a finished push, its timestep and DOFs."""
    ik = task.robot._ik
    q = task.physics.arm_qpos
    tw = np.array([0.0, 0.03, 0.0, 0.0, 0.0, 0.2])
    t0 = time.perf_counter()
    for _ in range(200):
        ik.solve(q, tw, task.control_dt)  # as SimRobot runs it (the twist checked before)
    ik_us = 1e6 * (time.perf_counter() - t0) / 200
    m, d = task.physics.model, task.physics.data
    t0 = time.perf_counter()
    for _ in range(200):
        mujoco.mj_step(m, d)
    step_us = 1e6 * (time.perf_counter() - t0) / 200
    return {
        "ik_us": ik_us,
        "physics_step_us": step_us,
        "timestep_s": task.physics.timestep,
        "nv": int(m.nv),
    }


def _push_rtf(options: dict[str, TaskOptions], pushes: int) -> dict[str, dict[str, float]]:
    """Figures per membrane model; the models' pushes alternate (their ratio is fair)."""
    rtf: dict[str, list[float]] = {k: [] for k in options}
    last: dict[str, PushTask] = {}
    for _ in range(pushes):
        for k, o in options.items():
            r, last[k] = _one_push(o)
            rtf[k].append(r)
    return {
        k: {
            "realtime_factor_median": float(np.median(rtf[k])),
            "realtime_factor_min": float(np.min(rtf[k])),
            **_components(last[k]),
        }
        for k in options
    }


def run_perf(
    frames: int = 3000, pushes: int = 3, membranes: tuple[str, ...] = MEMBRANE_MODELS
) -> dict[str, Any]:
    """Measure and print; returns the figures."""
    membranes = membrane_list(",".join(membranes))
    out: dict[str, Any] = {"machine": _machine()}
    print(
        f"machine: {out['machine']['cpu']}, {out['machine']['cores_available']} core(s) "
        f"available to this process"
    )
    fps = _tactile_fps(frames)
    out["tactile_fps"] = fps
    print(f"tactile synthesis: {fps:,.0f} frames/s (target >= 1000)")
    by_model: dict[str, dict[str, dict[str, float]]] = {k: {} for k in membranes}
    for scene, traj in tqdm(_CASES, desc="pushes", unit="case"):
        opts = {
            k: TaskOptions(scene=scene, trajectory=traj, finger=Finger(membrane=k))
            for k in membranes
        }
        for k, r in _push_rtf(opts, pushes).items():
            by_model[k][f"{scene}/{traj}"] = r
    out["membranes"] = by_model
    if DEFAULT_MEMBRANE in by_model:
        out["push"] = by_model[DEFAULT_MEMBRANE]
        out["membrane_ratio"] = {
            k: {
                case: r["realtime_factor_median"]
                / by_model[DEFAULT_MEMBRANE][case]["realtime_factor_median"]
                for case, r in figs.items()
            }
            for k, figs in by_model.items()
            if k != DEFAULT_MEMBRANE
        }
    _print_pushes(out)
    return out


def _print_pushes(out: dict[str, Any]) -> None:
    print(
        f"\n{'whole push (physics + IK + 60 Hz images)':<36} {'membrane':>8} {'x real time':>12} "
        f"{'(min)':>7} {'IK [us]':>8} {'step [us]':>10} {'nv':>4}"
    )
    for case in next(iter(out["membranes"].values())):
        for model, figs in out["membranes"].items():
            r = figs[case]
            print(
                f"{case:<36} {model:>8} {r['realtime_factor_median']:>12.1f} "
                f"{r['realtime_factor_min']:>7.1f} {r['ik_us']:>8.0f} "
                f"{r['physics_step_us']:>10.0f} {r['nv']:>4d}"
            )
    for model, ratios in out.get("membrane_ratio", {}).items():
        text = ", ".join(f"{case} {v:.2f}" for case, v in ratios.items())
        print(f"real-time factor {model} / {DEFAULT_MEMBRANE} (pushes alternated): {text}")
    print("target: >= 10x real time on one core (run under `taskset -c 0`)")
