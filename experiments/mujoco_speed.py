"""Speed of the physics under the installed MuJoCo: one physics step and one whole push.

Run it once per MuJoCo version, each in its own venv, pinned to one core, and compare the
figures (alternate the runs, A B A B, so that the machine's drift falls on both alike):

    taskset -c 0 python experiments/mujoco_speed.py step --steps 200000
    taskset -c 0 python experiments/mujoco_speed.py push --pushes 5

``step``: ``mj_step`` of the single-stem scene (as ``PushTask`` builds it), timed twice: with the
arm at its home pose, touching nothing, and from the moment 0.75 s into an open-loop zone-3 push,
the stem pressed on the membrane (the actuators then hold their last targets); prints the mean
time per step [us] of each. ``push``: whole open-loop linear pushes of zone 3 on the single scene
(physics, IK and a tactile image per 60 Hz frame, as ``strawpush perf`` times them); prints the
time per push [s] and the real-time factor. docs/performance.md has the figures.
"""

from __future__ import annotations

import argparse
import time

import mujoco

from strawpush.task.push import PushTask, TaskOptions


def _time_steps(m: mujoco.MjModel, d: mujoco.MjData, n: int) -> float:
    for _ in range(1000):  # warm the caches
        mujoco.mj_step(m, d)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return 1e6 * (time.perf_counter() - t0) / n


def step(n: int) -> None:
    task = PushTask(TaskOptions(scene="single", zone=3))
    m = task.physics.model
    home = mujoco.MjData(m)
    mujoco.mj_copyData(home, m, task.physics.data)  # the arm at home, its targets held
    free = _time_steps(m, home, n)
    while task.k < 45:  # 0.75 s: the stem pressed on the membrane, sliding
        task.step(0.0)
    d = task.physics.data
    ncon = d.ncon
    touching = _time_steps(m, d, n)
    print(
        f"mujoco {mujoco.__version__}: {free:.2f} us per physics step at rest, "
        f"{touching:.2f} us in contact ({ncon} contacts; {n} steps each)"
    )


def push(n: int) -> None:
    times, sim_s = [], 0.0
    for k in range(n):
        task = PushTask(TaskOptions(scene="single", zone=3, seed=k))
        t0 = time.perf_counter()
        while task.k < task.trajectory.n_steps:
            task.step(0.0)
        times.append(time.perf_counter() - t0)
        sim_s = task.trajectory.n_steps * task.control_dt
    mean = sum(times) / len(times)
    print(
        f"mujoco {mujoco.__version__}: {mean:.3f} s per push of {sim_s:.2f} s simulated "
        f"({sim_s / mean:.1f}x real time, {n} pushes)"
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="what", required=True)
    sub.add_parser("step").add_argument("--steps", type=int, default=200_000)
    sub.add_parser("push").add_argument("--pushes", type=int, default=5)
    a = p.parse_args()
    step(a.steps) if a.what == "step" else push(a.pushes)


if __name__ == "__main__":
    main()
