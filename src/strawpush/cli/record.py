"""``strawpush record``: run a controller on a rig (sim, replay, the real robot) and record.

``--robot sim --sensor sim`` (the MuJoCo testbed), ``--robot replay --sensor replay`` (a recorded
episode in lockstep) and ``--robot franka --sensor camera`` (the real robot and tactile camera)
build the rigs of :mod:`strawpush.task.rigs`; :func:`strawpush.collect.record.record` runs them.
``--calibration`` records a CLM calibration set on the camera instead
(:func:`strawpush.collect.calibration.record_calibration`). ``--dry-run`` runs either against
the simulated franky and camera of :mod:`strawpush.robots.dryrun` (a rehearsal; its recordings
say ``source: "dry-run"``).
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections import Counter
from pathlib import Path
from typing import Any

from strawpush.cli.common import FINGER_FLAGS, add_config_flags, config_from_args
from strawpush.collect.calibration import calibration_plan, record_calibration
from strawpush.collect.record import record
from strawpush.core.delays import PROFILES, delay_from
from strawpush.core.errors import ConfigError, ControllerError, StrawpushError
from strawpush.data.replay import read_episode
from strawpush.data.store import Dataset
from strawpush.models.tasks import check_threads
from strawpush.robots.camera import CameraTactileSensor
from strawpush.robots.config import (
    CalibrationConfig,
    CameraConfig,
    FrankaConfig,
    PushConfig,
    ReplayConfig,
    SimRobotConfig,
    SimSensorConfig,
    load_config_file,
)
from strawpush.robots.dryrun import SOURCE, DryRun
from strawpush.task.finger import Finger
from strawpush.task.rigs import DEVICE_PAIRS, HardwareRig, ReplayRig, Rig, SimRig

__all__ = ["add_arguments", "register", "rig_from_args", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    r = sub.add_parser(
        "record", help="record pushes with a controller: sim, replay or the real robot"
    )
    add_arguments(r)
    r.set_defaults(handler=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="dataset folder (created or resumed)")
    p.add_argument("--episodes", type=int, default=1, help="number of episodes (default 1)")
    p.add_argument(
        "--robot",
        choices=sorted(DEVICE_PAIRS),
        default=None,
        help="default sim (franka with --calibration or --dry-run); another robot's options are "
        "refused",
    )
    p.add_argument(
        "--sensor",
        choices=sorted(set(DEVICE_PAIRS.values())),
        default=None,
        help="default: sim for sim, replay for replay, camera for franka",
    )
    p.add_argument(
        "--controller",
        default="open_loop",
        help="controller name (open_loop, pd, dfpc: as the control package provides) or "
        "module:Class",
    )
    p.add_argument("--clm", default=None, metavar="RUN", help="CLM weights for pd / dfpc")
    p.add_argument("--tfm", default=None, metavar="RUN", help="TFM weights for dfpc")
    p.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE",
        help="device config file (.json or .toml) with [sim] [sim_sensor] [franka] [camera] "
        "[replay] [push] [calibration] sections; command-line options override it",
    )
    p.add_argument(
        "--delay",
        default="ideal",
        metavar="PROFILE",
        help="the loop's simulated delays (docs/delays.md; profiles: "
        f"{', '.join(PROFILES)}): only 'ideal' here; the real robot has its own, and a delayed "
        "sim loop runs through bench or the env",
    )
    _add_rig_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads for the controller's models (default 1: a control loop should not "
        "spin up a thread pool per step; more threads were 30x slower on a loaded 2-core machine)",
    )


def _add_rig_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group(
        "simulation (--robot sim; over the config file's [sim] and [sim_sensor])"
    )
    add_config_flags(g, SimRobotConfig)
    add_config_flags(g, SimSensorConfig, flags={"noise_std": "--noise"})
    add_config_flags(g, Finger, flags=FINGER_FLAGS)
    r = p.add_argument_group("replay (--robot replay)")
    r.add_argument("--replay", type=str, default=None, metavar="PATH", help="dataset or .h5 file")
    r.add_argument("--episode", type=int, default=None, help="first episode to replay")
    h = p.add_argument_group("real robot (--robot franka)")
    h.add_argument("--yes", action="store_true", help="do not wait for Enter before each push")
    h.add_argument(
        "--calibration",
        action="store_true",
        help="record a CLM calibration set on the camera instead of pushes ([calibration] "
        "section: the generate clm grid; the operator presses a rod when asked)",
    )
    h.add_argument(
        "--dry-run",
        action="store_true",
        help="rehearse without the lab: a simulated franky and tactile camera replace the robot "
        "and the camera; the config file, safety filter, watchdog, state and frame checks, "
        "reference images, prompts (answered by --yes) and the recording run as in the lab; "
        "not exercised: the arm's dynamics and latencies, franky's own errors, the camera's "
        "latency and contact (the simulated membrane is never touched); the data say "
        f"source {SOURCE!r}",
    )
    # each robot's own options (destination -> robot, flag, default), refused with another
    owners = {
        a.dest: (robot, a.option_strings[0], a.default)
        for robot, group in (("sim", g), ("replay", r), ("franka", h))
        for a in group._group_actions
    }
    p.set_defaults(robot_options=owners)


def rig_from_args(args: argparse.Namespace) -> Rig:
    """The rig the command line (and its config file) describes; errors say what is allowed."""
    robot = args.robot or "sim"
    sensor = args.sensor or DEVICE_PAIRS[robot]
    if sensor != DEVICE_PAIRS[robot]:
        pairs = ", ".join(f"--robot {r} --sensor {s}" for r, s in DEVICE_PAIRS.items())
        raise ConfigError(
            f"--robot {robot} cannot run with --sensor {sensor}; the pairs are: {pairs}"
        )
    file = load_config_file(args.config) if args.config is not None else {}
    if robot == "sim":
        sim = config_from_args(SimRobotConfig, args, SimRobotConfig.from_dict(file.get("sim")))
        sens = config_from_args(
            SimSensorConfig, args, SimSensorConfig.from_dict(file.get("sim_sensor"))
        )
        return SimRig(sim, sens, config_from_args(Finger, args))
    if robot == "replay":
        flags = {"path": args.replay, "episode": args.episode}
        given = {k: v for k, v in flags.items() if v is not None}
        replay = ReplayConfig.from_dict({**(file.get("replay") or {}), **given})
        return ReplayRig(replay, read_episode)
    franka = FrankaConfig.from_dict(file.get("franka"))
    camera = CameraConfig.from_dict(file.get("camera"))
    push = PushConfig.from_dict(file.get("push"))
    if not args.dry_run:
        return HardwareRig(franka, camera, push, prompt=None if args.yes else _ask)
    dry = DryRun(franka, camera)
    return HardwareRig(franka, camera, push, _prompt(args), dry.franky, dry.capture, source=SOURCE)


def _prompt(args: argparse.Namespace) -> Any:
    """A dry run's operator prompts: asked (``_ask``), or with ``--yes`` shown and answered."""
    if not args.yes:
        return _ask
    return lambda text: print(f"[dry run, --yes] {text.strip()}")


