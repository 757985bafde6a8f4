"""Reference pushes: bang-bang profile, linear and circular pushes, Euler angle conventions."""

from __future__ import annotations

import numpy as np
import pytest

from strawpush.core.constants import TACTILE_FPS
from strawpush.core.errors import ConfigError
from strawpush.core.trajectories import (
    TRAJECTORY_KINDS,
    bang_bang,
    circular_push,
    euler_to_mat,
    linear_push,
    make_trajectory,
    mat_to_euler,
)

START = np.array([0.45, 0.0, 0.40, 0.0, 0.0, 0.0])
PIVOT = np.array([0.487, 0.015, 0.47])  # a stem anchor above the contact


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# --- bang-bang ---------------------------------------------------------------------------------
def test_bang_bang_endpoints_and_midpoint():
    s, ds = bang_bang(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(s, [0.0, 0.5, 1.0], atol=1e-15)
    np.testing.assert_allclose(ds, [0.0, 2.0, 0.0], atol=1e-15)


def test_bang_bang_monotonic_symmetric_peak():
    u = np.linspace(0.0, 1.0, 2001)
    s, ds = bang_bang(u)
    assert np.all(np.diff(s) >= 0)
    assert np.all(ds >= 0)
    # point symmetry of s about (0.5, 0.5) and mirror symmetry of ds about u = 0.5
    s_m, ds_m = bang_bang(1.0 - u)
    np.testing.assert_allclose(s + s_m, 1.0, atol=1e-12)
    np.testing.assert_allclose(ds, ds_m, atol=1e-12)
    assert ds.max() == pytest.approx(2.0, abs=1e-12)
    assert u[np.argmax(ds)] == pytest.approx(0.5)
    # ds is the derivative of s
    np.testing.assert_allclose(np.gradient(s, u), ds, atol=2e-3)
    # constant |acceleration| 4 on each half
    np.testing.assert_allclose(bang_bang(0.25)[0], 2 * 0.25**2)
    np.testing.assert_allclose(bang_bang(0.75)[0], 1 - 2 * 0.25**2)


def test_bang_bang_clips_outside_unit_interval():
    s, ds = bang_bang(np.array([-0.5, 1.5]))
    np.testing.assert_allclose(s, [0.0, 1.0])
    np.testing.assert_allclose(ds, [0.0, 0.0])


# --- linear push -------------------------------------------------------------------------------
@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize(("distance", "duration"), [(0.06, 2.0), (0.03, 1.5)])
def test_linear_push_profile(direction, distance, duration):
    tr = linear_push(START, distance=distance, duration=duration, direction=direction, hold=0.25)
    assert tr.kind == "linear"
    assert tr.fps == TACTILE_FPS == 60.0
    assert tr.n_steps == round((duration + 0.25) * 60)
    assert tr.pose.shape == (tr.n_steps, 6) and tr.twist.shape == (tr.n_steps, 6)
    np.testing.assert_allclose(np.diff(tr.t), 1.0 / 60.0, atol=1e-12)
    assert tr.t[0] == 0.0
    np.testing.assert_allclose(tr.pose[0], START, atol=1e-15)
    # final y offset; x, z and orientation untouched
    assert tr.pose[-1, 1] - START[1] == pytest.approx(direction * distance, abs=1e-12)
    np.testing.assert_allclose(
        tr.pose[:, [0, 2, 3, 4, 5]], START[[0, 2, 3, 4, 5]][None].repeat(tr.n_steps, 0), atol=1e-15
    )
    np.testing.assert_allclose(tr.twist[:, [0, 2, 3, 4, 5]], 0.0, atol=1e-15)
    # peak speed 2D/T, with the sign of the direction
    vy = tr.twist[:, 1]
    assert np.max(np.abs(vy)) == pytest.approx(2 * distance / duration, rel=1e-9)
    assert np.all(direction * vy >= 0)
    # at rest during the hold
    hold = tr.t >= duration
    assert hold.any()
    np.testing.assert_allclose(vy[hold], 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.pose[hold, 1], START[1] + direction * distance, atol=1e-12)


def test_linear_push_twist_integrates_to_pose():
    tr = linear_push(START, distance=0.06, duration=2.0, direction=1)
    dt = 1.0 / tr.fps
    # twist[k] is held for one frame: pose[k] - pose[0] ~ sum_{j<k} twist[j] dt
    integ = np.concatenate([np.zeros((1, 6)), np.cumsum(tr.twist[:-1] * dt, axis=0)])
    err = np.abs(integ[:, :3] - (tr.pose[:, :3] - tr.pose[0, :3]))
    assert err.max() < 1e-3
    # and the total covers the distance
    assert integ[-1, 1] == pytest.approx(0.06, abs=1e-3)


# --- circular push -----------------------------------------------------------------------------
@pytest.mark.parametrize("direction", [1, -1])
def test_circular_push_geometry(direction):
    angle = np.pi / 4
    tr = circular_push(START, PIVOT, angle=angle, duration=2.0, direction=direction)
    assert tr.kind == "circular"
    np.testing.assert_allclose(np.diff(tr.t), 1.0 / 60.0, atol=1e-12)
    np.testing.assert_allclose(tr.pose[0], START, atol=1e-12)
    r0 = np.linalg.norm(START[:3] - PIVOT)
    r = np.linalg.norm(tr.pose[:, :3] - PIVOT, axis=1)
    np.testing.assert_allclose(r, r0, atol=1e-9)
    # rotation about base x: x stays, roll changes by direction * angle, pitch/yaw stay
    np.testing.assert_allclose(tr.pose[:, 0], START[0], atol=1e-12)
    assert tr.pose[-1, 3] - START[3] == pytest.approx(direction * angle, abs=1e-9)
    np.testing.assert_allclose(tr.pose[:, 4:], 0.0, atol=1e-9)
    # a point below the pivot swings toward +y for a positive rotation about +x
    assert np.sign(tr.pose[-1, 1] - START[1]) == direction
    assert tr.pose[-1, 2] > START[2]  # and rises
    np.testing.assert_allclose(tr.twist[:, [1 + 3, 2 + 3]], 0.0, atol=1e-15)
    assert np.max(np.abs(tr.twist[:, 3])) == pytest.approx(2 * angle / 2.0, rel=1e-9)


def test_circular_push_twist_matches_finite_differences():
    tr = circular_push(START, PIVOT, angle=np.pi / 4, duration=2.0, direction=1)
    dt = 1.0 / tr.fps
    fd = (tr.pose[2:, :3] - tr.pose[:-2, :3]) / (2 * dt)
    v = tr.twist[1:-1, :3]
    peak = np.max(np.linalg.norm(v, axis=1))
    assert peak > 0.02
    assert np.max(np.abs(fd - v)) < 0.02 * peak
    fd_roll = (tr.pose[2:, 3] - tr.pose[:-2, 3]) / (2 * dt)
    assert np.max(np.abs(fd_roll - tr.twist[1:-1, 3])) < 0.02 * np.max(np.abs(tr.twist[:, 3]))
    # twist is referred to the finger origin: v = w x (p - pivot)
    w = tr.twist[:, 3:]
    np.testing.assert_allclose(tr.twist[:, :3], np.cross(w, tr.pose[:, :3] - PIVOT), atol=1e-12)


def test_circular_push_with_rotated_start():
    start = np.array([0.45, 0.0, 0.40, 0.1, 0.2, -0.3])
    tr = circular_push(start, PIVOT, angle=0.5, duration=1.0, direction=1)
    R0 = euler_to_mat(start[3:])
    Rend = euler_to_mat(tr.pose[-1, 3:])
    np.testing.assert_allclose(Rend, _rx(0.5) @ R0, atol=1e-9)


# --- Euler angles ------------------------------------------------------------------------------
def test_euler_matches_extrinsic_xyz_composition():
    rng = np.random.default_rng(1)
    for _ in range(50):
        r, p, y = rng.uniform(-np.pi, np.pi), rng.uniform(-1.5, 1.5), rng.uniform(-np.pi, np.pi)
        R = euler_to_mat(np.array([r, p, y]))
        np.testing.assert_allclose(R, _rz(y) @ _ry(p) @ _rx(r), atol=1e-12)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)


