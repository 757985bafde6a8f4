"""``strawpush record``: sim, replay and (fake) Franka + camera recordings in the dataset schema."""

from __future__ import annotations

import dataclasses
import json
import sys
import time

import cv2
import gymnasium as gym
import numpy as np
import pytest

from fake_franky import check_limits, make_fake_franky
from strawpush import ENV_ID
from strawpush.cli import main
from strawpush.control.base import OpenLoop
from strawpush.control.registry import controller_names, make_controller
from strawpush.core.errors import ConfigError
from strawpush.data.store import Dataset
from strawpush.data.validate import validate
from strawpush.robots.config import CameraConfig, FrankaConfig, PushConfig
from strawpush.robots.safety import SafetyStopError
from strawpush.task.rigs import HardwareRig

SIM = ["--duration", "0.5", "--no-progress"]  # short pushes (46 frames), still with contact


def _episodes(root) -> list[tuple[dict, dict]]:
    return [(a, m) for _, a, m in Dataset.open(root).iter_items()]


@pytest.fixture(scope="module")
def sim_set(tmp_path_factory):
    root = tmp_path_factory.mktemp("rec") / "sim"
    assert main(["record", "--out", str(root), "--episodes", "2", "--zones", "1,2", *SIM]) == 0
    return root


def test_sim_recording_is_a_valid_dataset_with_ground_truth(sim_set):
    rep = validate(sim_set)
    assert rep.ok, rep.problems
    assert rep.items == 2 and rep.frames == 92
    info = json.loads((sim_set / "meta" / "info.json").read_text())
    assert info["fps"] == 60.0 and info["config"]["robot"] == "sim"
    assert info["config"]["devices"]["sim"]["zones"] == [1, 2]
    eps = _episodes(sim_set)
    for i, (a, m) in enumerate(eps):
        assert m["source"] == "sim" and m["ground_truth"] is True and m["index"] == i
        assert m["nominal_zone"] == (1, 2)[i] and m["controller"] == "open_loop"
        assert a["in_contact"].sum() > 30
        assert np.isfinite(a["stem_location_mm"][a["in_contact"]]).all()
        assert "compute_ms" not in m and "controller_estimate_mm" not in m  # arrays now
        assert (a["compute_ms"][:-1] > 0).all() and a["compute_ms"][-1] == 0
        assert not a["action_residual_rate"].any()  # open loop sends no residual
        assert np.isnan(a["controller_estimate_mm"]).all()  # and has no estimate
    # zone 1 (tip side) starts further from the lens than zone 2
    first = [a["stem_location_mm"][np.argmax(a["in_contact"])] for a, _ in eps]
    assert first[0] > first[1] + 10


def test_sim_recording_is_the_simulated_push(sim_set):
    """Episode 0 is exactly what PushTask gives when stepped by hand with the same options."""
    from strawpush.robots.config import SimRobotConfig, SimSensorConfig
    from strawpush.task.push import PushTask
    from strawpush.task.rigs import SimRig

    rig = SimRig(SimRobotConfig(zones=(1, 2), duration=0.5), SimSensorConfig())
    opts, rng = rig.task_options(0)
    task = PushTask(opts, rng=np.random.default_rng(rng.integers(0, 2**63 - 1)))
    poses = [task.observe().ee_pose]
    for _ in range(task.trajectory.n_steps):
        poses.append(task.step(0.0).ee_pose)
    a, _ = _episodes(sim_set)[0]
    np.testing.assert_allclose(a["ee_pose"], np.array(poses), atol=1e-9)
    # its reward and end flags are the env's, stepped by hand on the same options
    env = gym.make(ENV_ID)
    env.reset(options=dataclasses.asdict(opts))
    steps = [env.step(np.zeros(1))[1:4] for _ in range(task.trajectory.n_steps)]
    assert [r for r, _, _ in steps] == a["reward"][1:].tolist()
    assert [t for _, t, _ in steps] == a["terminated"][1:].tolist()  # no lost stem here
    assert not any(t for _, _, t in steps) and not a["truncated"].any()
    assert a["terminated"][-1] and not a["terminated"][:-1].any()
    assert (a["reward"][a["in_contact"]] < 0).all() and not a["reward"][~a["in_contact"]].any()