def _ask(text: str) -> str:
    """``input`` for the operator's prompts; a closed standard input is a one-line error (what
    was finished stays on disk: every sample and episode is written atomically)."""
    try:
        return input(text)
    except EOFError:
        raise StrawpushError(
            f"no answer on standard input to {text.strip()!r}: it is closed or not a terminal; "
            "run this at a terminal (a person places the rod or confirms the robot)"
        ) from None


def _calibrate(args: argparse.Namespace) -> int:
    if (args.sensor or "camera") != "camera":
        raise ConfigError(
            f"--calibration records the real sensor: use --sensor camera, not "
            f"--sensor {args.sensor}"
        )
    file = load_config_file(args.config) if args.config is not None else {}
    cam = CameraConfig.from_dict(file.get("camera"))
    cal = CalibrationConfig.from_dict(file.get("calibration"))
    calibration_plan(cal)  # plan errors before the camera opens
    dry = args.dry_run
    factory = DryRun(camera=cam).capture if dry else None
    try:
        with CameraTactileSensor(cam, factory) as sensor:
            s = record_calibration(
                args.out,
                sensor,
                cal,
                cam.to_dict(),
                _prompt(args) if dry else _ask,
                progress=not args.no_progress,
                source=SOURCE if dry else "real",
            )
    except KeyboardInterrupt:
        print(f"interrupted: finished shards in {args.out} are kept; re-run to resume")
        return 130
    then = f"train with: strawpush train clm --data {s['root']}"
    if dry:
        then = "a dry run: the simulated membrane was never touched, so it is not for training"
    print(
        f"calibration set {s['root']}: {s['total_done']}/{s['requested']} samples "
        f"({s['written']} now); {then}"
    )
    return 0


