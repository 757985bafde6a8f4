"""SimRobot / SimTactileSensor: the device interface over the shared simulation."""

from __future__ import annotations

import copy
import subprocess
import sys

import numpy as np
import pytest

from strawpush.core import constants as C
from strawpush.core.errors import ConfigError, StrawpushError
from strawpush.robots import Observation, Robot, SimRobot, SimTactileSensor, TactileFrame
from strawpush.robots.base import DeviceNotConnectedError
from strawpush.scene import BerrySpec, SceneConfig, build_model
from strawpush.sim.physics import Physics

DT = 1.0 / C.TACTILE_FPS
#: main stem moved 12 cm along +y: the finger can move either way without touching it
FAR_STEM = SceneConfig(berries=(BerrySpec(dy=0.12),))


@pytest.fixture(scope="module")
def model():
    return build_model(SceneConfig())


@pytest.fixture(scope="module")
def far_model():
    return build_model(FAR_STEM)


@pytest.fixture
def physics(model):
    return Physics(model)


# --- connection --------------------------------------------------------------------------------
def test_use_before_connect_raises(physics):
    robot, sensor = SimRobot(physics), SimTactileSensor(physics)
    assert not robot.is_connected and not sensor.is_connected
    with pytest.raises(DeviceNotConnectedError, match="connect"):
        robot.get_observation()
    with pytest.raises(DeviceNotConnectedError):
        robot.send_action(np.zeros(6))
    with pytest.raises(DeviceNotConnectedError):
        sensor.read()
    assert physics.time == 0.0  # nothing was simulated
    assert issubclass(DeviceNotConnectedError, StrawpushError)


def test_context_manager_connects_and_disconnects(physics):
    robot = SimRobot(physics)
    with robot as r:
        assert r is robot and robot.is_connected
        robot.get_observation()
    assert not robot.is_connected
    with pytest.raises(DeviceNotConnectedError):
        robot.get_observation()
    with SimTactileSensor(physics) as s:
        assert s.is_connected
        s.read()
    assert not s.is_connected
    with pytest.raises(DeviceNotConnectedError):
        s.read()
    # disconnect also happens when the body raises
    with pytest.raises(RuntimeError), SimRobot(physics) as r2:
        raise RuntimeError("boom")
    assert not r2.is_connected
    # explicit connect / disconnect, and reconnect
    robot.connect()
    assert robot.is_connected
    robot.disconnect()
    robot.disconnect()  # idempotent
    assert not robot.is_connected


# --- observation and actions -------------------------------------------------------------------
def test_observation_shapes_and_timestamps(physics):
    with SimRobot(physics) as robot:
        assert isinstance(robot, Robot)
        obs = robot.get_observation()
        assert isinstance(obs, Observation)
        assert obs.ee_pose.shape == (6,) and obs.joint_pos.shape == (7,)
        assert obs.joint_vel.shape == (7,)
        assert obs.timestamp == 0.0
        np.testing.assert_allclose(obs.ee_pose, physics.ee_pose())
        np.testing.assert_allclose(obs.joint_pos, physics.arm_qpos)
        assert robot.control_dt == pytest.approx(DT)
        assert robot.substeps == C.PHYSICS_SUBSTEPS
        stamps = [obs.timestamp]
        for _ in range(5):
            robot.send_action(np.array([0, -0.01, 0, 0, 0, 0.0]))
            stamps.append(robot.get_observation().timestamp)
        np.testing.assert_allclose(np.diff(stamps), DT, atol=1e-6)
        assert stamps[-1] == pytest.approx(physics.time)
        # returned arrays are copies
        o = robot.get_observation()
        o.ee_pose[:] = 0
        o.joint_pos[:] = 0
        assert np.any(robot.get_observation().ee_pose != 0)
        assert np.any(robot.get_observation().joint_pos != 0)


