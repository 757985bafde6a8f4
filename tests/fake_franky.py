"""A fake ``franky`` module that records every command it is sent, and checks on its log.

The fake mimics the franky-control names FrankaRobot uses and moves its end effector in
lockstep: each velocity command is executed for one control period (like SimRobot), so the
tests can check positions as well as commands. Used by test_franka.py and test_record.py; the
``fake`` fixture that installs it lives in conftest.py.
"""

from __future__ import annotations

import threading
import time
import types

import numpy as np

from strawpush.core.spatial import integrate_pose, mat_to_euler, pose_to_matrix
from strawpush.robots.config import DEFAULT_TCP, FrankaConfig

DT = 1.0 / 60.0
HOME = np.array([0.45, 0.0, 0.40, 0.0, 0.0, 0.0])


def _quat_xyzw_to_mat(q) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def make_fake_franky(dt: float = DT, finger=HOME, tcp=DEFAULT_TCP) -> types.ModuleType:
    """A stand-in for the ``franky`` module. ``mod.robots`` holds every Robot made; each has
    ``log``: ("velocity", t, ee_twist, T_before, duration_ms) / ("stop", t) / ("hard_stop", t) /
    ("join", t) / ("cartesian", t, T_target, dynamics_factor); ``reported`` overrides the state
    it reports (a test's broken reading)."""
    mod = types.ModuleType("franky")
    mod.robots = []  # type: ignore[attr-defined]
    T0 = pose_to_matrix(finger) @ np.linalg.inv(pose_to_matrix(tcp))

    class Duration:
        def __init__(self, ms):
            assert isinstance(ms, int) and ms > 0
            self.ms = ms

    class Twist:
        def __init__(self, linear=(0.0, 0.0, 0.0), angular=(0.0, 0.0, 0.0)):
            self.linear, self.angular = np.array(linear, float), np.array(angular, float)

    class CartesianVelocityMotion:
        def __init__(self, target, duration=None, *args, **kwargs):
            assert isinstance(target, Twist) and isinstance(duration, Duration)
            self.target, self.duration = target, duration

    class CartesianVelocityStopMotion:
        pass

    class Affine:
        def __init__(self, translation=(0.0, 0.0, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0)):
            self.matrix = np.eye(4)
            self.matrix[:3, :3] = _quat_xyzw_to_mat(np.asarray(quaternion, float))
            self.matrix[:3, 3] = translation

    class CartesianMotion:
        def __init__(self, target, reference_type=None):
            self.target = target

    class FakeRobot:
        def __init__(self, host):
            if host == "unreachable":
                raise RuntimeError("Network exception: Connection timeout")
            mod.robots.append(self)
            self.host = host
            self.log: list[tuple] = []
            self.T = T0.copy()
            self.recovered = 0
            self.fail_on_move: Exception | None = None
            self.fail_on_stop: Exception | None = None  # the hard stop() raises it (logged)
            self.relative_dynamics_factor = 1.0
            #: state fields reported instead of the true ones (a broken sensor in a test):
            #: "end_effector_pose" (4x4), "joint_position", "joint_velocity" (7,)
            self.reported: dict[str, object] = {}
            self._lock = threading.Lock()

        def recover_from_errors(self):
            self.recovered += 1

        def move(self, motion, asynchronous=False, relative_dynamics_factor=None):
            with self._lock:
                t = time.monotonic()
                if self.fail_on_move is not None:
                    raise self.fail_on_move
                if isinstance(motion, CartesianVelocityMotion):
                    assert asynchronous
                    tw = np.concatenate([motion.target.linear, motion.target.angular])
                    self.log.append(("velocity", t, tw, self.T.copy(), motion.duration.ms))
                    pose = integrate_pose(
                        np.concatenate([self.T[:3, 3], mat_to_euler(self.T[:3, :3])]), tw, dt
                    )
                    self.T = pose_to_matrix(pose)
                elif isinstance(motion, CartesianVelocityStopMotion):
                    self.log.append(("stop", t))
                elif isinstance(motion, CartesianMotion):
                    self.log.append(
                        ("cartesian", t, motion.target.matrix, relative_dynamics_factor)
                    )
                    self.T = motion.target.matrix.copy()
                else:  # pragma: no cover
                    raise TypeError(motion)

        def join_motion(self):
            self.log.append(("join", time.monotonic()))

        def stop(self):
            self.log.append(("hard_stop", time.monotonic()))
            if self.fail_on_stop is not None:
                raise self.fail_on_stop

        @property
        def current_cartesian_state(self):
            ee = types.SimpleNamespace(matrix=self.reported.get("end_effector_pose", self.T.copy()))
            return types.SimpleNamespace(pose=types.SimpleNamespace(end_effector_pose=ee))

        @property
        def current_joint_state(self):
            r = self.reported
            return types.SimpleNamespace(
                position=r.get("joint_position", [0.1] * 7),
                velocity=r.get("joint_velocity", [0.0] * 7),
            )

    for name, obj in {
        "Duration": Duration,
        "Twist": Twist,
        "CartesianVelocityMotion": CartesianVelocityMotion,
        "CartesianVelocityStopMotion": CartesianVelocityStopMotion,
        "Affine": Affine,
        "CartesianMotion": CartesianMotion,
        "Robot": FakeRobot,
    }.items():
        setattr(mod, name, obj)
    return mod


def finger_commands(fake_robot, tcp=DEFAULT_TCP):
    """Every command the fake received, as (kind, t, finger twist or None, finger pos after)."""
    tcp_m = pose_to_matrix(tcp)
    out = []
    for i, e in enumerate(fake_robot.log):
        if e[0] != "velocity":
            out.append((e[0], e[1], None, None))
            continue
        _, t, tw, T, _ms = e
        p_ee, p_f = T[:3, 3], (T @ tcp_m)[:3, 3]
        v_f = tw[:3] + np.cross(tw[3:], p_f - p_ee)
        nxt = next((x for x in fake_robot.log[i + 1 :] if x[0] == "velocity"), None)
        after = None if nxt is None else (nxt[3] @ tcp_m)[:3, 3]
        out.append(("velocity", t, np.concatenate([v_f, tw[3:]]), after))
    return out


def check_limits(fake_robot, cfg: FrankaConfig) -> int:
    """Assert every velocity command is within speed, acceleration and workspace limits;
    returns how many velocity commands there were."""
    lim, ws = cfg.limits, cfg.workspace
    prev = np.zeros(6)
    n = 0
    eps = 1e-9
    for kind, _t, tw, after in finger_commands(fake_robot, cfg.tcp):
        if kind in ("stop", "hard_stop"):
            prev = np.zeros(6)
            continue
        if kind != "velocity":
            continue
        n += 1
        assert np.linalg.norm(tw[:3]) <= lim.max_linear_speed + eps
        assert np.linalg.norm(tw[3:]) <= lim.max_angular_speed + eps
        assert np.linalg.norm(tw[:3] - prev[:3]) <= lim.max_linear_accel * cfg.control_dt + eps
        assert np.linalg.norm(tw[3:] - prev[3:]) <= lim.max_angular_accel * cfg.control_dt + eps
        if after is not None:
            assert ws.contains(after, margin=1e-5), after
        prev = tw
    return n
