"""``record --dry-run``: the hardware path against the simulated franky and camera
(:mod:`strawpush.robots.dryrun`), end to end through ``main``."""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import pytest

import strawpush.cli.record as record_cli
from fake_franky import check_limits, finger_commands
from strawpush.cli import main
from strawpush.data import Dataset
from strawpush.robots.camera import CameraTactileSensor
from strawpush.robots.config import CameraConfig, FrankaConfig
from strawpush.robots.dryrun import SOURCE, DryRun
from strawpush.sim.tactile import TactileRenderer

# the most lenient watchdog and frame age the config allows (0.5 s, 2 s): the defaults (35 ms,
# 0.1 s) trip on a loaded test machine, and 0.3 s / 0.5 s tripped once at load 8-9; the run's
# largest command gap is checked against the watchdog instead (_command_gaps)
WATCHDOG_S = 0.5
LAB = (
    f"[franka]\nhost = '10.0.0.2'\nwatchdog_timeout = {WATCHDOG_S}\nmax_frame_age = 2.0\n"
    "{limits}"
    "[camera]\nsource = 0\nwidth = 640\nheight = 480\nreference_frames = 3\n"
    "[push]\ntrajectory = 'linear'\ndistance = 0.03\nduration = 0.3\nhold = 0.0\n"
)


@pytest.fixture
def dry_runs(monkeypatch):
    """Every DryRun the record command makes (to read the simulated arm's log)."""
    made: list[DryRun] = []

    class Spy(DryRun):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(record_cli, "DryRun", Spy)
    return made


def _record(tmp_path, name: str, limits: str = "") -> tuple[list[str], str]:
    cfg = tmp_path / f"{name}.toml"
    cfg.write_text(LAB.format(limits=limits))
    out = str(tmp_path / name)
    argv = ["record", "--robot", "franka", "--dry-run", "--yes", "--config", str(cfg)]
    return [*argv, "--episodes", "2", "--out", out], out


def _command_gaps(robot) -> list[float]:
    """The time [s] between consecutive velocity commands of each push the simulated arm got
    (a stop or a move ends a push)."""
    gaps, last = [], None
    for entry in robot.log:
        if entry[0] != "velocity":
            last = None
            continue
        if last is not None:
            gaps.append(entry[1] - last)
        last = entry[1]
    return gaps


def _peak_speed(dry: DryRun) -> float:
    cmds = finger_commands(dry.franky.robots[0], dry.franka.tcp)
    return max(float(np.linalg.norm(c[1][:3])) for c in cmds if c[0] == "velocity")


def test_a_dry_run_records_valid_episodes_within_the_limits(tmp_path, dry_runs, capsys):
    argv, out = _record(tmp_path, "lab")
    assert main(argv) == 0, capsys.readouterr().err
    printed = capsys.readouterr().out
    assert "[dry run, --yes] episode 1: place the stem" in printed  # the prompts ran
    assert "dry run: 36 velocity commands passed the safety filter" in printed
    assert "franky" not in sys.modules  # no SDK was needed
    assert main(["dataset", "validate", out]) == 0, capsys.readouterr().out
    eps = [(a, m) for _, a, m in Dataset.open(out).iter_items()]
    assert len(eps) == 2
    for a, meta in eps:
        assert meta["source"] == SOURCE and meta["robot"] == "franka"
        assert meta["ground_truth"] is False
        st = meta["camera_stats"]
        # the camera's timeline ran through the push (a frame it delivered late counts as
        # dropped: on a loaded machine fewer are captured), and every frame recorded was served
        assert st["frames_captured"] + st["frames_dropped"] > 10, st
        distinct = len({im.tobytes() for im in a["tactile"]})
        assert st["frames_captured"] >= st["frames_served"] >= distinct >= 2, (st, distinct)
        assert "episode end" in [s["reason"] for s in meta["safety_stops"]]
        assert len(a["timestamp"]) == 19  # 18 commands at 60 Hz + the first frame
        assert a["tactile"].std() > 0  # noisy camera frames, not a constant image
    info = json.loads((tmp_path / "lab" / "meta" / "info.json").read_text())
    assert info["config"]["devices"]["source"] == SOURCE
    (dry,) = dry_runs
    robot = dry.franky.robots[0]
    assert robot.host == "10.0.0.2"
    kinds = [e[0] for e in robot.log]
    assert kinds.count("cartesian") == 2 and kinds[-2:] == ["stop", "join"]
    assert check_limits(robot, FrankaConfig()) == 36  # speed, acceleration, workspace
    # each command is held by franky for the watchdog's time, and no gap between two commands
    # of a push reached it (the watchdog would have stopped the push): the slack this run had
    held = {e[4] for e in robot.log if e[0] == "velocity"}
    assert held == {round(1000 * WATCHDOG_S)}, held
    gaps = _command_gaps(robot)
    assert len(gaps) == 34 and max(gaps) < WATCHDOG_S, max(gaps)
    # resumed: the same command finds both episodes done and moves nothing
    assert main(argv) == 0
    assert "2/2 episodes done (0 now, 2 before)" in capsys.readouterr().out
    assert len(dry_runs) == 2 and not dry_runs[1].franky.robots


