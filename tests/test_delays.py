"""The loop delay model (docs/delays.md): sensing latency, compute delay, actuation, jitter."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from strawpush.cli import main
from strawpush.control import run_push
from strawpush.control.base import Controller
from strawpush.core.delays import (
    MAX_DELAY_FRAMES,
    PAPER_COMPUTE_FRAMES,
    PROFILES,
    DelayConfig,
    DelayLine,
    delay_from,
)
from strawpush.core.errors import ConfigError
from strawpush.robots.base import TactileFrame, TactileSensor
from strawpush.robots.delayed import (
    FRANKA_CARTESIAN_LIMITS,
    Actuation,
    DelayedTactileSensor,
    LaggedRobot,
    with_delay,
)
from strawpush.task.env import StemPushEnv
from strawpush.task.push import PushTask, TaskOptions

DT = 1.0 / 60.0
SHORT = {"zone": 3, "duration": 0.5, "hold": 0.1}  # 36 frames, contact from the first


class Recorder(Controller):
    """Open loop that keeps every image it is given; an impulse rate at one step."""

    name = "recorder"

    def __init__(self, impulse_at: int | None = None, rate: float = 0.5, sleep_s: float = 0.0):
        self.impulse_at, self.rate, self.sleep_s = impulse_at, rate, sleep_s
        self.images: list[np.ndarray] = []

    def act(self, obs):
        self.images.append(obs.image.copy())
        if self.sleep_s:
            time.sleep(self.sleep_s)
        return self.rate if obs.k == self.impulse_at else 0.0


def _run(ctrl, delay=None, **opts):
    t = PushTask(TaskOptions(**{**SHORT, **opts}))
    log = run_push(t.setup, ctrl, keep_images=True, delay=delay)
    return t, log


class Counter(TactileSensor):
    """A sensor whose image of frame j is filled with j (and timestamped j)."""

    def __init__(self):
        super().__init__()
        self.j = -1

    def read(self):
        self.j += 1
        return TactileFrame(np.full((64, 64, 3), self.j % 256, np.uint8), float(self.j))

    def reference(self):
        return np.zeros((64, 64, 3), np.uint8)


# --- sensing -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ideal_run():
    ctrl = Recorder()
    return (*_run(ctrl), ctrl)


def test_a_membrane_event_reaches_the_controller_exactly_sensing_frames_later(ideal_run):
    _, ideal_log, ideal_ctrl = ideal_run
    ref = ideal_log.reference_image
    first = next(k for k, im in enumerate(ideal_ctrl.images) if not np.array_equal(im, ref))
    for s in (1, 3):
        ctrl = Recorder()
        _, log = _run(ctrl, delay={"sensing_frames": s})
        # the open-loop push moves the same: the controller's images are the ideal ones, late
        assert np.array_equal(log.ee_pose, ideal_log.ee_pose)
        seen = next(k for k, im in enumerate(ctrl.images) if not np.array_equal(im, ref))
        assert seen == first + s
        for k, im in enumerate(ctrl.images):
            assert np.array_equal(im, ideal_ctrl.images[max(0, k - s)])
        assert np.array_equal(log.reference_image, ref)  # the untouched membrane, not delayed


def test_the_sensor_buffer_shows_frame_k_minus_s_and_the_first_frame_before():
    sensor = DelayedTactileSensor(Counter(), sensing_frames=3)
    sensor.connect()
    shown = [int(sensor.read().image[0, 0, 0]) for _ in range(10)]
    assert shown == [0, 0, 0, 0, 1, 2, 3, 4, 5, 6]
    assert sensor.latencies == [3] * 10
    assert sensor.read().timestamp == 7.0  # the capture time of the frame shown


def test_jitter_is_seeded_bounded_and_in_order():
    def shown(seed, s=2, j=2, n=200):
        sensor = DelayedTactileSensor(Counter(), s, j, seed)
        sensor.connect()
        for _ in range(n):
            sensor.read()
        return sensor

    a, b, c = shown(7), shown(7), shown(8)
    assert a.shown_index == b.shown_index and a.latencies == b.latencies
    assert a.latencies != c.latencies
    lat = np.array(a.latencies)
    assert lat.min() == 2 and lat.max() == 4  # sensing .. sensing + jitter, both reached
    k = np.arange(len(a.shown_index))
    idx = np.array(a.shown_index)
    assert np.all(np.diff(idx) >= 0)  # never back in time
    assert np.all((k - idx)[2:] >= 2) and np.all((k - idx)[4:] <= 4)  # first frame until then


def test_delay_line_is_in_order_and_keeps_the_newest():
    line: DelayLine[str] = DelayLine("none")
    assert line.put(0, "a", 3) == 3
    assert line.put(1, "b", 0) == 3  # cannot overtake "a"
    assert [line.get(k) for k in range(3)] == ["none"] * 3
    assert line.get(3) == "b"  # both arrived: the newest is current
    with pytest.raises(ConfigError, match=r"delay must be in \[0, 10\] frames"):
        line.put(4, "c", MAX_DELAY_FRAMES + 1)


# --- compute -----------------------------------------------------------------------------------
def _residual_steps(log, traj):
    """Steps whose sent twist differs from the reference twist (the residual in effect)."""
    diff = np.abs(log.twist[1:] - traj.twist[: log.n_steps]).max(axis=1)
    return [int(k) for k in np.nonzero(diff > 1e-12)[0]]


@pytest.mark.parametrize("d", [0, 1, 4])
def test_a_residual_decided_at_k_changes_the_command_exactly_at_k_plus_d(d):
    t, log = _run(Recorder(impulse_at=5), delay={"compute_frames": d})
    assert _residual_steps(log, t.trajectory) == [5 + d]
    assert np.nonzero(log.rate)[0].tolist() == [5 + d + 1]  # rate[k + 1]: applied at step k
    assert log.decided_rate[5] == 0.5 and np.count_nonzero(log.decided_rate) == 1
    assert (log.compute_delay_frames == d).all()
    assert log.delay.compute_frames == d


def test_a_timed_compute_delay_is_ceil_of_compute_time_over_the_period():
    assert DelayConfig(compute_from_timing=True).compute_delay(0.019, DT) == 2  # the paper's PD
    assert DelayConfig(compute_from_timing=True).compute_delay(0.0575, DT) == 4  # its d-FPC
    assert DelayConfig(compute_from_timing=True).compute_delay(2 * DT, DT) == 2
    assert DelayConfig(compute_from_timing=True).compute_delay(5.0, DT) == MAX_DELAY_FRAMES
    assert DelayConfig(compute_frames=3).compute_delay(5.0, DT) == 3
    assert PAPER_COMPUTE_FRAMES == {"open_loop": 0, "pd": 2, "dfpc": 4}


class SimClock:
    """A clock for run_push's timing of ``act``: it moves only when a controller spends time."""

    def __init__(self):
        self.t = 0.0

    def perf_counter(self):
        return self.t


