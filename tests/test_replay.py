"""ReplayRobot / ReplaySensor: a recorded episode played back in lockstep."""

from __future__ import annotations

import numpy as np
import pytest

from strawpush.collect.generate_push import GeneratorConfig, make_episode
from strawpush.control import run_push
from strawpush.control.base import Controller, ControlObservation, OpenLoop
from strawpush.core.errors import ConfigError
from strawpush.data.replay import open_replay, read_episode
from strawpush.data.store import Dataset
from strawpush.robots import ReplayConfig, Robot, TactileSensor
from strawpush.robots.base import DeviceNotConnectedError
from strawpush.robots.replay import ReplayEndError, ReplayEpisode, ReplayRobot, ReplaySensor
from strawpush.task.loop import PushSetup


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """Two short simulated episodes with a random residual rotation in their commands."""
    root = tmp_path_factory.mktemp("replay") / "ds"
    cfg = GeneratorConfig(
        seed=3, mix=(("linear", 1.0),), residual_fraction=1.0, randomize_scene=False
    )
    ds = Dataset.create(root, "push", cfg.to_json(), fps=60.0)
    for i in range(2):
        arrays, attrs = make_episode(cfg, i)
        ds.write_item(i, arrays, attrs)
    return ds


class Recorder(Controller):
    """Remembers the images and poses it was shown."""

    def reset(self, context):
        super().reset(context)
        self.images, self.poses = [], []

    def act(self, obs: ControlObservation) -> float:
        self.images.append(obs.image.copy())
        self.poses.append(obs.ee_pose.copy())
        return 0.0


def test_each_command_advances_one_frame(dataset):
    arrays, _ = dataset.read_item(0)
    robot, sensor = open_replay(ReplayConfig(path=str(dataset.root), episode=0))
    assert isinstance(robot, Robot) and isinstance(sensor, TactileSensor)
    with pytest.raises(DeviceNotConnectedError):
        robot.send_action(np.zeros(6))
    with robot, sensor:
        np.testing.assert_array_equal(sensor.read().image, arrays["tactile"][0])
        np.testing.assert_array_equal(sensor.reference(), arrays["tactile"][0])
        obs = robot.get_observation()
        np.testing.assert_array_equal(obs.ee_pose, arrays["ee_pose"][0])
        assert np.isnan(obs.joint_pos).all()
        sensor.read()  # reading does not advance
        np.testing.assert_array_equal(sensor.read().image, arrays["tactile"][0])
        sent = robot.send_action(np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.1]))
        f1 = sensor.read()
        np.testing.assert_array_equal(f1.image, arrays["tactile"][1])
        assert f1.timestamp == arrays["timestamp"][1]
        np.testing.assert_array_equal(robot.get_observation().ee_pose, arrays["ee_pose"][1])
        assert len(robot.commands) == 1 and np.array_equal(robot.commands[0], sent)
        # a command beyond the speed limit is recorded as the clipped command it would be
        robot.send_action(np.array([0.0, 5.0, 0.0, 0.0, 0.0, 0.0]))
        assert np.linalg.norm(robot.commands[-1][:3]) == pytest.approx(robot.max_linear_speed)


def test_open_loop_replay_resends_the_logged_commands(dataset):
    arrays, _ = dataset.read_item(1)
    ep = read_episode(dataset.root, 1)

    robot, sensor = ReplayRobot(ep), ReplaySensor(ep)
    traj = ep.trajectory()
    assert traj.n_steps == len(arrays["timestamp"]) - 1 and traj.fps == 60.0
    rec = Recorder()
    with robot, sensor:
        setup = PushSetup(robot, sensor, traj, np.zeros(3), truth=ep.labels, loop="replay")
        log = run_push(setup, rec, keep_images=True)
    logged = arrays["twist"][1:]
    assert np.abs(logged[:, 5]).max() > 0.01  # the log has a residual rotation in it
    np.testing.assert_allclose(np.array(robot.commands), logged, atol=1e-12)
    np.testing.assert_array_equal(log.tactile, arrays["tactile"])
    np.testing.assert_array_equal(log.ee_pose, arrays["ee_pose"])
    np.testing.assert_allclose(log.timestamp, arrays["timestamp"] - arrays["timestamp"][0])
    # the controller saw frame k at step k
    np.testing.assert_array_equal(np.array(rec.images), arrays["tactile"][:-1])
    np.testing.assert_array_equal(np.array(rec.poses), arrays["ee_pose"][:-1])
    inc = np.array([t.in_contact for t in log.truth])
    np.testing.assert_array_equal(inc, arrays["in_contact"])
    assert inc.any()
    # one more command than the log has frames for is an error
    with robot, sensor:
        for _ in range(traj.n_steps):
            robot.send_action(np.zeros(6))
        with pytest.raises(ReplayEndError, match=r"at most \d+ commands"):
            robot.send_action(np.zeros(6))
    assert ep.source == "sim" and ep.has_ground_truth