@pytest.mark.parametrize(("steps", "ok"), [(1, True), (2, True), (2.5, False), (0.3, False)])
def test_one_action_is_one_tactile_frame_of_whole_physics_steps(model, steps, ok):
    m = copy.deepcopy(model)  # the module's model stays at its timestep
    m.opt.timestep = C.TIMESTEP / steps
    if not ok:
        with pytest.raises(ConfigError, match="whole number of physics steps"):
            SimRobot(Physics(m))
        return
    with SimRobot(Physics(m)) as robot:
        assert robot.substeps == round(steps * C.PHYSICS_SUBSTEPS)
        t0 = robot.get_observation().timestamp
        robot.send_action(np.zeros(6))
        assert robot.get_observation().timestamp - t0 == pytest.approx(DT, abs=1e-6)


def test_send_action_clips_speeds(physics):
    with SimRobot(physics) as robot:
        vmax, wmax = robot.max_linear_speed, robot.max_angular_speed
        assert vmax > 0 and wmax > 0
        # under the limits: sent unchanged
        t = np.array([0.01, -0.02, 0.005, 0.1, -0.05, 0.2])
        np.testing.assert_array_equal(robot.send_action(t), t)
        # too fast: each part scaled onto its limit, direction kept
        big = np.array([3.0, 4.0, 0.0, 0.0, 0.0, 0.0])
        sent = robot.send_action(big)
        assert np.linalg.norm(sent[:3]) == pytest.approx(vmax)
        np.testing.assert_allclose(sent[:3] / np.linalg.norm(sent[:3]), [0.6, 0.8, 0.0])
        np.testing.assert_array_equal(sent[3:], 0.0)
        spin = np.array([0.01, 0.0, 0.0, 0.0, 0.0, -5.0])
        sent = robot.send_action(spin)
        np.testing.assert_allclose(sent, [0.01, 0, 0, 0, 0, -wmax])
        both = np.array([1.0, 0, 0, 0, 2.0, 2.0])
        sent = robot.send_action(both)
        assert np.linalg.norm(sent[:3]) == pytest.approx(vmax)
        assert np.linalg.norm(sent[3:]) == pytest.approx(wmax)
        assert sent[4] == pytest.approx(sent[5])
        # the caller's array is untouched
        assert big[0] == 3.0


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros(5),
        np.zeros(7),
        np.zeros((6, 1)),
        np.array([0, np.nan, 0, 0, 0, 0]),
        np.array([0, 0, 0, np.inf, 0, 0]),
    ],
)
def test_send_action_rejects_bad_twist(physics, bad):
    with SimRobot(physics) as robot:
        with pytest.raises(ConfigError):
            robot.send_action(bad)
        assert physics.time == 0.0  # rejected before simulating


def _move(model, vy: float, seconds: float, settle: float = 0.0) -> tuple[np.ndarray, Physics]:
    p = Physics(model)
    with SimRobot(p) as robot:
        start = robot.get_observation().ee_pose
        for _ in range(round(seconds * C.TACTILE_FPS)):
            robot.send_action(np.array([0.0, vy, 0.0, 0.0, 0.0, 0.0]))
            assert not p.contact_state(0).in_contact
        for _ in range(round(settle * C.TACTILE_FPS)):
            robot.send_action(np.zeros(6))
        return robot.get_observation().ee_pose - start, p


@pytest.mark.parametrize(("which", "vy"), [("default", -0.02), ("far", 0.02), ("far", -0.02)])
def test_commanded_velocity_moves_finger(model, far_model, which, vy):
    m = model if which == "default" else far_model
    # 0.5 s at vy, then at rest until the arm has caught up with the command
    d, p = _move(m, vy, 0.5, settle=0.5)
    assert d[1] == pytest.approx(vy * 0.5, abs=1.5e-3)
    assert np.all(np.abs(d[[0, 2]]) < 1.5e-3)  # no drift across the motion
    assert np.all(np.abs(d[3:]) < 0.01)  # no rotation
    assert p.contact_state(0).force == 0.0


def test_commanded_velocity_tracked_without_lag(model):
    d, _ = _move(model, -0.02, 0.5)
    assert d[1] == pytest.approx(-0.01, abs=1.5e-3)