def test_a_timed_compute_delay_follows_the_controllers_time_on_a_simulated_clock(monkeypatch):
    """Every step takes 40 ms (2.4 frames) on the clock run_push times act with: each residual
    takes effect 3 frames later, whatever the machine's load."""
    import strawpush.control.base as base

    clock = SimClock()
    monkeypatch.setattr(base, "time", clock)

    class Slow(Recorder):
        def act(self, obs):
            clock.t += 0.04
            return super().act(obs)

    t, log = _run(Slow(impulse_at=4), "compute_from_timing=true", duration=0.3, distance=0.03)
    np.testing.assert_allclose(log.compute_s, 0.04, rtol=1e-9)
    assert (log.compute_delay_frames == 3).all(), log.compute_delay_frames
    assert _residual_steps(log, t.trajectory) == [7]


def test_a_timed_compute_delay_follows_the_measured_wall_time():
    """Every step sleeps 40 ms: each step's delay is its measured time in whole frames (3 when
    it took under 50 ms; a loaded machine takes longer, and the delay follows what it took),
    never less, and the residual takes effect after the delay of its step."""
    spec = "compute_from_timing=true"
    t, log = _run(Recorder(impulse_at=4, sleep_s=0.04), spec, duration=0.3, distance=0.03)
    c, lag = log.compute_s, log.compute_delay_frames
    assert (c >= 0.04).all(), c
    # a decision arrives ceil(time / period) frames later, or with the one before it (in order)
    frames = np.minimum(np.ceil(c / DT - 1e-9).astype(int), MAX_DELAY_FRAMES)
    arrival = np.maximum.accumulate(np.arange(len(c)) + frames)
    np.testing.assert_array_equal(lag, arrival - np.arange(len(c)))
    assert (lag >= 3).all()
    # the residual is in effect from its arrival until the next decision's (none: same frame)
    steps = list(range(arrival[4], min(arrival[5], log.n_steps)))
    assert _residual_steps(log, t.trajectory) == steps
    if (c < 3 * DT).all():  # an unloaded machine: the 40 ms steps are 3 frames, as simulated
        assert (lag == 3).all() and steps == [7]