def test_sim_episodes_draw_the_benchmarks_trials(tmp_path):
    """Episode i draws its scene as bench trial i of its zone's case (the same seed): two
    episodes of one zone are two pushes, and each is that trial's push - its options are the
    trial's, its stem locations and poses those of the trial's PushTask under open loop."""
    from strawpush.bench.experiments import BenchConfig, Case, trial_options
    from strawpush.control.base import run_push
    from strawpush.task.push import PushTask

    root = tmp_path / "rec"
    argv = ["record", "--out", str(root), "--episodes", "3", "--zones", "3", "--seed", "5"]
    assert main([*argv, "--duration", "0.5", "--no-progress"]) == 0
    eps = _episodes(root)
    opts = [m["options"] for _, m in eps]
    for key in ("contact_offset", "stem_stiffness", "seed"):
        assert len({o[key] for o in opts}) == 3, key  # each episode draws its own
    a0, a1 = eps[0][0], eps[1][0]
    assert not np.array_equal(a0["stem_location_mm"], a1["stem_location_mm"], equal_nan=True)
    case = Case("I", "single", "linear", 3)
    for i, (_, m) in enumerate(eps):
        trial = trial_options(case, i, BenchConfig(seed=5)).replace(duration=0.5)
        assert m["options"] == trial.to_record(), i
    trial = trial_options(case, 1, BenchConfig(seed=5)).replace(duration=0.5)
    log = run_push(PushTask(trial).setup, OpenLoop())
    truth = np.array([c.location_mm if c.in_contact else np.nan for c in log.truth])
    np.testing.assert_array_equal(a1["stem_location_mm"], truth.astype(np.float32))
    np.testing.assert_array_equal(a1["ee_pose"], log.ee_pose)


class Wiggle(OpenLoop):
    """A residual of its own and an estimate at every other step: what the episode stores."""

    name = "wiggle"

    def act(self, obs):
        self.k = obs.k
        return 0.3 * np.sin(0.2 * obs.k)

    def estimate_mm(self):
        return 30.0 + self.k if self.k % 2 else float("nan")


def test_an_episode_stores_the_controllers_action_and_estimate(tmp_path):
    root = tmp_path / "w"
    argv = ["record", "--out", str(root), "--controller", "test_record:Wiggle", "--episodes", "2"]
    # no scene draw (each episode draws its own contact offset and stiffness otherwise): the
    # second episode repeats the first push
    still = ["--offset-mm", "0", "--stiffness-spread", "0"]
    assert main([*argv, "--zones", "1,1", *still, *SIM]) == 0
    rep = validate(root)
    # a repeat of the push differs only in the time its controller took: the same content
    assert rep.ok and "holds the same content as episodes/episode_000000.h5" in str(rep.notes)
    (a, _), (b, _) = _episodes(root)
    assert not np.array_equal(a["compute_ms"], b["compute_ms"])
    k = np.arange(len(a["timestamp"]) - 1)
    assert a["action_residual_rate"].tolist() == [*(0.3 * np.sin(0.2 * k)), 0.0]
    want = np.where(k % 2, 30.0 + k, np.nan).astype(np.float32)
    np.testing.assert_array_equal(a["controller_estimate_mm"], [*want, np.nan])


def test_rerun_resumes_and_other_options_are_refused(sim_set, tmp_path, capsys):
    import shutil

    root = tmp_path / "copy"
    shutil.copytree(sim_set, root)
    before = {p.name: p.stat().st_mtime_ns for p in (root / "episodes").iterdir()}
    argv = ["record", "--out", str(root), "--episodes", "3", "--zones", "1,2", *SIM]
    assert main(argv) == 0
    assert "3/3 episodes done (1 now, 2 before)" in capsys.readouterr().out
    after = {p.name: p.stat().st_mtime_ns for p in (root / "episodes").iterdir()}
    assert {k: after[k] for k in before} == before  # finished episodes untouched
    assert set(after) - set(before) == {"episode_000002.h5"}
    assert main(["record", "--out", str(root), "--episodes", "3", "--zones", "3", *SIM]) == 2
    assert "different config" in capsys.readouterr().err


FAIL = {"on": True}


class FailsOnThirdEpisode(OpenLoop):
    """Raises in the middle of the third episode it runs while FAIL['on']."""

    name = "flaky"
    resets = 0

    def reset(self, context):
        super().reset(context)
        type(self).resets += 1

    def act(self, obs):
        if FAIL["on"] and type(self).resets == 3 and obs.k == 20:
            raise RuntimeError("controller crashed mid-episode")
        return 0.0