def test_angular_velocity_turns_finger(far_model):
    p = Physics(far_model)
    with SimRobot(p) as robot:
        start = robot.get_observation().ee_pose
        for _ in range(30):
            robot.send_action(np.array([0, 0, 0, 0, 0, 0.3]))
        for _ in range(30):
            robot.send_action(np.zeros(6))
        d = robot.get_observation().ee_pose - start
    assert d[5] == pytest.approx(0.3 * 0.5, abs=0.02)
    assert np.linalg.norm(d[:3]) < 1.5e-3  # twist referred to the finger origin: it stays put


# --- tactile sensor ----------------------------------------------------------------------------
def test_sensor_read(physics):
    with SimRobot(physics) as robot, SimTactileSensor(physics) as sensor:
        f = sensor.read()
        assert isinstance(f, TactileFrame)
        assert f.image.shape == (64, 64, 3) and f.image.dtype == np.uint8
        assert f.timestamp == physics.time == 0.0
        # untouched membrane: exactly the reference image, and not a blank frame
        np.testing.assert_array_equal(f.image, sensor.reference())
        assert f.image.max() > f.image.min()
        for _ in range(3):
            robot.send_action(np.zeros(6))
        f2 = sensor.read()
        assert f2.timestamp == physics.time
        assert f2.timestamp == pytest.approx(3 * DT, abs=1e-6)
        assert not np.shares_memory(f.image, f2.image)


def test_sensor_sees_indentation(model):
    # push the finger into the stem: the image departs from the reference
    p = Physics(model)
    with SimRobot(p) as robot, SimTactileSensor(p) as sensor:
        ref = sensor.reference().astype(int)
        for _ in range(40):
            robot.send_action(np.array([0, 0.03, 0, 0, 0, 0]))
        assert p.contact_state(0).in_contact
        assert np.abs(sensor.read().image.astype(int) - ref).sum() > 0


def test_sensor_noise_is_seeded(physics):
    from strawpush.sim.tactile import TactileRenderer, TactileStyle

    r = TactileRenderer(physics.geometry, TactileStyle(noise_std=3.0))
    a = SimTactileSensor(physics, renderer=r, rng=np.random.default_rng(1))
    b = SimTactileSensor(physics, renderer=r, rng=np.random.default_rng(1))
    c = SimTactileSensor(physics, renderer=r, rng=np.random.default_rng(2))
    with a, b, c:
        ia, ib, ic = a.read().image, b.read().image, c.read().image
    np.testing.assert_array_equal(ia, ib)
    assert np.any(ia != ic)
    assert np.any(ia != r.reference)


@pytest.mark.parametrize(
    ("bad", "why"),
    [
        ([1j] * 6, "complex"),
        (["0.1"] * 6, "text"),
        ([False] * 6, "true/false"),
        (np.zeros((1, 1)), "shape"),
        (np.zeros((6, 1)), "shape"),
        ([np.nan] * 6, "finite"),
    ],
)
def test_send_action_refuses_what_is_not_six_real_finite_numbers(physics, bad, why):
    with SimRobot(physics) as robot:
        with pytest.raises(ConfigError, match=why):
            robot.send_action(bad)
    assert physics.time == 0.0  # nothing was simulated


def test_a_huge_finite_twist_is_clipped_in_its_direction_not_zeroed(physics):
    with SimRobot(physics) as robot:
        sent = robot.send_action([0.0, 1e300, 0.0, 0.0, 0.0, -1e300])
    np.testing.assert_allclose(sent, [0, robot.max_linear_speed, 0, 0, 0, -robot.max_angular_speed])


# --- imports -----------------------------------------------------------------------------------
def test_robots_do_not_import_hardware_sdks():
    code = (
        "import sys, strawpush.robots, strawpush.robots.sim\n"
        "bad = sorted({m.split('.')[0] for m in sys.modules} & {'franky', 'torch'})\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"strawpush.robots imported {out.stdout.strip()}"