def test_the_controller_is_told_the_delay():
    ctrl = Recorder()
    _run(ctrl, delay="lab", duration=0.2)
    assert ctrl.context.delay == PROFILES["lab"]
    assert ctrl.context.delay.total_frames == 4
    ctrl2 = Recorder()
    _run(ctrl2, duration=0.2)
    assert ctrl2.context.delay.is_ideal and ctrl2.context.delay.total_frames == 0


# --- actuation ---------------------------------------------------------------------------------
def test_the_lag_step_response_matches_its_time_constant():
    tau = 3 * DT  # 50 ms
    act = Actuation(DT, tau=tau)
    assert act.substeps == 17  # the FCI's 1 kHz (17 sub-steps of 0.98 ms per frame)
    cmd = np.array([0, 0.1, 0, 0, 0, 1.0])
    means = [act.step(cmd)[5] for _ in range(3)]
    assert act.v[5] == pytest.approx(1 - math.exp(-1), abs=1e-12)  # 63.2 % at t = tau
    assert act.v[1] == pytest.approx(0.1 * (1 - math.exp(-1)), abs=1e-12)
    # the means integrate the continuous lag exactly: int_0^T (1 - e^(-t/tau)) dt
    T = 3 * DT
    assert sum(means) * DT == pytest.approx(T - tau * (1 - math.exp(-T / tau)), rel=1e-12)
    for m in range(3, 30):  # the exact discrete value at every frame
        assert act.v[5] == pytest.approx(1 - math.exp(-m * DT / tau), abs=1e-12)
        act.step(cmd)
    # tau between frames: 63.2 % is crossed within the frame that contains t = tau
    act = Actuation(DT, tau=0.04)
    v = [act.step(cmd) is not None and act.v[5] for _ in range(4)]
    assert v[1] < 1 - math.exp(-1) < v[2]  # frames 2 (33 ms) and 3 (50 ms) around 40 ms


def test_the_motion_generator_limits_the_acceleration():
    f = 0.2
    act = Actuation(DT, dynamics_factor=f)
    cmd = np.array([0.5, 0, 0, 0, 0, 1.0])
    act.step(cmd)
    a_rot = f * FRANKA_CARTESIAN_LIMITS["rotation"]["acceleration"]  # 5 rad/s^2
    a_lin = f * FRANKA_CARTESIAN_LIMITS["translation"]["acceleration"]  # 2.6 m/s^2
    assert act.v[5] == pytest.approx(a_rot * DT, abs=1e-12)
    assert act.v[0] == pytest.approx(a_lin * DT, abs=1e-12)
    frames = 1
    while act.v[5] < 1.0 - 1e-9:
        act.step(cmd)
        frames += 1
    assert frames == math.ceil(1.0 / (a_rot * DT))  # 12 frames to 1 rad/s