def test_a_crash_mid_recording_keeps_finished_episodes_and_resumes(tmp_path, capsys):
    root = tmp_path / "crash"
    argv = ["record", "--out", str(root), "--episodes", "4", "--controller"]
    argv += ["test_record:FailsOnThirdEpisode", *SIM]
    FailsOnThirdEpisode.resets = 0
    FAIL["on"] = True
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "controller crashed mid-episode" in err and "2 finished episode(s)" in err
    ds = Dataset.open(root)
    assert ds.done() == {0, 1}
    assert not list(root.rglob("*.tmp"))
    rep = validate(root)
    assert rep.ok and rep.items == 2, rep.problems
    assert main(["dataset", "validate", str(root)]) == 0
    FAIL["on"] = False  # fixed: the same command resumes at episode 2
    assert main(argv) == 0
    assert Dataset.open(root).done() == {0, 1, 2, 3} and validate(root).ok


def test_replay_recording_resends_the_log_and_keeps_its_labels(sim_set, tmp_path):
    root = tmp_path / "replayed"
    argv = ["record", "--robot", "replay", "--replay", str(sim_set), "--episodes", "2"]
    assert main([*argv, "--out", str(root), "--no-progress"]) == 0
    assert validate(root).ok
    src, out = _episodes(sim_set), _episodes(root)
    for (a, _), (b, m) in zip(src, out, strict=True):
        np.testing.assert_array_equal(b["tactile"], a["tactile"])
        np.testing.assert_array_equal(b["ee_pose"], a["ee_pose"])
        np.testing.assert_allclose(b["twist"], a["twist"], atol=1e-12)  # open loop = the log
        np.testing.assert_array_equal(b["in_contact"], a["in_contact"])
        np.testing.assert_array_equal(b["zone"], a["zone"])
        assert m["ground_truth"] is True and m["replayed_from"].endswith(".h5")
    # a config file works as well as the options; a missing episode is a clear error
    cfg = tmp_path / "replay.json"
    cfg.write_text(json.dumps({"replay": {"path": str(sim_set), "episode": 1}}))
    one = tmp_path / "one"
    assert (
        main(
            [
                "record",
                "--robot",
                "replay",
                "--config",
                str(cfg),
                "--out",
                str(one),
                "--no-progress",
            ]
        )
        == 0
    )
    a1, _ = _episodes(sim_set)[1]
    np.testing.assert_array_equal(_episodes(one)[0][0]["tactile"], a1["tactile"])
    assert main([*argv[:-1], "5", "--out", str(tmp_path / "x"), "--no-progress"]) == 2


# --- the real-robot path, with a fake franky and a video-file camera ---------------------------
def _video(path, n=50, fps=50.0) -> str:
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (80, 60))
    for i in range(n):
        vw.write(np.full((60, 80, 3), 40 + 3 * i, np.uint8))
    vw.release()
    return str(path)


def test_franka_and_camera_recording_writes_real_episodes(tmp_path, monkeypatch, capsys):
    fake = make_fake_franky()
    monkeypatch.setitem(sys.modules, "franky", fake)
    video = _video(tmp_path / "tactile.avi")
    cfg = tmp_path / "lab.toml"
    cfg.write_text(
        "[franka]\nhost = '10.0.0.2'\nwatchdog_timeout = 0.3\n"
        "[franka.limits]\nmax_linear_speed = 0.2\n"
        f"[camera]\nsource = '{video}'\nloop = true\nreference_frames = 3\n"
        "[push]\ntrajectory = 'linear'\ndistance = 0.03\nduration = 0.3\nhold = 0.0\nzone = 2\n"
    )
    root = tmp_path / "real"
    argv = ["record", "--robot", "franka", "--config", str(cfg), "--episodes", "2", "--yes"]
    assert main([*argv, "--out", str(root), "--no-progress"]) == 0, capsys.readouterr().err
    rep = validate(root)
    assert rep.ok, rep.problems
    eps = _episodes(root)
    assert len(eps) == 2
    for a, m in eps:
        assert m["source"] == "real" and m["ground_truth"] is False and m["robot"] == "franka"
        assert len(a["timestamp"]) == 19  # 18 commands at 60 Hz + the first frame
        assert np.isnan(a["stem_location_mm"]).all() and not a["in_contact"].any()
        assert (a["zone"] == 0).all() and (a["contact_force"] == 0).all()
        assert a["tactile"].std() > 0  # real camera frames, not a blank
        dt = np.diff(a["timestamp"])
        assert np.all(dt > 0) and abs(np.median(dt) - 1 / 60) < 0.005  # paced in real time
        assert a["ee_pose"][-1, 1] - a["ee_pose"][0, 1] == pytest.approx(0.03, abs=0.004)
        assert m["camera_stats"]["frames_captured"] > 10
    robot = fake.robots[0]
    assert robot.host == "10.0.0.2"
    kinds = [e[0] for e in robot.log]
    # back home before each episode (a Cartesian move), a stop after each one, and the
    # disconnect's stop at the end
    assert kinds.count("cartesian") == 2 and kinds[-2:] == ["stop", "join"]
    assert kinds.count("velocity") == 36
    franka = FrankaConfig.from_dict({"limits": {"max_linear_speed": 0.2}})
    assert check_limits(robot, franka) == 36
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["config"]["devices"]["franka"]["host"] == "10.0.0.2"


