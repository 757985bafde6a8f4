"""``strawpush snapshot``: render the scene to a PNG (offscreen OpenGL: EGL or OSMesa)."""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import mujoco

from strawpush.cli.common import bounded_float, bounded_int
from strawpush.core.errors import ConfigError, StrawpushError
from strawpush.core.files import check_out_file, make_dir
from strawpush.core.gl import require_offscreen_gl
from strawpush.task.push import PushTask, TaskOptions

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser("snapshot", help="render the scene to a PNG (needs OpenGL: EGL/OSMesa)")
    s.add_argument("--out", type=Path, default=Path("out/scene.png"), help="PNG to write")
    s.add_argument(
        "--scene", choices=["single", "cluster"], default="cluster", help="one stem or the cluster"
    )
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
    s.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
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
