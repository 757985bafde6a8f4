"""Franka Emika Panda: DH table, limits, gains and analytic forward kinematics.

Its MuJoCo model is built from these numbers by :mod:`strawpush.scene.panda_mjcf`.

Units and frames
----------------
* Lengths in metres, angles in radians, masses in kg, inertias in kg·m², torques in N·m,
  joint velocities in rad/s.
* The *base frame* is the frame of ``link0`` (the Panda's mounting plate); it coincides with
  the frame of the element the arm is attached to in
  :func:`~strawpush.scene.panda_mjcf.add_panda` (``worldbody`` → the world frame).
* Kinematics follow the manufacturer's **modified (Craig) DH** convention: the frame of link
  ``i`` is ``T_i = RotX(alpha_{i-1}) · TransX(a_{i-1}) · RotZ(q_i) · TransZ(d_i)`` relative to
  link ``i-1``; row ``i`` of the table below holds ``(a_{i-1}, d_i, alpha_{i-1})``.
* The *flange frame* is the DH frame "F": ``d = 0.107`` m along the link-7 z axis, no extra
  rotation (it is **not** the 45°-rotated Franka-hand ``EE`` frame).  Its z axis points out of
  the flange face.  In MuJoCo it is the site :data:`~strawpush.core.constants.FLANGE_SITE`, whose
  frame is exactly the DH flange frame.
* Quaternions are MuJoCo ``(w, x, y, z)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "ARMATURE",
    "DH_A",
    "DH_ALPHA",
    "DH_D",
    "FLANGE_A",
    "FLANGE_ALPHA",
    "FLANGE_D",
    "JOINT_DAMPING",
    "JOINT_LIMITS",
    "KP",
    "KV",
    "LINK0_MASS",
    "LINK_MASSES",
    "Q_HOME",
    "TORQUE_LIMITS",
    "VELOCITY_LIMITS",
    "dh_forward_kinematics",
]

_PI_2 = np.pi / 2.0

# --- modified DH table (row i: a_{i-1} [m], d_i [m], alpha_{i-1} [rad]) ----------------------
DH_A: np.ndarray = np.array([0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088])
DH_D: np.ndarray = np.array([0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0])
DH_ALPHA: np.ndarray = np.array([0.0, -_PI_2, _PI_2, _PI_2, -_PI_2, _PI_2, _PI_2])
# flange row: a_7 = 0, d_F = 0.107, alpha_7 = 0
FLANGE_A = 0.0
FLANGE_D = 0.107
FLANGE_ALPHA = 0.0

#: Joint position limits [rad], shape (7, 2) (lower, upper).
JOINT_LIMITS: np.ndarray = np.array(
    [
        [-2.8973, 2.8973],
        [-1.7628, 1.7628],
        [-2.8973, 2.8973],
        [-3.0718, -0.0698],
        [-2.8973, 2.8973],
        [-0.0175, 3.7525],
        [-2.8973, 2.8973],
    ]
)
#: Joint velocity limits [rad/s].
VELOCITY_LIMITS: np.ndarray = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
#: Joint torque limits [N·m].
TORQUE_LIMITS: np.ndarray = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
#: Link masses [kg] (Franka published values, links 1..7).
LINK_MASSES: np.ndarray = np.array(
    [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522]
)
LINK0_MASS = 0.629769

#: Position-actuator stiffness [N·m/rad] and damping [N·m·s/rad] per joint.
KP: np.ndarray = np.array([4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 500.0])
#: Damping chosen near critical (zeta ~ 1) for the arm's joint-space inertia at the home pose
#: (diag M ~ 0.65, 1.47, 0.87, 0.78, 0.11, 0.12, 0.10 kg m^2 with the finger), so stopping a
#: motion does not leave a slow overdamped creep.
KV: np.ndarray = np.array([110.0, 160.0, 110.0, 110.0, 30.0, 30.0, 15.0])
ARMATURE = 0.1  # [kg·m²] reflected rotor inertia per joint
JOINT_DAMPING = 1.0  # [N·m·s/rad] passive viscous damping per joint

#: A comfortable "ready" configuration (flange pointing down in front of the base) [rad].
Q_HOME: np.ndarray = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])

for _arr in (DH_A, DH_D, DH_ALPHA, JOINT_LIMITS, VELOCITY_LIMITS, TORQUE_LIMITS, LINK_MASSES):
    _arr.setflags(write=False)
for _arr in (KP, KV, Q_HOME):
    _arr.setflags(write=False)


# --- analytic forward kinematics --------------------------------------------------------------
def _mdh(a: float, d: float, alpha: float, theta: float) -> np.ndarray:
    """RotX(alpha) · TransX(a) · RotZ(theta) · TransZ(d) as a 4x4 homogeneous matrix."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    ct, st = np.cos(theta), np.sin(theta)
    return np.array(
        [
            [ct, -st, 0.0, a],
            [st * ca, ct * ca, -sa, -sa * d],
            [st * sa, ct * sa, ca, ca * d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_forward_kinematics(q: np.ndarray | Sequence[float]) -> np.ndarray:
    """Flange pose (4x4 homogeneous matrix, metres) in the base frame for joint angles ``q``
    (7,): the product of the DH table's link transforms and the flange row."""
    T = np.eye(4)
    for i in range(7):
        T = T @ _mdh(DH_A[i], DH_D[i], DH_ALPHA[i], q[i])
    return T @ _mdh(FLANGE_A, FLANGE_D, FLANGE_ALPHA, 0.0)