def test_the_simulated_robot_follows_the_lag():
    t = PushTask(TaskOptions(**SHORT))
    robot = LaggedRobot(t.robot, Actuation(DT, tau=0.05))
    y0 = t.physics.ee_pose()[1]
    cmd = np.array([0, 0.02, 0, 0, 0, 0])
    ys = []
    for _ in range(12):
        assert np.array_equal(robot.send_action(cmd), cmd)  # the command, not the response
        ys.append(t.physics.ee_pose()[1] - y0)
    T = 12 * DT
    expected = 0.02 * (T - 0.05 * (1 - math.exp(-T / 0.05)))
    assert ys[-1] == pytest.approx(expected, rel=0.05)
    assert robot.velocity[1] == pytest.approx(0.02 * (1 - math.exp(-T / 0.05)), rel=1e-9)


# --- ideal, profiles, bad input ----------------------------------------------------------------
def test_ideal_is_the_undelayed_loop_bit_for_bit(ideal_run):
    _, base, _ = ideal_run
    for spec in ("ideal", DelayConfig(), {"sensing_frames": 0}, PROFILES["ideal"]):
        _, log = _run(Recorder(), delay=spec)
        for key in ("ee_pose", "planned_pose", "twist", "rate", "tactile"):
            assert np.array_equal(getattr(log, key), getattr(base, key)), (spec, key)
        assert log.delay.is_ideal
    t = PushTask(TaskOptions(**SHORT), delay="ideal")
    assert t.loop.robot is t.robot and t.loop.sensor is t.sensor


def test_profiles_and_specs():
    lab = PROFILES["lab"]
    assert set(PROFILES) == {"ideal", "lab"}
    assert not lab.is_ideal and lab.total_frames == lab.sensing_frames + lab.compute_frames
    assert delay_from("lab") is lab and delay_from(None) is PROFILES["ideal"]
    d = delay_from("lab,compute_frames=4,actuation_tau=null")
    assert d.compute_frames == 4 and d.actuation_tau is None and d.sensing_frames == 2
    assert delay_from({"profile": "lab", "jitter_frames": 0}).jitter_frames == 0
    assert delay_from(lab.to_dict()) == lab.replace(name="lab")
    assert DelayConfig.from_dict(lab.to_dict()) == lab


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"actuation_tau": -0.01}, r"actuation_tau must be in \(0, 0.5\] s.*None \(null\) for no"),
        ({"actuation_tau": 0.0}, r"actuation_tau must be in \(0, 0.5\] s"),
        ({"actuation_tau": float("nan")}, "actuation_tau must be"),
        ({"sensing_frames": 1.5}, "sensing_frames must be an integer"),
        ({"compute_frames": -1}, r"compute_frames must be in \[0, 10\]"),
        ({"sensing_frames": 9, "jitter_frames": 2}, "sensing_frames \\+ delay.jitter_frames"),
        ({"dynamics_factor": 0}, r"dynamics_factor must be in \(0, 1\]"),
        ({"sensing_frame": 1}, r"unknown delay key\(s\) \['sensing_frame'\]; allowed: profile"),
        ({"profile": "lab2"}, "delay profile must be one of ideal, lab"),
        ("fast", "delay profile must be one of ideal, lab, got 'fast'"),
        ("lab,3", "followed by ,key=value overrides"),
        (3, "delay must be a profile name"),
    ],
)
def test_bad_delays_are_refused_naming_what_is_allowed(spec, match):
    with pytest.raises(ConfigError, match=match) as e:
        delay_from(spec)
    assert e.value.param == "delay"


