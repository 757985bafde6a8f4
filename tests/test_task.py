"""PushTask: options, berry placement, residual twist geometry, instability reporting."""

from __future__ import annotations

import numpy as np
import pytest

from strawpush.core.errors import ConfigError, PhysicsError
from strawpush.core.spatial import residual_twist
from strawpush.task.push import PushTask, TaskOptions


def _residual(task: PushTask, rate: float) -> np.ndarray:
    """The twist of a residual rotation ``rate`` about the task's contact line, now."""
    return residual_twist(rate, task.physics.ee_pose(), task.pivot_finger, task.setup.facing)


def test_berry_positions_place_the_plants():
    pos = [(0.0, 0.0, 0.0), (0.03, 0.04, 0.0), (-0.02, -0.03, 0.01)]
    task = PushTask(TaskOptions(scene="cluster", berry_positions=pos))
    ph = task.physics
    assert ph.n_plants == 3
    a0 = ph.plant_anchor(0)
    for k, p in enumerate(pos):
        np.testing.assert_allclose(ph.plant_anchor(k) - a0, p, atol=1e-9)


@pytest.mark.parametrize("bad", [[], [(0, 0)], [("a", 0, 0)], 5, [(0, 0, 0), (0.5, 0, 0)]])
def test_bad_berry_positions_are_rejected(bad):
    with pytest.raises(ConfigError, match="berr"):
        TaskOptions(scene="cluster", berry_positions=bad)


def test_residual_twist_rotates_about_the_contact_line():
    task = PushTask(TaskOptions())
    tw = _residual(task, 0.5)
    # angular part: 0.5 rad/s about the finger z axis (vertical at home)
    np.testing.assert_allclose(tw[3:], [0, 0, 0.5], atol=1e-4)
    # the pivot (reference contact point) does not move: v_pivot = v_tcp + w x (p - p_tcp) = 0
    p = task.physics.to_world(task.pivot_finger)
    v_pivot = tw[:3] + np.cross(tw[3:], p - task.physics.tcp_pos())
    np.testing.assert_allclose(v_pivot, 0.0, atol=1e-12)
    # and after turning, the pivot point stays put in the world (within tracking error)
    p0 = task.physics.to_world(task.pivot_finger)
    for _ in range(30):
        task.robot.send_action(_residual(task, 0.5))
    assert np.linalg.norm(task.physics.to_world(task.pivot_finger) - p0) < 1e-3
    assert task.physics.ee_pose()[5] == pytest.approx(0.25, abs=0.02)


def test_unstable_physics_is_reported_not_returned():
    import gymnasium as gym

    import strawpush  # noqa: F401

    env = gym.make("strawpush/StemPush-v0").unwrapped
    env.reset(seed=0)
    env.step(np.zeros(1, np.float32))
    # blow the simulation up: a NaN in the state is what an unstable integration leaves
    env.task.physics.data.qvel[-1] = np.nan
    obs, _, terminated, _, info = env.step(np.zeros(1, np.float32))
    assert terminated and "failed" in info and "unstable" in info["failed"]
    assert np.all(np.isfinite(obs["ee_pose"]))  # the last valid observation, not garbage
    task = PushTask(TaskOptions())
    task.physics.data.qvel[0] = 1e6
    with pytest.raises(PhysicsError, match=r"unstable|diverged"):
        task.step(0.0)


def test_finished_push_cannot_be_stepped():
    task = PushTask(TaskOptions(duration=0.2, hold=0.0, distance=0.001))
    while task.k < task.trajectory.n_steps:
        task.step(0.0)
    with pytest.raises(ConfigError, match="complete"):
        task.step(0.0)


def test_push_settings_are_declared_once_with_bounds():
    """TaskOptions and the device configs share PushSettings' fields, defaults and ranges."""
    from strawpush.core.push import PushSettings
    from strawpush.robots.config import PushConfig, SimRobotConfig

    keys = PushSettings.field_names()
    assert keys == ("trajectory", "direction", "distance", "angle", "duration", "hold")
    for cls in (TaskOptions, PushConfig, SimRobotConfig):
        assert issubclass(cls, PushSettings) and cls.field_names()[: len(keys)] == keys
        for k in keys:
            assert getattr(cls(), k) == getattr(PushSettings(), k)
    import dataclasses

    for f in dataclasses.fields(PushSettings):
        if f.type == "float":
            assert f.metadata["lo"] is not None and f.metadata["hi"] is not None, f.name


@pytest.mark.parametrize("hold", [1e6, -5.0, float("inf")])
def test_hold_is_bounded(hold):
    with pytest.raises(ConfigError, match=r"options\.hold must be in \[0, 5\] s"):
        TaskOptions(hold=hold)


def test_options_read_back_from_their_record():
    opts = TaskOptions(zone=2, finger={"membrane": "pins", "dots": "pins"}, seed=5)
    rec = opts.to_record()
    assert rec["membrane_model"] == "pins" and "finger" not in rec
    assert TaskOptions.from_record(rec) == opts