def test_euler_round_trip_random():
    rng = np.random.default_rng(0)
    rpy = np.stack(
        [
            rng.uniform(-np.pi + 1e-6, np.pi - 1e-6, 200),
            rng.uniform(-1.5, 1.5, 200),
            rng.uniform(-np.pi + 1e-6, np.pi - 1e-6, 200),
        ],
        axis=1,
    )
    for a in rpy:
        np.testing.assert_allclose(mat_to_euler(euler_to_mat(a)), a, atol=1e-9)
    # and matrix -> angles -> matrix for arbitrary rotations (incl. big pitch)
    for _ in range(50):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        if np.linalg.det(q) < 0:
            q[:, 0] *= -1
        np.testing.assert_allclose(euler_to_mat(mat_to_euler(q)), q, atol=1e-8)


# --- bad input: refused where the push settings are declared --------------------------------
@pytest.mark.parametrize(
    ("fields", "word"),
    [
        ({"distance": -1.0}, "distance"),
        ({"distance": float("nan")}, "distance"),
        ({"duration": 0.0}, "duration"),
        ({"duration": 1e4}, r"duration must be in \[0\.2, 20\] s"),
        ({"hold": -5.0}, r"hold must be in \[0, 5\] s"),
        ({"hold": 1e6}, r"hold must be in \[0, 5\] s"),
        ({"trajectory": "planner", "hold": 1e6}, "hold"),
        ({"trajectory": "circular", "hold": float("nan")}, "hold"),
        ({"distance": True}, "distance must be a number"),
        ({"distance": "abc"}, "distance"),
        ({"distance": None}, "distance"),
        ({"direction": 0}, r"direction must be \+1 or -1"),
        ({"direction": 2}, "direction"),
        ({"angle": -0.1}, "angle"),
        ({"trajectory": "zigzag"}, "trajectory"),
    ],
)
def test_bad_push_settings_raise_config_error(fields, word):
    from strawpush.core.push import PushSettings

    with pytest.raises(ConfigError, match=word):
        PushSettings(**fields)


@pytest.mark.parametrize(
    ("fields", "word"),
    [
        ({"trajectory": "circular", "pivot": (0.0, float("nan"), 0.0)}, "pivot"),
        ({"trajectory": "circular", "pivot": (0.0, 0.0)}, "pivot"),
        ({"trajectory": "circular"}, "pivot"),
    ],
)
def test_a_circular_push_needs_a_finite_pivot(fields, word):
    from strawpush.robots.config import PushConfig

    with pytest.raises(ConfigError, match=word):
        PushConfig(**fields)


def test_unknown_kind_names_allowed_kinds():
    with pytest.raises(ConfigError) as ei:
        make_trajectory("zigzag", START)
    for k in TRAJECTORY_KINDS:
        assert k in str(ei.value)


def test_make_trajectory_dispatches():
    lin = make_trajectory("linear", START, direction=-1, distance=0.02, duration=1.0)
    assert lin.kind == "linear" and lin.pose[-1, 1] == pytest.approx(-0.02)
    circ = make_trajectory("circular", START, pivot=PIVOT, angle=0.3, duration=1.0)
    assert circ.kind == "circular" and circ.pose[-1, 3] == pytest.approx(0.3)
