"""The simulated scene, the IK model and the DH table agree on where the finger is."""

from __future__ import annotations

import numpy as np

from strawpush.core import constants as C
from strawpush.robots.sim import _ik
from strawpush.scene.build import build_model
from strawpush.scene.layout import FINGER_IN_FLANGE, FINGER_MOUNT, HOME_TCP_POS
from strawpush.scene.panda import JOINT_LIMITS, dh_forward_kinematics
from strawpush.sim.physics import Physics


def test_finger_frame_follows_dh_kinematics_in_scene_and_ik_model():
    ph = Physics(build_model())
    ik = _ik()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])
        T = dh_forward_kinematics(q)
        p_dh = T[:3, 3] + T[:3, :3] @ FINGER_MOUNT
        R_dh = T[:3, :3] @ FINGER_IN_FLANGE
        ph.set_arm_qpos(q)
        np.testing.assert_allclose(ph.tcp_pos(), p_dh, atol=1e-6)
        np.testing.assert_allclose(ph.tcp_mat(), R_dh, atol=1e-6)
        ik.configuration.update(q)
        sid = ik.model.site(C.TCP_SITE).id
        p_ik, R_ik = ik.configuration.data.site_xpos[sid], ik.configuration.data.site_xmat[sid]
        R_ik = R_ik.reshape(3, 3)
        np.testing.assert_allclose(p_ik, p_dh, atol=1e-6)
        np.testing.assert_allclose(R_ik, R_dh, atol=1e-6)


def test_home_pose_puts_the_finger_where_the_scene_expects_it():
    ph = Physics(build_model())
    np.testing.assert_allclose(ph.tcp_pos(), HOME_TCP_POS, atol=1e-4)
    np.testing.assert_allclose(ph.tcp_mat(), np.eye(3), atol=1e-3)
    # and the arm is inside its limits with some margin
    q = ph.arm_qpos
    assert np.all(q > JOINT_LIMITS[:, 0] + 0.05) and np.all(q < JOINT_LIMITS[:, 1] - 0.05)
    assert len(C.ARM_JOINTS) == 7
