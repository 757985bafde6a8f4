"""Panda model (DH table vs MuJoCo, joints, actuators) and the mink Cartesian velocity IK."""

from __future__ import annotations

import time

import mujoco
import numpy as np
import pytest
from dm_control import mjcf

from strawpush.core.constants import ARM_ACTUATORS, ARM_JOINTS, FLANGE_SITE
from strawpush.core.errors import ConfigError
from strawpush.scene import panda, panda_mjcf
from strawpush.scene.build import arm_model
from strawpush.scene.ik import CartesianVelocityIK
from strawpush.scene.layout import FINGER_IN_FLANGE, FINGER_MOUNT, HOME_TCP_POS

DT_CTRL = 1.0 / 60.0


def _rot_angle(R: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


def _rotz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _frame_pose(ik: CartesianVelocityIK, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and rotation of the IK's controlled frame at ``q``."""
    ik.configuration.update(np.asarray(q, dtype=float))
    d, sid = ik.configuration.data, ik.model.site(ik.frame_name).id
    return d.site_xpos[sid].copy(), d.site_xmat[sid].reshape(3, 3).copy()


def _mjcf_model() -> mujoco.MjModel:
    root = mjcf.RootElement(model="panda_test")
    root.option.integrator = "implicitfast"
    root.option.timestep = 1.0 / 600.0
    flange = panda_mjcf.add_panda(root.worldbody)
    assert flange.name == "flange"
    return mujoco.MjModel.from_xml_string(root.to_xml_string())


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return _mjcf_model()


@pytest.fixture(scope="module")
def arm_tcp() -> mujoco.MjModel:
    # the scene's IK model: the TCP is the finger frame, off the flange and turned from it
    return arm_model()


def _random_qs(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(panda.JOINT_LIMITS[:, 0], panda.JOINT_LIMITS[:, 1], size=(n, 7))


# --- model ------------------------------------------------------------------------------------
def test_fk_matches_dh(model: mujoco.MjModel) -> None:
    m = model
    d = mujoco.MjData(m)
    sid = m.site(FLANGE_SITE).id
    qadr = [m.joint(j).qposadr[0] for j in ARM_JOINTS]
    for q in _random_qs(50):
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        T = panda.dh_forward_kinematics(q)
        assert np.linalg.norm(d.site_xpos[sid] - T[:3, 3]) < 1e-3
        assert _rot_angle(d.site_xmat[sid].reshape(3, 3).T @ T[:3, :3]) < 1e-2


def test_dh_known_pose() -> None:
    # all-zero configuration: arm straight up, flange at x = a3 - a4 + a6 = 0.088
    T = panda.dh_forward_kinematics(np.zeros(7))
    np.testing.assert_allclose(T[:3, 3], [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-12)


def test_joints_actuators_and_collisions(model: mujoco.MjModel) -> None:
    assert model.nq == 7 and model.nu == 7
    for i, name in enumerate(ARM_JOINTS):
        j = model.joint(name)
        assert j.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        assert model.jnt_limited[j.id]
        np.testing.assert_allclose(j.range, panda.JOINT_LIMITS[i], atol=1e-9)
        assert model.dof_armature[j.dofadr[0]] == pytest.approx(0.1)
        a = model.actuator(ARM_ACTUATORS[i])
        assert a.trnid[0] == j.id
        np.testing.assert_allclose(a.ctrlrange, panda.JOINT_LIMITS[i], atol=1e-9)
        np.testing.assert_allclose(a.forcerange, [-panda.TORQUE_LIMITS[i], panda.TORQUE_LIMITS[i]])
    assert np.all(model.geom_contype == 0) and np.all(model.geom_conaffinity == 0)
    arm_bodies = [model.body(f"link{i}").id for i in range(1, 8)]
    np.testing.assert_allclose(model.body_gravcomp[arm_bodies], 1.0)
    np.testing.assert_allclose(model.body_mass[arm_bodies], panda.LINK_MASSES, rtol=1e-6)


def test_actuators_track(model: mujoco.MjModel) -> None:
    d = mujoco.MjData(model)
    q0 = panda.Q_HOME.copy()
    target = q0 + np.array([0.3, -0.2, 0.2, 0.3, -0.3, 0.2, 0.4])
    d.qpos[:] = q0
    d.ctrl[:] = q0
    mujoco.mj_forward(model, d)
    d.ctrl[:] = target
    assert model.opt.gravity[2] < 0.0
    for _ in range(round(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, d)
    assert np.all(np.abs(d.qpos - target) < 0.01), d.qpos - target


# --- IK ---------------------------------------------------------------------------------------
def _run_twist(ik: CartesianVelocityIK, q: np.ndarray, twist, seconds: float = 1.0):
    times = []
    for _ in range(round(seconds / DT_CTRL)):
        t0 = time.perf_counter()
        v = ik.solve(q, np.asarray(twist, dtype=float), DT_CTRL)
        times.append(time.perf_counter() - t0)
        q = q + v * DT_CTRL
    return q, float(np.median(times))


def test_ik_translation(arm_tcp: mujoco.MjModel) -> None:
    ik = CartesianVelocityIK(arm_tcp)
    q0 = panda.Q_HOME.copy()
    p0, R0 = _frame_pose(ik, q0)
    q1, t_med = _run_twist(ik, q0, [0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    p1, R1 = _frame_pose(ik, q1)
    np.testing.assert_allclose(p1 - p0, [0.0, 0.05, 0.0], atol=3e-3)
    assert _rot_angle(R0.T @ R1) < 0.01
    assert t_med < 5e-3  # typically ~0.2 ms
    print(f"median IK solve time: {t_med * 1e3:.3f} ms")


def test_ik_yaw(arm_tcp: mujoco.MjModel) -> None:
    ik = CartesianVelocityIK(arm_tcp)
    q0 = panda.Q_HOME.copy()
    p0, R0 = _frame_pose(ik, q0)
    wz = 0.5
    q1, _ = _run_twist(ik, q0, [0.0, 0.0, 0.0, 0.0, 0.0, wz])
    p1, R1 = _frame_pose(ik, q1)
    assert np.linalg.norm(p1 - p0) < 2e-3
    assert _rot_angle((_rotz(wz * 1.0) @ R0).T @ R1) < 0.01


def test_ik_respects_velocity_limits(arm_tcp: mujoco.MjModel) -> None:
    ik = CartesianVelocityIK(arm_tcp)
    v = ik.solve(panda.Q_HOME, np.array([8.0, 0.0, 0.0, 0.0, 0.0, 12.0]), DT_CTRL)
    ratio = np.abs(v) / panda.VELOCITY_LIMITS
    assert np.all(ratio <= 1.0 + 1e-6) and ratio.max() > 0.99  # a limit binds and holds


@pytest.mark.parametrize("yaw", [0.0, 0.6])
def test_solve_pose(arm_tcp: mujoco.MjModel, yaw: float) -> None:
    ik = CartesianVelocityIK(arm_tcp)
    R_t = _rotz(yaw)  # the finger frame turned about world z
    p_t = HOME_TCP_POS + np.array([0.05, -0.03, 0.04])
    q = ik.solve_pose(panda.Q_HOME, p_t, R_t)
    assert np.all(q >= panda.JOINT_LIMITS[:, 0]) and np.all(q <= panda.JOINT_LIMITS[:, 1])
    T = panda.dh_forward_kinematics(q)  # the finger frame by the DH table and the mount
    assert np.linalg.norm(T[:3, 3] + T[:3, :3] @ FINGER_MOUNT - p_t) < 1e-3
    assert _rot_angle((T[:3, :3] @ FINGER_IN_FLANGE).T @ R_t) < 0.01


def test_solve_pose_unreachable(arm_tcp: mujoco.MjModel) -> None:
    ik = CartesianVelocityIK(arm_tcp)
    with pytest.raises(ConfigError, match="did not reach"):
        ik.solve_pose(panda.Q_HOME, [2.0, 0.0, 0.5], np.eye(3), restarts=2)


def test_ik_bad_model(arm_tcp: mujoco.MjModel) -> None:
    with pytest.raises(ConfigError, match="no site"):
        CartesianVelocityIK(arm_tcp, frame_name="nope")
    with pytest.raises(ConfigError, match="no site"):
        CartesianVelocityIK(_mjcf_model())  # no TCP site


def test_ik_at_joint_limit(arm_tcp: mujoco.MjModel) -> None:
    ik = CartesianVelocityIK(arm_tcp)
    q = panda.Q_HOME.copy()
    q[4] = panda.JOINT_LIMITS[4, 1] + 1e-3  # slightly past the limit, as in simulation
    v = ik.solve(q, np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.2]), DT_CTRL)
    assert np.all(np.isfinite(v)) and v[4] <= 1e-9