def test_a_tightened_limit_in_the_config_file_changes_what_is_commanded(tmp_path, dry_runs, capsys):
    argv, _ = _record(tmp_path, "default")
    assert main([*argv, "--no-progress"]) == 0, capsys.readouterr().err
    slow = "[franka.limits]\nmax_linear_speed = 0.03\n"
    argv, out = _record(tmp_path, "slow", slow)
    assert main([*argv, "--no-progress"]) == 0, capsys.readouterr().err
    assert main(["dataset", "validate", out]) == 0
    default, tight = dry_runs
    tight_cfg = FrankaConfig.from_dict({"limits": {"max_linear_speed": 0.03}})
    assert tight.franka.limits == tight_cfg.limits != default.franka.limits
    check_limits(tight.franky.robots[0], tight_cfg)
    with pytest.raises(AssertionError):  # the default run went faster than the tight limit
        check_limits(default.franky.robots[0], tight_cfg)
    assert _peak_speed(tight) <= 0.03 + 1e-9 < 0.05 < _peak_speed(default)


@pytest.mark.parametrize("robot", ["sim", "replay"])
def test_dry_run_is_refused_with_another_robot(tmp_path, capsys, robot):
    assert main(["record", "--robot", robot, "--dry-run", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"strawpush record: error: --dry-run is an option of --robot franka and cannot run with "
        f"--robot {robot}; leave it out or use --robot franka"
    ]
    assert not (tmp_path / "x").exists()


def test_a_dry_run_calibration_set_is_valid_and_marked(tmp_path, capsys):
    cfg = tmp_path / "cal.toml"
    cfg.write_text(
        "[camera]\nreference_frames = 2\n"
        "[calibration]\nlocations = 2\nfaces_deg = [0]\npenetrations_mm = [1.0]\nframes = 2\n"
    )
    out = str(tmp_path / "cal")
    argv = ["record", "--calibration", "--dry-run", "--yes", "--config", str(cfg), "--out", out]
    assert main([*argv, "--no-progress"]) == 0, capsys.readouterr().err
    assert "a dry run" in capsys.readouterr().out
    assert main(["dataset", "validate", out]) == 0
    info = json.loads((tmp_path / "cal" / "meta" / "info.json").read_text())
    assert info["config"]["source"] == SOURCE


@pytest.mark.parametrize(("crop", "rotate"), [(None, 0), ((100, 20, 400, 400), 90)])
def test_the_simulated_camera_delivers_the_untouched_membrane(crop, rotate):
    cfg = CameraConfig(width=640, height=480, crop=crop, rotate=rotate, reference_frames=5)
    dry = DryRun(camera=cfg)
    with CameraTactileSensor(cfg, dry.capture) as cam:
        a, b = cam.wait_for_frame().image, cam.wait_for_frame().image
        ref = cam.reference()
        time.sleep(0.3)
        fps = cam.stats.fps_measured
    (cap,) = dry.captures
    assert cap.frame(1).shape == (480, 640, 3)  # the raw frame at the size the camera asked
    assert not np.array_equal(a, b)  # camera noise: never frozen
    clean = TactileRenderer().reference.astype(float)
    err = np.abs(ref.astype(float) - clean)
    assert err.mean() < 3.0, err.mean()  # the renderer's image, through the real chain
    assert 30 <= fps <= 65, fps  # paced at camera.fps (60), not free-running (slower if loaded)


def test_a_dry_runs_frames_are_never_taken_for_real(tmp_path):
    from strawpush.models.trained_on import folder_conditions

    # the lenient lab file: the default watchdog (35 ms) stopped this push on a loaded machine
    argv, out = _record(tmp_path, "dry")
    assert main([*argv, "--no-progress"]) == 0
    got = folder_conditions(out)
    assert got["source"] == "dry-run" and got["delay_profile"] == "dry-run"
