"""FrankaRobot against a fake ``franky`` that records every command it is sent.

The fake mimics the franky-control names FrankaRobot uses and moves its end effector in
lockstep: each velocity command is executed for one control period (like SimRobot), so the
tests can check positions as well as commands.
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest

from fake_camera import FakeLive
from fake_franky import DT, HOME, check_limits, make_fake_franky
from strawpush.control import run_push
from strawpush.control.base import OpenLoop
from strawpush.core.errors import ConfigError, StrawpushError
from strawpush.core.trajectories import linear_push
from strawpush.robots.base import Robot, TactileFrame, TactileSensor
from strawpush.robots.camera import CameraTactileSensor
from strawpush.robots.config import CameraConfig, FrankaConfig, Limits, Workspace
from strawpush.robots.franka import FrankaRobot
from strawpush.robots.safety import RobotError, SafetyFilter, SafetyStopError
from strawpush.task.loop import PushSetup

#: Tests that are not about timing get a lenient watchdog: this machine is shared, and a loop
#: descheduled for 35 ms would (rightly) trip the default one.
RELAXED = FrankaConfig(watchdog_timeout=0.5)
#: Timing tests run a 20 Hz loop (watchdog: two periods), so that "within one control period"
#: is checked with margins that survive a loaded machine; the watchdog ticks at a quarter period
#: at any rate.
SLOW_DT = 0.05


# --- SDK import, connection, conventions -------------------------------------------------------
def test_importing_needs_no_sdk_and_connect_names_the_pip_command(monkeypatch):
    code = (
        "import sys, strawpush.robots, strawpush.robots.franka, strawpush.robots.camera; "
        "print('franky' in sys.modules, 'cv2' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
    monkeypatch.setitem(sys.modules, "franky", None)  # import franky -> ImportError
    with pytest.raises(RobotError, match=r'pip install "strawpush\[franka\]"'):
        FrankaRobot().connect()


def test_unreachable_robot_is_a_clear_error(fake):
    with pytest.raises(RobotError, match=r"'unreachable'.*FCI is enabled"):
        FrankaRobot(FrankaConfig(host="unreachable")).connect()


def test_observation_is_the_finger_frame_in_the_sim_convention(fake):
    with FrankaRobot() as robot:  # franky from sys.modules
        assert isinstance(robot, Robot) and fake.robots[0].recovered == 1
        assert fake.robots[0].relative_dynamics_factor == FrankaConfig().dynamics_factor
        obs = robot.get_observation()
        np.testing.assert_allclose(obs.ee_pose, HOME, atol=1e-12)
        assert obs.joint_pos.shape == (7,) and obs.joint_vel.shape == (7,)
        # the flange is above and behind the lens and upside down (default tcp: roll = pi)
        T_ee = fake.robots[0].T
        np.testing.assert_allclose(T_ee[:3, 3], HOME[:3] - [0.02, 0.0, -0.06], atol=1e-12)
    # another TCP: the pose follows it
    tcp = (0.0, 0.0, 0.1, 0.0, 0.0, np.pi / 2)
    mod = make_fake_franky(finger=HOME, tcp=tcp)
    with FrankaRobot(FrankaConfig(tcp=tcp), backend=mod) as robot:
        np.testing.assert_allclose(robot.get_observation().ee_pose, HOME, atol=1e-12)


def test_a_rotation_about_the_lens_keeps_the_lens_in_place(fake):
    with FrankaRobot(RELAXED) as robot:
        for _ in range(40):
            robot.send_action(np.array([0, 0, 0, 0, 0, 0.5]))
        obs = robot.get_observation()
        assert obs.ee_pose[5] > 0.2  # the finger turned about base z
        np.testing.assert_allclose(obs.ee_pose[:3], HOME[:3], atol=3e-4)  # about its own origin
        moved = np.linalg.norm(fake.robots[0].T[:3, 3] - (HOME[:3] - [0.02, 0.0, -0.06]))
        assert moved > 0.004  # while the flange swung around it


# --- limits ------------------------------------------------------------------------------------
def test_no_command_outside_the_limits_ever_reaches_franky(fake):
    cfg = FrankaConfig(
        limits=Limits(
            max_linear_speed=0.1, max_angular_speed=0.8, max_linear_accel=1.0, max_angular_accel=5
        ),
        workspace=Workspace(lo=(0.40, -0.03, 0.37), hi=(0.50, 0.03, 0.43)),
        watchdog_timeout=0.5,
    )
    rng = np.random.default_rng(0)
    clipped = {"speed": 0, "workspace": 0, "accel": 0, "hard": 0}
    with FrankaRobot(cfg) as robot:
        for k in range(600):
            if k % 150 < 60:  # a constant shove at a wall of the box
                tw = np.zeros(6)
                tw[(k // 150) % 3] = (-1) ** (k // 150) * 2.0
            else:  # adversarial noise: huge, jumping twists
                tw = rng.normal(size=6) * np.array([1, 1, 1, 5, 5, 5]) * rng.choice([0.01, 1, 10])
            sent = robot.send_action(tw)
            r = robot.last_filter
            assert r is not None and np.array_equal(sent, r.twist)
            clipped["speed"] += r.speed_clipped
            clipped["workspace"] += r.workspace_clipped
            clipped["accel"] += r.accel_clipped
            clipped["hard"] += r.hard_wall
            if k == 300:
                robot.stop("mid-test stop")  # the ramp restarts from rest
        with pytest.raises(ConfigError, match="NaN"):
            robot.send_action(np.array([np.nan, 0, 0, 0, 0, 0]))
        with pytest.raises(ConfigError, match="shape"):
            robot.send_action(np.zeros(5))
    n = check_limits(fake.robots[0], cfg)
    assert n == 600  # the bad twists sent nothing
    assert clipped["speed"] > 50 and clipped["workspace"] > 20 and clipped["accel"] > 100
    assert clipped["hard"] == 0  # braking always fitted in the acceleration limit


def test_the_finger_brakes_and_stops_at_the_workspace_wall(fake):
    cfg = RELAXED.replace(workspace={"lo": (0.3, -0.1, 0.3), "hi": (0.6, 0.04, 0.5)})
    with FrankaRobot(cfg) as robot:
        ys = []
        for _ in range(150):
            sent = robot.send_action(np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0]))
            ys.append(robot.get_observation().ee_pose[1])
        assert max(ys) <= 0.04 + 1e-12
        assert ys[-1] > 0.04 - 0.002  # it got to the wall ...
        assert abs(sent[1]) < 1e-3  # ... and stopped there
        assert ys[30] > 0.02  # it was cruising at the speed limit before braking
    assert check_limits(fake.robots[0], cfg) == 150


def test_safety_filter_lets_commands_within_limits_through_unchanged():
    f = SafetyFilter(Limits(), Workspace(), DT)
    tw = np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.05])  # small: within every limit
    r = f(tw, np.array([0.45, 0.0, 0.4]))
    np.testing.assert_array_equal(r.twist, tw)
    assert not (r.speed_clipped or r.workspace_clipped or r.accel_clipped or r.hard_wall)
    # outside the box: only moves back toward it are allowed
    f.reset()
    r = f(np.array([0.01, -0.01, 0.0, 0, 0, 0]), np.array([0.80, 0.0, 0.4]))  # beyond hi x
    assert r.twist[0] == 0.0 and r.twist[1] == -0.01


# --- non-finite state and commands (issue 16) ----------------------------------------------------
STATE_FIELDS = ("position", "orientation", "joint position", "joint velocity")


def _report_broken(fake_robot, name: str, rng: np.random.Generator) -> None:
    """Make the fake report a NaN or inf in one entry of state field ``name``."""
    bad = float(rng.choice([np.nan, np.inf, -np.inf]))
    if name in ("position", "orientation"):
        T = fake_robot.T.copy()
        if name == "position":
            T[rng.integers(3), 3] = bad
        else:
            T[rng.integers(3), rng.integers(3)] = bad
        fake_robot.reported = {"end_effector_pose": T}
    else:
        v = np.full(7, 0.1)
        v[rng.integers(7)] = bad
        fake_robot.reported = {"joint_" + name.split()[1]: v}


def test_a_non_finite_robot_state_stops_the_robot_and_nothing_non_finite_is_sent(fake):
    rng = np.random.default_rng(16)
    seen: set[str] = set()
    with FrankaRobot(RELAXED) as robot:
        fr = fake.robots[0]
        for _ in range(400):
            tw = rng.normal(size=6) * np.array([0.05, 0.05, 0.05, 0.3, 0.3, 0.3])
            if rng.random() >= 0.25:
                robot.send_action(tw)
                continue
            name = str(rng.choice(STATE_FIELDS))
            _report_broken(fr, name, rng)
            observe = rng.random() < 0.3
            with pytest.raises(SafetyStopError, match=f"robot state {name} is not finite"):
                robot.get_observation() if observe else robot.send_action(tw)
            assert robot.fault is not None and f"robot state {name}" in robot.fault
            assert fr.log[-1][0] == "stop"  # braked at once
            with pytest.raises(SafetyStopError, match="clear_fault"):
                robot.send_action(tw)  # refused until the fault is cleared
            fr.reported = {}
            robot.clear_fault()
            seen.add(name)
            assert np.all(np.isfinite(robot.send_action(tw)))  # the filter is not poisoned
    assert seen == set(STATE_FIELDS)
    sent = [e[2] for e in fr.log if e[0] == "velocity"]
    assert len(sent) > 300
    assert all(np.all(np.isfinite(tw)) for tw in sent)
    check_limits(fr, RELAXED)


def test_a_nan_position_raises_and_leaves_the_filter_state_alone():
    f = SafetyFilter(Limits(), Workspace(), DT)
    good = np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.2])
    f(good, np.array([0.45, 0.0, 0.4]))
    prev = f.prev.copy()
    with pytest.raises(
        SafetyStopError, match=r"robot state position is not finite: \[nan, 0\.0, 0\.4\]"
    ):
        f(good, np.array([np.nan, 0.0, 0.4]))
    with pytest.raises(SafetyStopError, match="command twist is not finite"):
        f(np.array([np.inf, 0, 0, 0, 0, 0]), np.array([0.45, 0.0, 0.4]))
    np.testing.assert_array_equal(f.prev, prev)
    r = f(good, np.array([0.45, 0.0, 0.4]))
    assert np.all(np.isfinite(r.twist)) and np.all(np.isfinite(f.prev))


@pytest.mark.parametrize(
    ("bad", "why"),
    [
        ([1j] * 6, "complex"),
        (["0.1"] * 6, "text"),
        ([True] * 6, "true/false"),
        ([0.0, 0.05, True, 0.0, 0.0, 0.0], "true/false"),
        (np.zeros((6, 1)), "shape"),
        (np.zeros((1, 1)), "shape"),
        ([np.inf] * 6, "finite"),
    ],
)
def test_send_action_refuses_what_is_not_six_real_finite_numbers(fake, bad, why):
    with FrankaRobot(RELAXED) as robot:
        with pytest.raises(ConfigError, match=why):
            robot.send_action(bad)
        assert robot.fault is None
    assert not [e for e in fake.robots[0].log if e[0] == "velocity"]


def test_a_huge_finite_twist_is_clipped_in_its_direction_not_zeroed(fake):
    with FrankaRobot(RELAXED) as robot:
        t = robot.clip_twist([1e300] * 6)
        assert np.linalg.norm(t[:3]) == pytest.approx(robot.max_linear_speed)
        assert np.linalg.norm(t[3:]) == pytest.approx(robot.max_angular_speed)
        np.testing.assert_allclose(t[:3] / np.linalg.norm(t[:3]), np.ones(3) / np.sqrt(3))
        sent = robot.send_action([1e300] * 6)
        assert np.all(sent[:3] > 0) and np.all(sent[3:] > 0)  # the acceleration ramp, not zero


# --- watchdog, stale sensor, exceptions --------------------------------------------------------
def test_the_watchdog_stops_the_robot_when_commands_stop(fake):
    cfg = FrankaConfig(control_dt=SLOW_DT, watchdog_timeout=2 * SLOW_DT)
    with FrankaRobot(cfg) as robot:
        for _ in range(5):
            time.sleep(SLOW_DT)
            robot.send_action(np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0]))
        t_last = time.monotonic()
        time.sleep(0.3)  # the controller hangs
        log = fake.robots[0].log
        stops = [e for e in log if e[0] == "stop"]
        assert stops, "the watchdog did not stop the robot"
        assert robot.fault is not None and "watchdog" in robot.fault
        delay = stops[0][1] - t_last
        assert 2 * SLOW_DT - 0.005 <= delay <= 2 * SLOW_DT + SLOW_DT, delay
        # franky itself holds each command only as long as the watchdog allows
        assert all(e[4] == 100 for e in log if e[0] == "velocity")
        with pytest.raises(SafetyStopError, match="watchdog"):
            robot.send_action(np.zeros(6))
        robot.clear_fault()
        sent = robot.send_action(np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0]))
        assert sent[1] == pytest.approx(cfg.limits.max_linear_accel * SLOW_DT)  # from rest
        # after a zero command (the end of a push) the watchdog brakes but raises no fault
        robot.send_action(np.zeros(6))
        n_stops = len(robot.stops)
        time.sleep(0.3)
        assert len(robot.stops) == n_stops + 1 and "idle" in robot.stops[-1].reason
        assert robot.fault is None
        robot.send_action(np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.0]))
    assert issubclass(SafetyStopError, StrawpushError)
    # the default is about two periods of the 60 Hz loop
    assert FrankaConfig().watchdog_timeout == pytest.approx(2.1 * DT, abs=1e-3)


class FakeCamera(TactileSensor):
    """A tactile stream whose frames stop arriving at ``stall_at`` (monotonic time)."""

    def __init__(self, stall_at=float("inf")):
        super().__init__()
        self.stall_at = stall_at
        self.img = np.zeros((64, 64, 3), np.uint8)

    def _last(self) -> float:
        return min(time.monotonic(), self.stall_at)

    def frame_age(self) -> float:
        return time.monotonic() - self._last()

    def read(self) -> TactileFrame:
        return TactileFrame(self.img, self._last())

    def reference(self) -> np.ndarray:
        return self.img


def test_a_stale_tactile_stream_refuses_to_start(fake):
    cam = FakeCamera(stall_at=time.monotonic() - 1.0)
    with FrankaRobot(RELAXED) as robot:
        robot.attach_sensor(cam)
        with pytest.raises(SafetyStopError, match=r"refusing to move: tactile stream stale"):
            robot.require_ready()
        with pytest.raises(SafetyStopError, match="max_frame_age"):
            robot.send_action(np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0]))
        assert not [e for e in fake.robots[0].log if e[0] == "velocity"]  # nothing moved
        with pytest.raises(ConfigError, match="frame_age"):
            robot.attach_sensor(object())


def test_a_sensor_stalling_mid_motion_stops_the_robot_within_one_period(fake):
    cfg = FrankaConfig(control_dt=SLOW_DT, watchdog_timeout=0.3, max_frame_age=0.1)
    cam = FakeCamera(stall_at=time.monotonic() + 0.3)
    with FrankaRobot(cfg) as robot:
        robot.attach_sensor(cam)
        robot.require_ready()
        with pytest.raises(SafetyStopError, match="stale"):
            for _ in range(40):  # two seconds of commands at 20 Hz
                robot.send_action(np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0]))
                time.sleep(SLOW_DT)
        log = fake.robots[0].log
        t_detect = cam.stall_at + cfg.max_frame_age
        t_stop = next(e[1] for e in log if e[0] == "stop")
        assert 0 <= t_stop - t_detect <= SLOW_DT, t_stop - t_detect
        assert not [e for e in log if e[0] == "velocity" and e[1] > t_stop]
        assert "tactile stream stale" in robot.fault


class Raising(OpenLoop):
    def __init__(self, at: int):
        self.at = at
        self.raised_at = float("nan")

    def act(self, obs):
        if obs.k == self.at:
            self.raised_at = time.monotonic()
            raise RuntimeError("controller bug")
        return 0.0


def test_a_controller_exception_stops_the_robot_within_one_period(fake):
    traj = linear_push(HOME, distance=0.03, duration=1.0)
    cam = FakeCamera()
    ctrl = Raising(8)
    with pytest.raises(RuntimeError, match="controller bug"), FrankaRobot(RELAXED) as robot:
        robot.attach_sensor(cam)
        run_push(
            PushSetup(robot, cam.__enter__(), traj, np.zeros(3), loop="real", period_s=DT), ctrl
        )
    log = fake.robots[0].log
    vel = [e for e in log if e[0] == "velocity"]
    assert len(vel) == 8
    stop = next(e for e in log if e[0] == "stop")
    assert 0 <= stop[1] - ctrl.raised_at <= DT
    assert stop[1] - vel[-1][1] <= 2 * DT  # the last command was one period before the failure
    assert robot.stops[0].reason == "disconnect" and not robot.is_connected
    check_limits(fake.robots[0], FrankaConfig())


def test_without_cleanup_the_watchdog_still_stops_a_crashed_loop(fake):
    traj = linear_push(HOME, distance=0.03, duration=1.0, fps=1 / SLOW_DT)
    cam = FakeCamera().__enter__()
    robot = FrankaRobot(FrankaConfig(control_dt=SLOW_DT, watchdog_timeout=2 * SLOW_DT))
    robot.connect()
    try:
        ctrl = Raising(5)
        with pytest.raises(RuntimeError, match="controller bug"):
            run_push(PushSetup(robot, cam, traj, np.zeros(3), loop="real", period_s=SLOW_DT), ctrl)
        time.sleep(0.3)  # nobody calls stop(): the loop just died
        last = [e for e in fake.robots[0].log if e[0] == "velocity"][-1]
        stop = next(e for e in fake.robots[0].log if e[0] == "stop")
        assert stop[1] - last[1] <= 2 * SLOW_DT + SLOW_DT / 2
        assert stop[1] - ctrl.raised_at <= 2 * SLOW_DT
        assert "watchdog" in robot.fault
    finally:
        robot.disconnect()


def test_sdk_errors_and_ctrl_c_stop_the_robot(fake):
    with FrankaRobot(RELAXED) as robot:
        robot.send_action(np.array([0.0, 0.02, 0, 0, 0, 0]))
        fake.robots[0].fail_on_move = RuntimeError("cartesian_reflex")
        with pytest.raises(SafetyStopError, match="cartesian_reflex"):
            robot.send_action(np.array([0.0, 0.02, 0, 0, 0, 0]))
        assert [e[0] for e in fake.robots[0].log][-1] == "hard_stop"  # planned stop failed too
        fake.robots[0].fail_on_move = None
    with pytest.raises(KeyboardInterrupt), FrankaRobot(RELAXED) as robot2:
        robot2.send_action(np.array([0.0, 0.02, 0, 0, 0, 0]))
        raise KeyboardInterrupt
    kinds = [e[0] for e in fake.robots[1].log]
    assert kinds[-2:] == ["stop", "join"] and not robot2.is_connected


def test_move_to_stays_in_the_workspace(fake):
    with FrankaRobot(RELAXED) as robot:
        with pytest.raises(ConfigError, match="outside the workspace"):
            robot.move_to([2.0, 0.0, 0.4, 0, 0, 0])
        target = np.array([0.5, 0.05, 0.35, 0.1, -0.05, 0.2])
        robot.move_to(target)
        np.testing.assert_allclose(robot.get_observation().ee_pose, target, atol=1e-9)
        log = fake.robots[0].log
        assert [e[0] for e in log] == ["stop", "join", "cartesian"]
        assert log[-1][3] == FrankaConfig().move_speed


def test_franka_config_errors_name_the_key_and_the_range():
    with pytest.raises(ConfigError, match=r"franka\.limits\.max_linear_speed must be in"):
        FrankaConfig.from_dict({"limits": {"max_linear_speed": 3.0}})
    with pytest.raises(ConfigError, match=r"unknown key\(s\) franka\.hots"):
        FrankaConfig.from_dict({"hots": "x"})
    with pytest.raises(ConfigError, match=r"watchdog_timeout .* at least one control period"):
        FrankaConfig(control_dt=0.05, watchdog_timeout=0.02)
    with pytest.raises(ConfigError, match=r"home_pose .* outside the workspace"):
        FrankaConfig(home_pose=(2.0, 0, 0, 0, 0, 0))
    with pytest.raises(ConfigError, match=r"franka\.workspace\.lo must be a list of 3 numbers"):
        FrankaConfig.from_dict({"workspace": {"lo": [0, 0]}})


# --- robot safety review, items 1, 2 and 4 ------------------------------------------------------
def _not_rigid(T: np.ndarray, how: str) -> np.ndarray:
    T = T.copy()
    if how == "scaled":  # the review's case: 0.5 rad/s became 2 m/s, then 10 m/s
        T[:3, :3] *= 1000.0
    elif how == "reflected":
        T[:3, :3] = T[:3, :3] @ np.diag([1.0, 1.0, -1.0])
    elif how == "sheared":
        T[0, 1] += 1e-4
    else:  # garbage bottom row
        T[3] = [0.0, 0.1, 0.0, 2.0]
    return T


@pytest.mark.parametrize(
    ("how", "why"),
    [
        (
            "scaled",
            r"robot state orientation is not a rotation matrix: max \|R\^T R - I\| = 1e\+06",
        ),
        ("sheared", r"orientation is not a rotation matrix: .* \(allowed: 1e-06\)"),
        ("reflected", r"robot state orientation is a reflection, not a rotation: det R = -1"),
        ("bottom", r"robot state pose matrix has bottom row \[0\.0, 0\.1, 0\.0, 2\.0\]"),
    ],
)
def test_a_pose_that_is_not_a_rigid_transform_stops_the_robot(fake, how, why):
    with FrankaRobot(RELAXED) as robot:
        fr = fake.robots[0]
        fr.reported = {"end_effector_pose": _not_rigid(fr.T, how)}
        with pytest.raises(SafetyStopError, match=why):
            robot.send_action(np.array([0, 0, 0, 0, 0, 0.5]))  # 0.5 rad/s about the finger
        assert robot.fault is not None and "robot state" in robot.fault
        assert fr.log[-1][0] == "stop"  # braked at once
        with pytest.raises(SafetyStopError, match=why):
            robot.get_observation()
        fr.reported = {}
        robot.clear_fault()
        robot.send_action(np.array([0, 0, 0, 0, 0, 0.5]))
    sent = [e for e in fr.log if e[0] == "velocity"]
    assert len(sent) == 1  # only the command after the fault was cleared
    assert np.linalg.norm(sent[0][2][:3]) <= RELAXED.limits.max_linear_speed


def test_a_pose_with_float_rounding_is_a_rotation(fake):
    """The tolerance (1e-6) passes the rounding a real pose carries (float32: ~1e-7)."""
    with FrankaRobot(RELAXED) as robot:
        fr = fake.robots[0]
        T = fr.T.copy()
        T[:3, :3] = T[:3, :3].astype(np.float32).astype(float) + 2e-7
        fr.reported = {"end_effector_pose": T}
        robot.send_action(np.array([0, 0, 0, 0, 0, 0.5]))
        assert robot.fault is None


def test_a_frozen_camera_stops_the_robot_mid_motion(fake):
    """Frames 1..40 differ, then the camera delivers the same image: at the 30th identical one
    (camera.frozen_frames) the stream fails and the robot stops within 0.1 s."""
    live = FakeLive(fps=100.0)
    live.frame = lambda n: live.grey(min(n, 41))
    cfg = FrankaConfig(control_dt=SLOW_DT, watchdog_timeout=0.3, max_frame_age=0.1)
    cam = CameraTactileSensor(CameraConfig(source=0, reference_frames=2), lambda s: live)
    with cam, FrankaRobot(cfg) as robot:
        robot.attach_sensor(cam)
        robot.require_ready()
        with pytest.raises(SafetyStopError, match="frozen: 30 bit-identical images in a row"):
            for _ in range(60):  # three seconds of commands at 20 Hz
                robot.send_action(np.array([0.0, 0.02, 0.0, 0.0, 0.0, 0.0]))
                time.sleep(SLOW_DT)
        log = fake.robots[0].log
        t_fault = live.times[41 + 30 - 2]  # frame 70: the 30th image like frame 41
        t_stop = next(e[1] for e in log if e[0] == "stop")
        assert 0 <= t_stop - t_fault <= 0.1, t_stop - t_fault
        assert not [e for e in log if e[0] == "velocity" and e[1] > t_stop]
        assert "tactile stream failed" in robot.fault and "camera.frozen_frames = 30" in robot.fault
        with pytest.raises(SafetyStopError, match="frozen"):
            robot.require_ready()  # and it refuses to start again


def test_disconnect_reports_a_robot_it_could_not_stop(fake):
    robot = FrankaRobot(RELAXED)
    robot.connect()
    robot.send_action(np.array([0.0, 0.02, 0, 0, 0, 0]))
    fr = fake.robots[0]
    fr.fail_on_move = RuntimeError("communication_constraints_violation")
    fr.fail_on_stop = RuntimeError("connection lost")
    with pytest.raises(
        SafetyStopError,
        match=r"could not stop the robot \(disconnect\): the planned stop failed \(RuntimeError: "
        r"communication_constraints_violation\) and the hard stop failed \(RuntimeError: "
        r"connection lost\)",
    ):
        robot.disconnect()
    assert fr.log[-1][0] == "hard_stop"  # both were tried
    assert not robot.is_connected  # released all the same
    robot.disconnect()  # a second disconnect has nothing left to stop
    # the context manager reports it too
    with pytest.raises(SafetyStopError, match="hard stop failed"), FrankaRobot(RELAXED):
        fake.robots[1].fail_on_move = RuntimeError("reflex")
        fake.robots[1].fail_on_stop = RuntimeError("reflex")


def test_a_watchdog_stop_that_fails_is_a_fault(fake):
    cfg = FrankaConfig(control_dt=SLOW_DT, watchdog_timeout=2 * SLOW_DT)
    robot = FrankaRobot(cfg)
    robot.connect()
    try:
        robot.send_action(np.array([0.0, 0.02, 0, 0, 0, 0]))
        fr = fake.robots[0]
        fr.fail_on_move = fr.fail_on_stop = RuntimeError("connection lost")
        time.sleep(0.3)  # the watchdog fires and cannot stop the robot
        assert robot.fault is not None and robot.fault.startswith("could not stop the robot (watch")
        assert robot._watchdog is not None and robot._watchdog.is_alive()
        with pytest.raises(SafetyStopError, match="could not stop the robot"):
            robot.send_action(np.zeros(6))
    finally:
        fake.robots[0].fail_on_move = fake.robots[0].fail_on_stop = None
        robot.disconnect()


@pytest.mark.parametrize(
    ("pose", "why"),
    [
        (
            [0.5, 0.0, 0.4, 1e9, 0.0, 0.0],
            r"angles \(roll pitch yaw\) must be within \[-2 pi, 2 pi\]",
        ),
        ([0.5, 0.0, 0.4, 0.0, -7.0, 0.0], r"within \[-2 pi, 2 pi\] rad, got \[0\.0, -7\.0, 0\.0\]"),
        (["0.5", "0", "0.4", "0", "0", "0"], "text is not a number"),
        ("0.5 0 0.4 0 0 0", "text is not a number"),
        ([0.5, 0.0, 0.4, 0.0, 0.0], r"shape \(5,\), expected shape \(6,\)"),
        ([0.5, 0.0, 0.4, np.nan, 0.0, 0.0], "must be finite"),
        ([True] * 6, "true/false"),
    ],
)
def test_move_to_refuses_a_pose_it_cannot_reach(fake, pose, why):
    with FrankaRobot(RELAXED) as robot:
        with pytest.raises(ConfigError, match=r"^move_to pose") as exc:
            robot.move_to(pose)
        assert exc.match(why)
        assert robot.fault is None
        assert fake.robots[0].log == []  # nothing moved, not even the stop before the move
        robot.move_to([0.5, 0.0, 0.4, 6.0, 0.0, -6.0])  # a full turn is allowed
