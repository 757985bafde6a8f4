"""The package's simulated ``franky`` module (:mod:`strawpush.robots.dryrun`) with the tests'
failure injection, and a check of its log against the limits.

The simulated robot moves its end effector in lockstep: each velocity command is executed for
one control period (like SimRobot), so the tests can check positions as well as commands. Used
by test_franka.py and test_record.py; the ``fake`` fixture that installs it lives in
conftest.py.
"""

from __future__ import annotations

import itertools
import types

import numpy as np

from strawpush.core.spatial import finger_to_ee_twist, pose_to_matrix
from strawpush.robots.config import DEFAULT_TCP, FrankaConfig
from strawpush.robots.dryrun import HOME, simulated_franky

DT = 1.0 / 60.0
__all__ = ["DT", "HOME", "check_limits", "finger_commands", "make_fake_franky"]


def finger_commands(robot, tcp=DEFAULT_TCP) -> list[tuple]:
    """Every command ``robot`` logged, as ``(kind, finger twist or None, finger position after
    it or None)``: a velocity command's end-effector twist is referred back to the finger frame
    (``finger_to_ee_twist`` with the two points swapped); the position after it is the next
    velocity command's starting pose (None after the last one)."""
    tcp_m = pose_to_matrix(tcp)
    vel = [e for e in robot.log if e[0] == "velocity"]
    after = {id(e): (n[3] @ tcp_m)[:3, 3] for e, n in itertools.pairwise(vel)}
    out: list[tuple] = []
    for e in robot.log:
        if e[0] != "velocity":
            out.append((e[0], None, None))
            continue
        T = e[3]
        tw = finger_to_ee_twist(e[2], T[:3, 3], (T @ tcp_m)[:3, 3])
        out.append(("velocity", tw, after.get(id(e))))
    return out


def make_fake_franky(dt: float = DT, finger=HOME, tcp=DEFAULT_TCP) -> types.ModuleType:
    """The simulated ``franky`` module; its robots (``mod.robots``) can fail on request: host
    ``"unreachable"`` does not connect, ``fail_on_move`` is raised by ``move`` (nothing logged),
    ``fail_on_stop`` by the hard ``stop()`` (logged), and ``reported`` overrides the state it
    reports (a test's broken reading: "end_effector_pose" (4x4), "joint_position",
    "joint_velocity" (7,))."""
    mod = simulated_franky(dt, finger, tcp)
    base = mod.Robot

    class FakeRobot(base):  # type: ignore[misc, valid-type]
        def __init__(self, host):
            if host == "unreachable":
                raise RuntimeError("Network exception: Connection timeout")
            super().__init__(host)
            self.fail_on_move: Exception | None = None
            self.fail_on_stop: Exception | None = None
            self.reported: dict[str, object] = {}

        def move(self, motion, asynchronous=False, relative_dynamics_factor=None):
            if self.fail_on_move is not None:
                raise self.fail_on_move
            super().move(motion, asynchronous, relative_dynamics_factor)

        def stop(self):
            super().stop()
            if self.fail_on_stop is not None:
                raise self.fail_on_stop

        @property
        def current_cartesian_state(self):
            state = super().current_cartesian_state
            if "end_effector_pose" in self.reported:
                state.pose.end_effector_pose.matrix = self.reported["end_effector_pose"]
            return state

        @property
        def current_joint_state(self):
            r, state = self.reported, super().current_joint_state
            state.position = r.get("joint_position", state.position)
            state.velocity = r.get("joint_velocity", state.velocity)
            return state

    mod.Robot = FakeRobot  # type: ignore[attr-defined]
    return mod


def check_limits(fake_robot, cfg: FrankaConfig) -> int:
    """Assert every velocity command is within speed, acceleration and workspace limits;
    returns how many velocity commands there were."""
    lim, ws = cfg.limits, cfg.workspace
    prev = np.zeros(6)
    n = 0
    eps = 1e-9
    for kind, tw, after in finger_commands(fake_robot, cfg.tcp):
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