def test_a_stale_camera_keeps_the_robot_still(tmp_path):
    from fake_camera import FakeLive

    fake = make_fake_franky()
    cam_cfg = CameraConfig(source=0, reference_frames=2, stall_timeout=1.0)
    live = FakeLive(pause_after=12)  # the camera dies after 12 frames
    rig = HardwareRig(
        FrankaConfig(), cam_cfg, PushConfig(), None, backend=fake, capture_factory=lambda s: live
    )
    with rig:
        rig.sensor.capture_reference = lambda n=None: None  # skip: we test the guard
        time.sleep(0.3)
        with pytest.raises(SafetyStopError, match="refusing to move: tactile stream stale"):
            with rig.episode(0):
                pass  # pragma: no cover
    assert "velocity" not in [e[0] for e in fake.robots[0].log]


def test_device_pairs_and_config_files_are_checked(tmp_path, capsys):
    out = str(tmp_path / "x")
    assert main(["record", "--robot", "sim", "--sensor", "camera", "--out", out]) == 2
    assert "the pairs are: --robot sim --sensor sim" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("[camera]\nfps = 'fast'\n")
    assert main(["record", "--robot", "franka", "--config", str(bad), "--out", out]) == 2
    err = capsys.readouterr().err
    assert "camera.fps must be a number or null (in [1, 1000] frames/s), got 'fast'" in err
    bad.write_text("[robot]\nhost = 'x'\n")
    assert main(["record", "--config", str(bad), "--out", out]) == 2
    assert "unknown section(s) ['robot']; allowed: sim" in capsys.readouterr().err
    bad.write_text("[sim]\nzone = 1\n")
    assert main(["record", "--config", str(bad), "--out", out]) == 2
    assert "unknown key(s) sim.zone; allowed in [sim]" in capsys.readouterr().err
    assert main(["record", "--out", out, "--zones", "4"]) == 2
    assert "sim.zones[0] must be in [1, 3], got 4 (--zones)" in capsys.readouterr().err


def test_controllers_are_found_by_name_or_path():
    assert type(make_controller("open_loop")).__name__ == "OpenLoop"
    assert isinstance(make_controller("test_record:FailsOnThirdEpisode"), FailsOnThirdEpisode)
    with pytest.raises(ConfigError, match=r"unknown controller 'nope'; available: .*open_loop"):
        make_controller("nope")
    with pytest.raises(ConfigError, match="not a Controller"):
        make_controller("collections:OrderedDict")
    with pytest.raises(ConfigError, match="cannot be imported"):
        make_controller("no_such_module:X")


