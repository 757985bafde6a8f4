"""Gymnasium environment strawpush/StemPush-v0."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import strawpush
from strawpush.core.errors import ConfigError
from strawpush.scene.finger import FingerGeometry
from strawpush.task.push import TaskOptions

# Short pushes keep the tests fast (1.0 s push + 0.25 s hold = 75 frames).
SHORT = {"duration": 1.0, "distance": 0.03}


def _make(**kw) -> gym.Env:
    return gym.make(strawpush.ENV_ID, **kw)


def _check_obs(env: gym.Env, obs: dict) -> None:
    space = env.observation_space
    assert set(obs) == {"tactile", "ee_pose"}
    assert obs["tactile"].dtype == np.uint8 and obs["tactile"].shape == (64, 64, 3)
    assert obs["ee_pose"].dtype == np.float64 and obs["ee_pose"].shape == (6,)
    assert np.all(np.isfinite(obs["ee_pose"]))
    assert space.contains(obs)


def _rollout(seed: int, actions, options=None):
    env = _make()
    obs, info = env.reset(seed=seed, options=options)
    out = [(obs, info)]
    for a in actions:
        obs, _r, term, trunc, info = env.step(np.array([a], dtype=np.float32))
        out.append((obs, info))
        if term or trunc:
            break
    env.close()
    return out


@pytest.fixture
def env():
    e = _make()
    yield e
    e.close()


# --- registration and API ----------------------------------------------------------------------
def test_registered_after_import():
    assert strawpush.ENV_ID == "strawpush/StemPush-v0"
    assert strawpush.ENV_ID in gym.registry
    env = _make()
    assert env.unwrapped.__class__.__name__ == "StemPushEnv"
    env.close()


def test_check_env_passes():
    env = _make()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # unbounded ee_pose Box warnings are expected
        check_env(env.unwrapped)
    env.close()


def test_spaces(env):
    assert env.action_space.shape == (1,)
    assert env.action_space.dtype == np.float32
    assert float(env.action_space.high[0]) == pytest.approx(env.unwrapped.max_rate)
    assert float(env.action_space.low[0]) == pytest.approx(-env.unwrapped.max_rate)


def test_observations_match_space(env):
    obs, info = env.reset(seed=0, options=SHORT)
    _check_obs(env, obs)
    assert info["step"] == 0 and info["time"] == 0.0
    for _ in range(20):
        obs, reward, term, trunc, info = env.step(env.action_space.sample())
        _check_obs(env, obs)
        assert np.isfinite(reward) and reward <= 0.0
        assert isinstance(term, bool) and isinstance(trunc, bool)
    assert info["step"] == 20
    assert info["time"] == pytest.approx(20 / 60.0, abs=1e-5)


def test_same_seed_same_actions_identical():
    acts = np.random.default_rng(0).uniform(-1, 1, size=30)
    a = _rollout(3, acts, SHORT)
    b = _rollout(3, acts, SHORT)
    assert len(a) == len(b)
    for (oa, ia), (ob, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(oa["tactile"], ob["tactile"])
        np.testing.assert_array_equal(oa["ee_pose"], ob["ee_pose"])
        assert ia == ib


def test_different_seeds_different_initial_contact():
    env = _make()
    refs = set()
    for seed in (0, 1, 2):
        _, info = env.reset(seed=seed)
        refs.add(info["reference_location_mm"])
        assert info["reference_location_mm"] == pytest.approx(
            env.unwrapped.task.reference_location_mm
        )
    assert len(refs) == 3
    # all within +-1.5 mm of the zone-3 nominal location
    nominal = 1000 * FingerGeometry().zone_location(3)
    assert all(abs(r - nominal) <= 1.5 + 1e-9 for r in refs)
    env.close()


def test_observation_arrays_do_not_share_memory(env):
    o0, _ = env.reset(seed=0, options=SHORT)
    o1, *_ = env.step(np.zeros(1, np.float32))
    o2, *_ = env.step(np.zeros(1, np.float32))
    for key in ("tactile", "ee_pose"):
        assert not np.shares_memory(o0[key], o1[key])
        assert not np.shares_memory(o1[key], o2[key])
    # mutating a returned observation does not affect the environment's state
    before = env.unwrapped.task.physics.ee_pose()
    o2["ee_pose"][:] = 1e6
    o2["tactile"][:] = 0
    np.testing.assert_array_equal(env.unwrapped.task.physics.ee_pose(), before)
    assert env.render() is None  # no render_mode
    r_env = _make(render_mode="rgb_array")
    obs, _ = r_env.reset(seed=0)
    img = r_env.render()
    np.testing.assert_array_equal(img, obs["tactile"][..., ::-1])  # RGB; the observation is BGR
    assert img.flags.c_contiguous and not np.shares_memory(img, obs["tactile"])
    assert not np.array_equal(img, obs["tactile"])  # the channels differ: the order matters
    r_env.close()


# --- reset options -----------------------------------------------------------------------------
def test_reset_options_change_task(env):
    env.reset(seed=0)
    task = env.unwrapped.task
    assert task.options.trajectory == "linear" and task.options.scene == "single"
    assert task.physics.n_plants == 1

    env.reset(seed=0, options={"trajectory": "circular"})
    task = env.unwrapped.task
    assert task.options.trajectory == "circular" and task.trajectory.kind == "circular"
    roll = task.trajectory.pose[:, 3]
    assert abs(roll[-1] - roll[0]) == pytest.approx(task.options.angle, abs=1e-6)

    env.reset(seed=0, options={"scene": "cluster"})
    assert env.unwrapped.task.options.scene == "cluster"
    assert env.unwrapped.task.physics.n_plants == 5

    env.reset(seed=0, options={"scene": "cluster", "n_berries": 3})
    assert env.unwrapped.task.physics.n_plants == 3

    geom = FingerGeometry()
    for zone in (1, 2):
        _, _info = env.reset(seed=0, options={"zone": zone})
        task = env.unwrapped.task
        assert task.options.zone == zone
        assert abs(task.reference_location - geom.zone_location(zone)) <= 0.0015 + 1e-12
        p = task.physics
        assert abs(p.to_finger(p.plant_anchor(0))[0] - task.reference_location) < 5e-4

    env.reset(seed=0, options={"direction": -1})
    task = env.unwrapped.task
    assert task.options.direction == -1
    y = task.trajectory.pose[:, 1]
    assert y[-1] - y[0] == pytest.approx(-task.options.distance, abs=1e-9)

    # options apply to that episode only
    env.reset(seed=0)
    assert env.unwrapped.task.options == TaskOptions.from_dict(
        {
            "contact_offset": env.unwrapped.task.options.contact_offset,
            "seed": env.unwrapped.task.options.seed,
        }
    )


def test_explicit_contact_offset_is_used(env):
    _, info = env.reset(seed=0, options={"contact_offset": 0.002, "zone": 3})
    nominal = 1000 * FingerGeometry().zone_location(3)
    assert info["reference_location_mm"] == pytest.approx(nominal + 2.0)


def test_constructor_options_are_defaults():
    e = _make(options={"scene": "cluster", "zone": 2})
    e.reset(seed=0)
    assert e.unwrapped.task.options.scene == "cluster" and e.unwrapped.task.options.zone == 2
    e.reset(seed=0, options={"zone": 1})
    assert e.unwrapped.task.options.scene == "cluster" and e.unwrapped.task.options.zone == 1
    e.close()


def test_unknown_option_key(env):
    with pytest.raises(ConfigError) as ei:
        env.reset(seed=0, options={"zonee": 1})
    msg = str(ei.value)
    assert "zonee" in msg
    for allowed in ("trajectory", "scene", "zone", "direction"):
        assert allowed in msg


@pytest.mark.parametrize(
    ("options", "allowed"),
    [
        ({"zone": 7}, ["1", "2", "3"]),
        ({"trajectory": "zigzag"}, ["linear", "circular"]),
        ({"scene": "forest"}, ["single", "cluster"]),
        ({"direction": 0}, ["+1", "-1"]),
        ({"n_berries": 9}, ["n_berries"]),
        ({"stem_stiffness": -1.0}, ["stem.stiffness"]),
        ({"membrane_stiffness": float("nan")}, ["options.membrane_stiffness", "finite"]),
        ({"berry_mass": 1.0}, ["berry_mass"]),
        ({"hold": 1e6}, ["options.hold", "[0, 5] s"]),
        ({"hold": -5}, ["options.hold", "[0, 5] s"]),
        ({"distance": 0.5}, ["options.distance", "[0, 0.2] m"]),
        ({"duration": 1e4}, ["options.duration", "[0.2, 20] s"]),
        ({"angle": 4.0}, ["options.angle", "rad"]),
        ({"distance": "0.05"}, ["options.distance", "a number"]),
    ],
)
def test_bad_option_values(env, options, allowed):
    with pytest.raises(ConfigError) as ei:
        env.reset(seed=0, options=options)
    for word in allowed:
        assert word in str(ei.value)


def test_bad_constructor_arguments():
    from strawpush.task.env import StemPushEnv

    with pytest.raises(ConfigError, match="render_mode"):
        StemPushEnv(render_mode="human")
    with pytest.raises(ConfigError, match="max_rate"):
        StemPushEnv(max_rate=float("nan"))
    with pytest.raises(ConfigError, match="max_rate"):
        _make(max_rate=-1.0)
    with pytest.raises(ConfigError, match="allowed"):
        _make(options={"bogus": 1})


# --- actions -----------------------------------------------------------------------------------
def test_step_before_reset_raises():
    e = _make().unwrapped
    with pytest.raises(ConfigError, match="reset"):
        e.step(np.zeros(1, np.float32))


@pytest.mark.parametrize("bad", [np.array([np.nan]), np.array([np.inf]), np.array([-np.inf])])
def test_non_finite_action_raises(env, bad):
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="finite"):
        env.unwrapped.step(bad)
    assert env.unwrapped.task.k == 0  # nothing was simulated


def test_wrong_action_shape_raises(env):
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="shape"):
        env.unwrapped.step(np.zeros(2))


@pytest.mark.parametrize(
    ("bad", "why"),
    [
        (np.array([0.1 + 0.2j]), "complex"),
        (["0.1"], "text"),
        ("0.1", "text"),
        ([True], "true/false"),
        (np.array([False]), "true/false"),
        (np.zeros((1, 1)), r"shape \(1, 1\)"),
        (0.1, r"shape \(\)"),
    ],
)
def test_an_action_must_be_one_real_finite_number(env, bad, why):
    env.reset(seed=0)
    with pytest.raises(ConfigError, match=why):
        env.unwrapped.step(bad)
    assert env.unwrapped.task.k == 0  # nothing was simulated


@pytest.mark.parametrize("bad", [[1, 2], "zone", 3])
def test_reset_options_must_be_a_dict(env, bad):
    with pytest.raises(ConfigError, match="options must be a dict"):
        env.reset(seed=0, options=bad)


def test_out_of_range_action_is_clipped():
    env = _make()
    env.reset(seed=5, options=SHORT)
    _, _, _, _, info = env.unwrapped.step(np.array([0.5]))
    assert info["action_clipped"] is False
    _, _, _, _, info = env.unwrapped.step(np.array([5.0]))
    assert info["action_clipped"] is True
    _, _, _, _, info = env.unwrapped.step(np.array([-3.0]))
    assert info["action_clipped"] is True
    env.close()
    # a clipped action acts exactly like the limit
    a = _rollout(5, [0.5, 5.0, -3.0], SHORT)
    b = _rollout(5, [0.5, 1.0, -1.0], SHORT)
    for (oa, _), (ob, _) in zip(a, b, strict=True):
        np.testing.assert_array_equal(oa["ee_pose"], ob["ee_pose"])


def test_residual_action_turns_wrist():
    n = 40
    zero = _rollout(0, [0.0] * n, SHORT)
    turn = _rollout(0, [0.5] * n, SHORT)
    yaw_zero = np.array([o["ee_pose"][5] for o, _ in zero])
    yaw_turn = np.array([o["ee_pose"][5] for o, _ in turn])
    # rotation about the finger z axis (= base z at home); without residual the yaw stays put
    assert np.max(np.abs(yaw_zero - yaw_zero[0])) < 1e-3
    assert np.all(np.diff(yaw_turn) > 0)
    # once the arm has caught up, the wrist turns at the commanded 0.5 rad/s
    rate = (yaw_turn[-1] - yaw_turn[-11]) * 60 / 10
    assert rate == pytest.approx(0.5, rel=0.05)
    # the opposite sign turns the other way
    neg = _rollout(0, [-0.5] * 10, SHORT)
    assert neg[-1][0]["ee_pose"][5] < neg[0][0]["ee_pose"][5]


# --- episodes ----------------------------------------------------------------------------------
def test_zero_action_episode_ends_with_reference_in_contact():
    env = _make()
    obs, info = env.reset(seed=0, options=SHORT)
    n_ref = env.unwrapped.task.trajectory.n_steps
    assert n_ref == round((1.0 + 0.25) * 60)
    n = 0
    touched = False
    term = trunc = False
    while not (term or trunc):
        obs, reward, term, trunc, info = env.step(np.zeros(1, np.float32))
        n += 1
        touched |= info["in_contact"]
        if info["in_contact"]:
            assert info["stem_location_mm"] is not None
            assert info["displacement_mm"] == pytest.approx(
                info["stem_location_mm"] - info["reference_location_mm"]
            )
            assert reward == pytest.approx(
                -abs(info["displacement_mm"]) / env.unwrapped.task.finger_length_mm
            )
        else:
            assert info["stem_location_mm"] is None and reward == 0.0
        assert n <= n_ref
    assert term and not trunc
    assert n == n_ref
    assert info["in_contact"]
    assert info["contact_force"] > 0
    assert "lost" not in info and "failed" not in info
    # the finger followed the reference push along +y
    assert obs["ee_pose"][1] == pytest.approx(0.03, abs=3e-3)
    # stepping past the end of the reference is refused
    with pytest.raises(ConfigError, match="reset"):
        env.unwrapped.step(np.zeros(1, np.float32))
    env.close()


def test_push_that_never_reaches_the_stem_never_touches():
    env = _make()
    env.reset(seed=0, options={**SHORT, "berry_positions": [(0.0, 0.15, 0.0)]})
    n_ref = env.unwrapped.task.trajectory.n_steps
    for _ in range(n_ref):
        obs, reward, term, _trunc, info = env.step(np.zeros(1, np.float32))
        assert not info["in_contact"] and reward == 0.0
    assert term
    assert obs["ee_pose"][1] == pytest.approx(0.03, abs=3e-3)
    env.close()


def test_minus_y_push_touches_the_mirrored_stem():
    env = _make()
    env.reset(seed=0, options={**SHORT, "direction": -1})
    touched = False
    while True:
        obs, _, term, _trunc, info = env.step(np.zeros(1, np.float32))
        touched |= info["in_contact"]
        if term:
            break
    assert touched
    assert obs["ee_pose"][1] == pytest.approx(-0.03, abs=3e-3)
    env.close()


# --- one push loop ----------------------------------------------------------------------------
@pytest.mark.parametrize("delay", ["ideal", "lab"])
def test_the_env_stepped_by_hand_is_run_push_bit_for_bit(delay):
    """The env, perf, view and snapshot step PushTask.loop, the PushLoop run_push drives: the
    same rates give the same images, poses and ground truth, bit for bit, with or without the
    lab loop's delays (sensing latency and jitter, compute delay, actuation lag)."""
    from strawpush.control.base import Controller, run_push
    from strawpush.task.push import PushTask

    opts = {**SHORT, "zone": 2, "seed": 11, "contact_offset": 0.0004}
    rates = (0.4 * np.sin(np.arange(200) / 9.0)).astype(np.float32)  # the env takes float32

    class Rates(Controller):
        def act(self, obs):
            return float(rates[obs.k])

    log = run_push(PushTask(TaskOptions(**opts)).setup, Rates(), keep_images=True, delay=delay)
    env = _make()
    obs, info = env.reset(seed=0, options={**opts, "delay": delay})
    images, poses, where = [obs["tactile"]], [obs["ee_pose"]], [info["stem_location_mm"]]
    for r in rates[: log.n_steps]:
        obs, _, term, trunc, info = env.step(np.array([r], np.float32))
        images.append(obs["tactile"])
        poses.append(obs["ee_pose"])
        where.append(info["stem_location_mm"])
        if term or trunc:
            break
    n = len(images)
    assert n == log.n_steps + 1  # the whole push, in contact to the end
    assert np.array_equal(np.array(images), log.tactile)
    assert np.array_equal(np.array(poses), log.ee_pose)
    truth = [c.location_mm if c.in_contact else None for c in log.truth]
    assert where == truth
    assert np.ptp(log.rate) > 0.5 and not np.array_equal(log.tactile[5], log.tactile[-1])
