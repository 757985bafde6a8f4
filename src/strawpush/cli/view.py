"""``strawpush view``: the interactive MuJoCo viewer on a push (needs a display)."""

from __future__ import annotations

import argparse
import os
import sys
import time

from strawpush.core.errors import StrawpushError
from strawpush.task.push import PushTask, TaskOptions

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    v = sub.add_parser("view", help="interactive MuJoCo viewer of a push (needs a display)")
    v.add_argument(
        "--scene", choices=["single", "cluster"], default="cluster", help="one stem or the cluster"
    )
    v.add_argument(
        "--zone", type=int, choices=[1, 2, 3], default=3, help="the contact zone of the push"
    )
    v.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if not os.environ.get("DISPLAY") and sys.platform.startswith("linux"):
        raise StrawpushError(
            "`strawpush view` needs a display (DISPLAY is not set); "
            "use `strawpush snapshot` or `strawpush demo` instead"
        )
    import mujoco.viewer  # the GUI viewer (GLFW) is optional: only with a display

    task = PushTask(TaskOptions(scene=args.scene, zone=args.zone))
    with mujoco.viewer.launch_passive(task.physics.model, task.physics.data) as viewer:
        while viewer.is_running() and task.k < task.trajectory.n_steps:
            t0 = time.perf_counter()
            task.step(0.0)
            viewer.sync()
            time.sleep(max(0.0, task.control_dt - (time.perf_counter() - t0)))
    return 0