def test_one_registry_for_record_and_bench(tmp_path, capsys):
    """record builds its controllers with the control package's registry; a module:Class spec
    must name a Controller subclass (issue 16: os:system was called and gave a traceback)."""
    import strawpush.collect.record as rec

    assert rec.make_controller is make_controller
    # the benchmark's controllers, and the privileged (sim-only) oracles
    assert controller_names() == ["dfpc", "open_loop", "oracle_dfpc", "oracle_frames", "pd"]
    assert isinstance(make_controller("open_loop"), OpenLoop)
    with pytest.raises(ConfigError, match="not a Controller subclass"):
        make_controller("os:system")
    with pytest.raises(ConfigError, match="takes no settings"):
        make_controller("test_record:FailsOnThirdEpisode", kp=3.0)
    out = str(tmp_path / "x")
    assert main(["record", "--out", out, "--controller", "os:system", *SIM]) == 2
    err = capsys.readouterr().err
    assert "'os:system' is a builtin_function_or_method, not a Controller" in err
    assert "Traceback" not in err


# --- CLM calibration on the real sensor ---------------------------------------------------------
def test_calibration_without_a_terminal_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    video = _video(tmp_path / "tactile.avi")
    cfg = tmp_path / "cal.toml"
    cfg.write_text(
        f"[camera]\nsource = '{video}'\nloop = true\nreference_frames = 2\n"
        "[calibration]\nlocations = 2\nspacing_mm = 10.0\nfaces_deg = [0.0]\n"
        "penetrations_mm = [1.0]\nframes = 2\n"
    )

    def closed(msg: str = "") -> str:
        raise EOFError

    monkeypatch.setattr("builtins.input", closed)
    argv = ["record", "--calibration", "--config", str(cfg), "--out", str(tmp_path / "c")]
    assert main([*argv, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no answer on standard input" in err[0], err
    assert "lift the rod" in err[0]


def test_calibration_on_the_camera_writes_a_clm_set_the_trainer_reads(tmp_path, monkeypatch):
    video = _video(tmp_path / "tactile.avi")
    cfg = tmp_path / "cal.toml"
    cfg.write_text(
        f"[camera]\nsource = '{video}'\nloop = true\nreference_frames = 2\n"
        "[calibration]\nlocations = 2\nspacing_mm = 10.0\nfaces_deg = [0.0]\n"
        "penetrations_mm = [1.0, 2.0]\nframes = 2\nsamples_per_shard = 3\n"
    )
    prompts: list[str] = []
    monkeypatch.setattr("builtins.input", lambda msg="": prompts.append(msg))
    root = tmp_path / "cal"
    argv = ["record", "--calibration", "--config", str(cfg), "--out", str(root), "--no-progress"]
    assert main(argv) == 0
    # a reference (rod lifted) per location, then one press per sample, in generate clm's order
    words = [p.split(":")[1].split()[0] for p in prompts]
    assert words == ["lift", "press", "press", "lift", "press", "press"]
    assert "32.0 mm from the lens, face +0 deg, 1 mm deep" in prompts[1]
    rep = validate(root)
    assert rep.ok and rep.kind == "clm" and rep.frames == 4, rep.problems
    items = _episodes(root)
    assert [len(a["location_mm"]) for a, _ in items] == [3, 1]
    loc = np.concatenate([a["location_mm"] for a, _ in items])
    np.testing.assert_allclose(loc, [32.0, 32.0, 42.0, 42.0])  # centred, 10 mm apart
    pen = np.concatenate([a["penetration_mm"] for a, _ in items])
    np.testing.assert_allclose(pen, [1.0, 2.0, 1.0, 2.0])
    assert all(m["source"] == "real" and m["force_measured"] is False for _, m in items)
    assert main(argv) == 0 and len(prompts) == 6  # resuming: nothing left to press
    pytest.importorskip("torch")
    from strawpush.data.torch_datasets import CLMDataset

    d = CLMDataset(root, split="all")
    assert len(d) == 4 and float(d[2]["location_mm"]) == pytest.approx(42.0)
    bad = tmp_path / "bad.toml"
    bad.write_text(f"[camera]\nsource = '{video}'\n[calibration]\nlocations = 30\n")
    assert (
        main(["record", "--calibration", "--config", str(bad), "--out", str(tmp_path / "b")]) == 2
    )


def test_the_lab_config_in_docs_hardware_md_is_valid(tmp_path):
    """The example in the docs parses and every section validates (docs stay true)."""
    from pathlib import Path

    from strawpush.robots.config import SECTIONS, load_config_file

    text = (Path(__file__).parents[1] / "docs" / "hardware.md").read_text()
    block = text.split("```toml\n", 1)[1].split("```", 1)[0]
    f = tmp_path / "lab.toml"
    f.write_text(block)
    sections = load_config_file(f)
    assert set(sections) == {"franka", "camera", "push", "calibration"}
    cfgs = {name: SECTIONS[name].from_dict(d) for name, d in sections.items()}
    assert cfgs["franka"].workspace.contains(cfgs["franka"].home_pose)
    rig = HardwareRig(cfgs["franka"], cfgs["camera"], cfgs["push"], prompt=None)
    traj = rig.trajectory(np.asarray(cfgs["franka"].home_pose))  # stays in the workspace
    assert traj.n_steps == 135 and np.abs(traj.twist[:, 1]).max() < 0.1


# --- robot safety review, items 2 and 3 ---------------------------------------------------------
def _dots(n: int, size=(48, 64)) -> np.ndarray:
    """A dim membrane with a few bright dots and sensor noise (frame ``n``): a good image."""
    rng = np.random.default_rng(n)
    img = rng.integers(0, 6, (*size, 3), dtype=np.uint8)
    for y, x in ((12, 20), (24, 32), (36, 44)):
        img[y - 2 : y + 2, x - 2 : x + 2] = 200
    return img


def _fault_of(cam, wait_s: float = 1.0) -> str:
    """Run the camera until its stream fails; what read() and frame_age() then say."""
    from strawpush.robots.camera import SensorError

    deadline = time.monotonic() + wait_s
    with cam:
        while time.monotonic() < deadline:
            try:
                cam.frame_age()
            except SensorError:
                break
            time.sleep(0.01)
        with pytest.raises(SensorError) as by_read:
            cam.read()
        with pytest.raises(SensorError) as by_age:
            cam.frame_age()
    assert str(by_read.value) == str(by_age.value)
    return str(by_read.value)


@pytest.mark.parametrize(
    ("frame", "why"),
    [
        # black after 20 good frames: the LEDs went off
        (lambda n: _dots(n) if n <= 20 else np.zeros((48, 64, 3), np.uint8), "black image"),
        # frozen: the driver delivers the same buffer again and again
        (lambda n: _dots(min(n, 20)), "frozen: 30 bit-identical images in a row"),
        # the resolution changes mid-stream
        (lambda n: _dots(n, (48, 64) if n <= 20 else (96, 128)), "from 64x48 to 128x96 after 20"),
    ],
)
def test_the_camera_fails_on_black_frozen_or_resized_frames(frame, why):
    from fake_camera import FakeLive
    from strawpush.robots.camera import CameraTactileSensor

    live = FakeLive(fps=200.0, frame=frame)
    cam = CameraTactileSensor(CameraConfig(source=0, reference_frames=2), lambda s: live)
    msg = _fault_of(cam)
    assert why in msg and "tactile camera 0" in msg, msg
    assert "reader failed" not in msg


def test_camera_content_thresholds_are_the_configured_ones():
    from fake_camera import FakeLive
    from strawpush.robots.camera import CameraTactileSensor, SensorError

    def run(frame, seconds=0.6, **cfg):
        live = FakeLive(fps=200.0, frame=frame)
        cam = CameraTactileSensor(CameraConfig(source=0, reference_frames=2, **cfg), lambda s: live)
        with cam:
            time.sleep(seconds)
            return cam.read()

    # runs of 29 identical images pass, runs of 30 do not (camera.frozen_frames = 30)
    run(lambda n: _dots((n - 1) // 29))
    with pytest.raises(SensorError, match="frozen: 30 bit-identical"):
        run(lambda n: _dots((n - 1) // 30))
    with pytest.raises(SensorError, match=r"frozen: 5 .*camera\.frozen_frames = 5"):
        run(lambda n: _dots((n - 1) // 5), frozen_frames=5)
    # a dark membrane with bright dots is not black; one whose brightest pixel is 15 is
    assert int(run(_dots, 0.1).image.max()) == 200
    dim = np.full((48, 64, 3), 15, np.uint8)
    with pytest.raises(SensorError, match=r"brightest pixel 15 < camera\.dark_level = 16"):
        run(lambda n: dim + (n % 2), 0.1)  # at connect: the first frame is black already
    assert int(run(lambda n: dim + 1 + (n % 2), 0.1, dark_level=16).image.max()) >= 16


def _camera_swap(monkeypatch, frame):
    """HardwareRig's camera reads a FakeLive source making ``frame(n)``."""
    import strawpush.robots.camera as camera_mod
    from fake_camera import FakeLive

    orig = camera_mod.CameraTactileSensor
    live = FakeLive(fps=100.0, frame=frame)

    class WithFake(orig):  # type: ignore[misc, valid-type]
        def __init__(self, config, capture_factory=None):
            super().__init__(config, capture_factory=lambda s: live)

    monkeypatch.setattr(camera_mod, "CameraTactileSensor", WithFake)
    return live


def _franka_lab(tmp_path, camera: str, duration: float = 1.0) -> list[str]:
    cfg = tmp_path / "lab.toml"
    cfg.write_text(
        "[franka]\nhost = '10.0.0.2'\nwatchdog_timeout = 0.3\n"
        f"[camera]\n{camera}reference_frames = 3\n"
        f"[push]\ntrajectory = 'linear'\ndistance = 0.03\nduration = {duration}\nhold = 0.0\n"
    )
    return ["record", "--robot", "franka", "--config", str(cfg), "--yes", "--no-progress"]


def test_record_stops_the_robot_when_the_camera_goes_black(tmp_path, monkeypatch, capsys):
    fake = make_fake_franky()
    monkeypatch.setitem(sys.modules, "franky", fake)
    live = _camera_swap(
        monkeypatch, lambda n: _dots(n) if n <= 40 else np.zeros((48, 64, 3), np.uint8)
    )
    root = tmp_path / "real"
    argv = _franka_lab(tmp_path, "source = 0\n")
    assert main([*argv, "--out", str(root)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "black image" in err[0], err
    assert "0 finished episode(s)" in err[0]
    assert Dataset.open(root).done() == set()  # nothing blind was written
    log = fake.robots[0].log
    kinds = [e[0] for e in log]
    n_vel = kinds.count("velocity")
    assert 0 < n_vel < 60  # it stopped mid-push (60 commands in the 1 s push)
    t_black = live.times[40]  # frame 41, the first black one
    t_stop = next(e[1] for e in log if e[0] == "stop" and e[1] > t_black)
    assert t_stop - t_black <= 0.1
    assert not [e for e in log if e[0] == "velocity" and e[1] > t_stop]
    assert kinds[-2:] == ["stop", "join"]  # and the disconnect's stop


class _BadAt5(OpenLoop):
    out: object = 0.0

    def act(self, obs):
        if obs.k == 5:
            if isinstance(self.out, Exception):
                raise self.out
            return self.out
        return 0.0


class ReturnsNone(_BadAt5):
    out = None


class ReturnsText(_BadAt5):
    out = "0.1"


class ReturnsTrue(_BadAt5):
    out = True


class ReturnsNaN(_BadAt5):
    out = float("nan")


class ReturnsInf(_BadAt5):
    out = np.float32("inf")


class Raises(_BadAt5):
    out = ZeroDivisionError("division by zero")


@pytest.mark.parametrize(
    ("name", "why"),
    [
        ("ReturnsNone", "returned None (NoneType); a controller must return a real finite"),
        ("ReturnsText", "returned '0.1' (str); a controller must return a real finite number"),
        ("ReturnsTrue", "returned True (bool)"),
        ("ReturnsNaN", "returned nan (float)"),
        ("ReturnsInf", "returned np.float32(inf) (float32)"),
        ("Raises", "raised ZeroDivisionError: division by zero"),
    ],
)
def test_a_controller_fault_on_the_robot_is_one_line_and_stops_it(
    tmp_path, monkeypatch, capsys, name, why
):
    fake = make_fake_franky()
    monkeypatch.setitem(sys.modules, "franky", fake)
    video = _video(tmp_path / "tactile.avi")
    argv = _franka_lab(tmp_path, f"source = '{video}'\nloop = true\n", duration=0.3)
    root = tmp_path / "real"
    assert main([*argv, "--out", str(root), "--controller", f"test_record:{name}"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err  # no traceback
    assert f"episode 0: controller 'test_record:{name}' at step 5 {why}" in err[0], err
    assert "the robot was stopped" in err[0]
    kinds = [e[0] for e in fake.robots[0].log]
    assert kinds.count("velocity") == 5  # steps 0-4; nothing computed from the bad output
    assert "stop" in kinds[kinds.index("velocity") + 5 :]  # stopped after the last one
    assert Dataset.open(root).done() == set()
