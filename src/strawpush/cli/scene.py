"""``strawpush build-assets``, ``snapshot`` and ``view``: the scene's asset file, a rendered
picture of a push (offscreen OpenGL: EGL or OSMesa) and the interactive MuJoCo viewer (needs a
display)."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import cv2
import mujoco

from strawpush.cli.common import bounded_float, bounded_int
from strawpush.core import constants as C
from strawpush.core.errors import ConfigError, StrawpushError
from strawpush.core.files import check_out_file, make_dir
from strawpush.core.gl import require_offscreen_gl
from strawpush.scene.asset import write_default_asset
from strawpush.task.push import PushTask, TaskOptions

__all__ = ["register", "run_build_assets", "run_snapshot", "run_view"]


def register(sub: argparse._SubParsersAction) -> None:
    a = sub.add_parser("build-assets", help="regenerate assets/franka_cluster.xml")
    a.add_argument("--out", type=Path, default=None, help="write here instead of the asset")
    a.set_defaults(handler=run_build_assets)
    s = sub.add_parser("snapshot", help="render the scene to a PNG (needs OpenGL: EGL/OSMesa)")
    s.add_argument("--out", type=Path, default=Path("out/scene.png"), help="PNG to write")
    _add_scene_argument(s)
    s.add_argument(
        "--camera", choices=["overview", "closeup"], default="closeup", help="the scene camera"
    )
    s.add_argument(
        "--time",
        type=bounded_float(0.0, 60.0, "s", "time"),
        default=1.2,
        help="seconds into the push (at most 60)",
    )
    s.add_argument("--width", type=bounded_int(4096, "width"), default=960, help="image width [px]")
    s.add_argument(
        "--height", type=bounded_int(4096, "height"), default=720, help="image height [px]"
    )
    s.set_defaults(handler=run_snapshot)
    v = sub.add_parser("view", help="interactive MuJoCo viewer of a push (needs a display)")
    _add_scene_argument(v)
    v.add_argument(
        "--zone", type=int, choices=[1, 2, 3], default=3, help="the contact zone of the push"
    )
    v.set_defaults(handler=run_view)


def _add_scene_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scene", choices=["single", "cluster"], default="cluster", help="one stem or the cluster"
    )


def run_build_assets(args: argparse.Namespace) -> int:
    check_out_file(args.out, "out")
    path = write_default_asset(args.out or C.DEFAULT_SCENE_XML)
    print(f"wrote {path}")
    return 0


def run_snapshot(args: argparse.Namespace) -> int:
    if args.out.suffix.lower() not in (".png", ".jpg", ".jpeg"):
        raise ConfigError(
            f"out {args.out} must be a .png or .jpg (.jpeg) file, got {args.out.suffix or 'none'}",
            param="out",
        )
    check_out_file(args.out, "out")
    require_offscreen_gl("strawpush snapshot")
    task = PushTask(TaskOptions(scene=args.scene))
    n = min(round(args.time / task.control_dt), task.trajectory.n_steps)
    for _ in range(max(n, 0)):
        task.step(0.0)
    r = mujoco.Renderer(task.physics.model, args.height, args.width)
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = 1  # show the pads and markers too
    r.update_scene(task.physics.data, camera=args.camera, scene_option=opt)
    img = r.render()
    make_dir(args.out.parent, "out")
    if not cv2.imwrite(str(args.out), img[:, :, ::-1]):
        raise StrawpushError(f"could not write {args.out} (a .png or .jpg path?)")
    print(f"wrote {args.out}")
    return 0


def run_view(args: argparse.Namespace) -> int:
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