def _done(out: Path) -> int:
    try:
        return len(Dataset.open(out).done())
    except StrawpushError:
        return 0


def _stopped(args: argparse.Namespace, e: Exception) -> int:
    """Say what a failure left behind, in one line; the exit code: 1 for a controller fault
    (it raised or returned no real number: the line names it and the step) or an unexpected
    error (with its traceback: a bug), 2 for another strawpush error."""
    print(
        f"strawpush record: stopped by {type(e).__name__}: {e}; the robot was stopped; "
        f"{_done(args.out)} finished episode(s) in {args.out} are intact; fix the cause and "
        "re-run the same command to resume",
        file=sys.stderr,
    )
    if isinstance(e, ControllerError):
        return 1
    if isinstance(e, StrawpushError):
        return 2
    traceback.print_exc()
    return 1


def _refuse_delay(args: argparse.Namespace) -> None:
    """``record`` runs the loop as it is: a simulated delay is refused (before any device)."""
    if delay_from(args.delay).is_ideal:  # a malformed delay names what is allowed
        return
    if args.robot == "sim":
        why = "record runs the simulated loop undelayed; run a delayed loop with bench or the env"
    else:
        why = "the real loop has its own delays (camera, compute, the arm), not a simulated one"
    raise ConfigError(
        f"--delay {args.delay} cannot run with --robot {args.robot}: {why}; use --delay ideal",
        param="delay",
    )


def _robot(args: argparse.Namespace) -> str:
    """The robot (default sim, franka with --calibration or --dry-run); ConfigError when an
    option of another robot is given (it would be ignored)."""
    robot = args.robot or ("franka" if args.calibration or args.dry_run else "sim")
    for dest, (owner, flag, default) in args.robot_options.items():
        if owner != robot and getattr(args, dest, argparse.SUPPRESS) != default:
            raise ConfigError(
                f"{flag} is an option of --robot {owner} and cannot run with --robot "
                f"{robot}; leave it out or use --robot {owner}"
            )
    return robot


def run(args: argparse.Namespace) -> int:
    args.robot = _robot(args)
    _refuse_delay(args)
    threads = check_threads(args.threads)  # as train and latency
    if args.controller in ("pd", "dfpc"):
        import torch  # the models' thread pool: a sim-only recording must not load torch

        torch.set_num_threads(threads)
    if args.calibration:
        return _calibrate(args)
    rig = rig_from_args(args)
    try:
        s = record(
            args.out,
            args.episodes,
            rig,
            args.controller,
            progress=not args.no_progress,
            clm=args.clm,
            tfm=args.tfm,
        )
    except KeyboardInterrupt:
        print(
            f"interrupted: the robot was stopped; finished episodes in {args.out} are kept; "
            "re-run the same command to resume"
        )
        return 130
    except Exception as e:
        return _stopped(args, e)
    print(
        f"recorded {s['root']}: {s['total_done']}/{s['requested']} episodes done "
        f"({s['written']} now, {s['already_done']} before), {len(s['failed'])} dropped; "
        f"{s['frames']} frames in {s['wall_s']:.1f} s ({s['episodes_per_s']:.2f} episodes/s, "
        f"{s['frames_per_s']:.0f} frames/s)"
    )
    if args.dry_run and isinstance(rig, HardwareRig) and rig.robot is not None:
        stops = Counter(e.reason for e in rig.robot.stops)
        print(
            f"dry run: {rig.robot.commands_sent} velocity commands passed the safety filter to "
            f"the simulated Franka; stops: {dict(stops)}; the simulated camera delivered "
            f"{rig.sensor.stats.frames_captured} frames; no robot or camera was used"
        )
    return 0
