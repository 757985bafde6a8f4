"""Why d-FPC loses the cluster's circular push: the loss split by predictor, reference and phase.

    python experiments/cluster_diagnosis.py record OUT [--trials 5] [--seed 31] [--delay lab]
    python experiments/cluster_diagnosis.py report OUT

``record`` runs the Table III trials (cluster, linear and circular, zone 3) exactly as
``strawpush bench --tables III --delay lab --seed 31`` draws them, for open loop, PD, d-FPC on
each predictor (``tfm``, ``copy_last``, ``location``, the privileged ``oracle`` and
``oracle_frames``), d-FPC with ``separate`` on, and PD and d-FPC whose reference, once fixed,
is replaced by the true location of the first frame in contact (``*_trueref``, privileged), and
writes one ``.npz`` per trial (an existing one is kept: a rerun resumes) with what the bench's
trial files do not keep: per frame the controller's reference and estimate, its
decided and applied rate, the true main-stem location and the neighbours' force and location
(the simulator's labels) and d-FPC's predicted locations. ``report`` prints the tables of the
diagnosis (docs/results.md, "Why the targets are missed"):

1. max stem displacement per controller (mean over trials) and its paired difference to PD's
   with the 95 % Student-t interval and the verdict (ahead / behind / tie), as the bench's;
2. the reference each controller fixes minus the true location at that frame, and minus the
   true location of the first contact frame;
3. per phase of the push (thirds of the contact frames) the mean |stem displacement from its
   first-contact location|, the share of frames at the rate limit and the sign changes of the
   rate, PD against d-FPC;
3b. the stem's excursion toward the base and the tip, and from which frame d-FPC is behind PD;
4. the neighbours' contact: frames above 0.3 N, peak force, and the phase in which they press;
5. the controller's reading of the present frame minus the truth, per phase;
6. d-FPC's predicted change of the location over the frames its default gains read (t+D+1 ..
   t+D+5, D the loop delay in frames) against the change its reading then shows;
7. the reading's error against the wrist's residual turn (how far the controller has rotated
   the finger about the contact line).

``--scene single`` records the same draws on the single plant (Tables I and II, zone 3): the
same pushes without neighbours. The findings and the commands are in docs/results.md.

Privileged (oracle) runs read the simulator's future: sim only.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np
from cluster_tables import TABLES  # the report's tables, beside this script

from strawpush.bench.experiments import BenchConfig, Case, trial_options
from strawpush.control.base import run_push
from strawpush.control.oracle import SimHandle
from strawpush.control.registry import is_privileged, make_controller
from strawpush.core.delays import delay_from
from strawpush.core.errors import TrainingConditionWarning
from strawpush.task.push import PushTask

#: label -> (registry name, settings)
CONTROLLERS: dict[str, tuple[str, dict]] = {
    "open_loop": ("open_loop", {}),
    "pd": ("pd", {}),
    "dfpc": ("dfpc", {}),
    "copy_last": ("dfpc", {"predictor": "copy_last"}),
    "location": ("dfpc", {"predictor": "location"}),
    "oracle_frames": ("oracle_frames", {}),
    "oracle": ("oracle_dfpc", {}),
    "dfpc_separate": ("dfpc", {"separate": True}),
    # privileged: the reference replaced by the true first-contact location once it is fixed
    "pd_trueref": ("pd", {}),
    "dfpc_trueref": ("dfpc", {}),
}
TRAJECTORIES = ("linear", "circular")


def record_trial(case: Case, trial: int, label: str, cfg: BenchConfig) -> dict[str, np.ndarray]:
    """One trial of ``case`` under controller ``label``: the per-frame arrays."""
    name, settings = CONTROLLERS[label]
    ctrl = make_controller(name, **settings)
    task = PushTask(trial_options(case, trial, cfg))
    privileged = is_privileged(name) or bool(getattr(ctrl, "privileged", False))
    if privileged:
        ctrl.attach(SimHandle.from_task(task))
    ref, est, pred = [], [], []
    horizon = int(getattr(getattr(ctrl, "config", None), "horizon", 0))
    tracker = getattr(ctrl, "tracker", None)
    true_ref = label.endswith("_trueref")
    first: list[float] = []  # the true location at the first frame in contact
    fixed = [False]

    def on_step(k: int) -> None:
        if true_ref and tracker is not None:
            c = task.robot.physics.contact_state()  # the state after command k, as gt_mm[k]
            if not first and c.in_contact:
                first.append(float(c.location_mm))
            if tracker.ready and not fixed[0]:
                tracker.reference_mm, fixed[0] = first[0], True
        ref.append(np.nan if tracker is None else tracker.reference_mm)
        est.append(ctrl.estimate_mm())
        pred.append(getattr(ctrl, "last_prediction_mm", np.full(horizon, np.nan)))

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TrainingConditionWarning)
            log = run_push(task.setup, ctrl, delay=cfg.delay, on_step=on_step)
    finally:
        if privileged:
            ctrl.attach(None)
    truth = log.truth[1:]  # the state after each command, as the benchmark's gt
    return {
        "gt_mm": np.array([c.location_mm if c.in_contact else np.nan for c in truth]),
        "neighbour_n": np.array([c.other_force for c in truth], float),
        "neighbour_mm": np.array([c.other_location_mm for c in truth], float),
        "rate": np.asarray(log.rate[1:], float),
        "decided": np.asarray(log.decided_rate, float),
        "reference_mm": np.asarray(ref, float),
        "estimate_mm": np.asarray(est, float),
        # d-FPC's predicted locations of frames t+1 .. t+H at step t (NaN: none)
        "prediction_mm": np.asarray(pred, float).reshape(len(est), horizon),
        "max_rate": np.array(float(getattr(getattr(ctrl, "config", None), "max_rate", np.nan))),
    }


def record(
    out: Path, trials: int, seed: int, delay: str, labels: list[str], scene: str = "cluster"
) -> None:
    cfg = BenchConfig(
        controllers={"open_loop": {}}, trials=trials, seed=seed, delay=delay_from(delay)
    )
    out.mkdir(parents=True, exist_ok=True)
    table = "III" if scene == "cluster" else {"linear": "I", "circular": "II"}
    for tr in TRAJECTORIES:
        case = Case(table if isinstance(table, str) else table[tr], scene, tr, 3)
        for label in labels:
            for i in range(trials):
                path = out / f"{scene}_{tr}_{label}_{i}.npz"
                if path.exists():  # resume
                    continue
                arrays = record_trial(case, i, label, cfg)
                tmp = path.with_suffix(".tmp.npz")
                np.savez(tmp, **arrays)
                tmp.replace(path)
                md = np.nanmax(arrays["gt_mm"]) - np.nanmin(arrays["gt_mm"])
                print(f"{scene} {tr} {label} {i}: max displacement {md:.2f} mm", flush=True)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=["record", "report"])
    ap.add_argument("out", type=Path)
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--seed", type=int, default=31)
    ap.add_argument("--delay", default="lab")
    ap.add_argument("--controllers", default=",".join(CONTROLLERS))
    ap.add_argument("--scene", choices=["cluster", "single"], default="cluster")
    a = ap.parse_args(argv)
    labels = a.controllers.split(",")
    if a.what == "record":
        record(a.out, a.trials, a.seed, a.delay, labels, a.scene)
    else:
        warnings.simplefilter("ignore", RuntimeWarning)  # NaN means where nothing presses
        for table in TABLES:
            table(a.out, labels, a.delay)


if __name__ == "__main__":
    main()