def test_delays_are_refused_on_real_devices_and_twice(fake):
    from strawpush.robots.config import FrankaConfig
    from strawpush.robots.franka import FrankaRobot

    t = PushTask(TaskOptions(**SHORT))
    with pytest.raises(ConfigError, match="cannot run on FrankaRobot: the real robot"):
        with_delay(FrankaRobot(FrankaConfig(), backend=fake), t.sensor, PROFILES["lab"], DT)
    robot, sensor = with_delay(t.robot, t.sensor, PROFILES["lab"], DT)
    with pytest.raises(ConfigError, match="already carries a delay"):
        with_delay(robot, sensor, PROFILES["lab"], DT)
    assert with_delay(t.robot, t.sensor, PROFILES["ideal"], DT) == (t.robot, t.sensor)


# --- env and record ----------------------------------------------------------------------------
def test_the_env_takes_the_delay_options():
    base = StemPushEnv(options=SHORT)
    obs0, _ = base.reset(seed=3)
    env = StemPushEnv(options=SHORT)
    obs, _ = env.reset(seed=3, options={"delay": {"sensing_frames": 2}})
    assert env.task.delay.sensing_frames == 2
    ideal, late = [obs0["tactile"]], [obs["tactile"]]
    for _ in range(12):
        ideal.append(base.step(np.zeros(1))[0]["tactile"])
        late.append(env.step(np.zeros(1))[0]["tactile"])
    for k in range(len(late)):
        assert np.array_equal(late[k], ideal[max(0, k - 2)])
    # a residual takes effect compute_frames later; the env's default delay from its options
    env = StemPushEnv(options={**SHORT, "delay": "lab"})
    env.reset(seed=1)
    assert env.task.delay == PROFILES["lab"]
    env.reset(seed=1, options={"delay": "ideal"})
    assert env.task.delay.is_ideal
    env = StemPushEnv(options=SHORT)
    env.reset(seed=1, options={"delay": {"compute_frames": 2}})
    poses = [env.step(np.array([0.8 if k == 0 else 0.0]))[0]["ee_pose"] for k in range(4)]
    ref = StemPushEnv(options=SHORT)
    ref.reset(seed=1)
    ref_poses = [ref.step(np.zeros(1))[0]["ee_pose"] for _ in range(4)]
    assert np.array_equal(poses[1], ref_poses[1]) and not np.allclose(poses[2], ref_poses[2])
    with pytest.raises(ConfigError, match="delay profile must be one of ideal, lab"):
        env.reset(options={"delay": "fast"})
    with pytest.raises(ConfigError, match="compute_from_timing needs a timed controller"):
        env.reset(options={"delay": {"compute_from_timing": True}})
        env.step(np.zeros(1))


def test_record_refuses_delays_on_the_real_robot(tmp_path, capsys):
    out = str(tmp_path / "x")
    assert main(["record", "--robot", "franka", "--delay", "lab", "--out", out]) == 2
    err = capsys.readouterr().err
    assert "--delay lab" in err and "the real loop has its own delays" in err
    assert main(["record", "--robot", "franka", "--delay", "sensing_frames=x", "--out", out]) == 2
    assert not (tmp_path / "x").exists()


def test_generate_push_records_the_delay_it_ran_with(tmp_path):
    """`strawpush generate push --delay lab` runs the delayed loop and records the profile in the
    dataset's metadata and in each episode; an unknown profile is a one-line error."""
    import json

    from strawpush.cli import main
    from strawpush.data import Dataset

    out = tmp_path / "ds"
    assert (
        main(
            [
                "generate",
                "push",
                "--out",
                str(out),
                "--episodes",
                "1",
                "--delay",
                "lab",
                "--no-progress",
            ]
        )
        == 0
    )
    assert json.loads((out / "meta" / "info.json").read_text())["config"]["delay"] == "lab"
    _, meta = Dataset.open(out).read_item(0)
    assert meta["delay"]["name"] == "lab" and meta["delay"]["sensing_frames"] >= 1
    assert main(["generate", "push", "--out", str(tmp_path / "x"), "--delay", "warp"]) == 2