def test_replay_runs_any_controller_in_lockstep(dataset):
    """A controller that rotates: its commands differ from the log, the frames do not."""

    class Turn(OpenLoop):
        def act(self, obs):
            return 0.3

    arrays, _ = dataset.read_item(0)
    ep = read_episode(dataset.item_path(0))  # an episode file works too

    robot, sensor = ReplayRobot(ep), ReplaySensor(ep)
    with robot, sensor:
        setup = PushSetup(
            robot, sensor, ep.trajectory(), np.array([0.037, 0.01, 0.0]), loop="replay"
        )
        log = run_push(setup, Turn())
    diff = np.array(robot.commands) - arrays["twist"][1:]
    assert np.abs(diff[:, 5]).max() > 0.2  # its own rotation on top of the logged commands
    np.testing.assert_array_equal(log.ee_pose, arrays["ee_pose"])


def test_bad_replay_sources_are_clear_errors(dataset, tmp_path):
    with pytest.raises(ConfigError, match="neither an episode file nor a dataset folder"):
        read_episode(tmp_path / "missing")
    with pytest.raises(ConfigError, match=r"has no episode 7; it has 0..1 \(2 episodes\)"):
        read_episode(dataset.root, 7)
    with pytest.raises(ConfigError, match=r"replay\.path is required"):
        ReplayConfig()
    with pytest.raises(ConfigError, match=r"replay\.episode must be in \[0, 1000000\]"):
        ReplayConfig(path="x", episode=-1)
    clm = Dataset.create(tmp_path / "clm", "clm", {"x": 1})
    with pytest.raises(ConfigError, match="'clm' dataset; replay needs push"):
        read_episode(clm.root)


def test_an_episode_is_built_from_plain_arrays(dataset):
    """The robots layer plays arrays back; reading the file is the data layer's."""
    arrays, meta = dataset.read_item(0)
    ep = ReplayEpisode(arrays, meta)
    assert ep.path is None and ep.n_frames == len(arrays["timestamp"]) and ep.fps == 60.0
    robot, sensor = ReplayRobot(ep), ReplaySensor(ep)
    with robot, sensor:
        robot.send_action(np.zeros(6))
        np.testing.assert_array_equal(sensor.read().image, arrays["tactile"][1])
    with pytest.raises(ConfigError, match=r"lacks the array\(s\) \['twist'\]"):
        ReplayEpisode({k: v for k, v in arrays.items() if k != "twist"}, meta)
    with pytest.raises(ConfigError, match="at least 2"):
        ReplayEpisode({k: v[:1] for k, v in arrays.items()}, meta)
    short = {**arrays, "zone": arrays["zone"][:-1]}
    with pytest.raises(ConfigError, match=r"\['zone'\] do not have one row per frame"):
        ReplayEpisode(short, meta)


def test_the_replay_rig_takes_the_recorded_contact_line_or_refuses(dataset):
    """A generated episode's contact line is its PushTask's (the reference contact, the stem's
    radius); one that records neither it nor the reference contact is refused."""
    from strawpush.task.push import PushTask, TaskOptions
    from strawpush.task.rigs import ReplayRig

    arrays, meta = dataset.read_item(0)
    episodes = {0: meta, 1: {k: v for k, v in meta.items() if k != "reference_location_mm"}}
    rig = ReplayRig(ReplayConfig(path="x"), lambda path, i: ReplayEpisode(arrays, episodes[i]))
    task = PushTask(TaskOptions.from_record(meta["options"]))
    with rig.episode(0) as setup:
        np.testing.assert_array_equal(setup.pivot_finger, task.pivot_finger)
    with pytest.raises(ConfigError, match="neither its contact line") as e, rig.episode(1):
        pass
    assert e.value.param == "replay"
