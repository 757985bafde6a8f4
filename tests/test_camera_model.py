"""The tactile camera between the membrane and the image (strawpush.sim.camera)."""

from __future__ import annotations

import itertools

import cv2
import numpy as np
import pytest

from strawpush.bench.experiments import BenchConfig, Case, TrialSpec, run_trial
from strawpush.core.errors import ConfigError
from strawpush.robots import camera as real_camera
from strawpush.sim import camera as C
from strawpush.task.push import PushTask, TaskOptions

SHORT = TaskOptions(zone=3, duration=0.6, distance=0.02, seed=4)


def _images(camera=None, opts=SHORT, n=30) -> tuple[np.ndarray, np.ndarray]:
    t = PushTask(opts, camera=camera)
    imgs = [t.observe().image]
    while t.k < n:
        imgs.append(t.step(0.0).image)
    return np.array(imgs), t.sensor.reference()


def test_ideal_is_the_renderer_bit_for_bit():
    a, ref_a = _images()
    b, ref_b = _images("ideal")
    assert np.array_equal(a, b) and np.array_equal(ref_a, ref_b)
    cam = C.TactileCamera(C.camera_from({"profile": "real", "native_px": 64, "shot_noise": 0,
                                         "read_noise": 0, "jpeg_quality": 0, "repeat_prob": 0,
                                         "blur_px": 0, "vignetting": 0, "led_drift": 0,
                                         "shift_px": [0, 0], "rotation_deg": 0}))  # fmt: skip
    frame = a[5]
    assert cam.ideal and cam.capture(frame) is frame  # every stage off is the ideal camera


def test_the_real_camera_is_noisy_seeded_and_captures_its_reference():
    a, ref = _images("real")
    b, ref_b = _images("real")
    assert np.array_equal(a, b) and np.array_equal(ref, ref_b)  # seeded by the task's seed
    c, _ = _images("real", TaskOptions(zone=3, duration=0.6, distance=0.02, seed=5))
    assert not np.array_equal(a, c)
    _, clean_ref = _images()
    assert not np.array_equal(ref, clean_ref)  # the reference goes through the camera too
    # one still image captured again and again: the frame-to-frame change is the sensor's noise
    cam = C.TactileCamera(C.camera_from("real,repeat_prob=0"), seed=2)
    shots = np.array([cam.capture(clean_ref) for _ in range(6)], dtype=float)
    noise = np.std(np.diff(shots, axis=0)) / np.sqrt(2)
    assert 0.2 < noise < 3.0, noise
    # the captured reference is the mean of several frames: closer to their mean than one frame
    mean = shots.mean(axis=0)
    assert np.abs(cam.reference(clean_ref) - mean).mean() < np.abs(shots[0] - mean).mean()


def test_stages_act_as_physics_says():
    img = _images(n=20)[0][-1]
    jpeg = {q: C.TactileCamera(C.camera_from({"jpeg_quality": q, "native_px": 128})) for q in
            (10, 95)}  # fmt: skip
    err = {q: np.abs(c.capture(img).astype(int) - img).mean() for q, c in jpeg.items()}
    assert err[10] > 1.5 * err[95], err  # a harder compression loses more
    dark = C.TactileCamera(C.camera_from({"vignetting": 0.5})).capture(img)
    corner, centre = (0, 0), (32, 32)
    assert dark[corner].mean() < img[corner].mean()
    assert abs(int(dark[centre].mean()) - int(img[centre].mean())) <= 2
    drops = C.TactileCamera(C.camera_from({"repeat_prob": 0.5, "read_noise": 2.0}), seed=1)
    frames = [drops.capture(img) for _ in range(40)]
    repeats = sum(f is g for f, g in itertools.pairwise(frames))
    assert 8 < repeats < 32, repeats  # about half the frames arrive twice


def test_the_real_adapter_and_the_simulator_preprocess_with_one_function():
    assert real_camera.preprocess is C.preprocess
    rng = np.random.default_rng(0)
    raw = rng.integers(0, 255, size=(480, 640, 3), dtype=np.uint8)  # a real-sized frame
    out = C.preprocess(raw, crop=(80, 0, 480, 480), interpolation="lanczos")
    want = cv2.resize(raw[:, 80:560], (64, 64), interpolation=cv2.INTER_LANCZOS4)
    assert out.shape == (64, 64, 3) and out.dtype == np.uint8 and np.array_equal(out, want)
    # the simulated camera's last stage is that function on its native frame
    img = _images(n=10)[0][-1]
    m = C.camera_from({"native_px": 480})
    native = cv2.resize(img.astype(np.float32), (480, 480), interpolation=cv2.INTER_CUBIC)
    native = np.clip(native, 0, 255).round().astype(np.uint8)
    got = C.TactileCamera(m).capture(img)
    assert np.array_equal(got, C.preprocess(native, interpolation="lanczos"))


def test_specs_and_errors():
    m = C.camera_from("real,jpeg_quality=50")
    assert m.jpeg_quality == 50 and m.native_px == 480 and m.name == "custom"
    assert C.camera_from(None) is C.PROFILES["ideal"] and C.camera_from("real").name == "real"
    # a list value keeps its commas, and the overrides after it still apply
    m = C.camera_from("ideal,shift_px=[1,-0.5],read_noise=2")
    assert m.shift_px == (1.0, -0.5) and m.read_noise == 2.0 and m.native_px == 64
    with pytest.raises(ConfigError, match="shift_px"):
        C.camera_from("ideal,shift_px=[1,9]")
    with pytest.raises(ConfigError, match="camera profile must be one of ideal, real"):
        C.camera_from("phone")
    with pytest.raises(ConfigError, match="jpeg_quality"):
        C.camera_from("real,jpeg_quality=500")
    with pytest.raises(ConfigError, match=r"unknown camera key\(s\) \[.*\]; allowed: profile"):
        C.camera_from({"profile": "real", "iso": 800})


def test_a_benchmark_trial_runs_and_records_its_camera():
    spec = TrialSpec(Case("I", "single", "linear", 3), "open_loop", 0)
    real_cam = C.camera_from("real")
    real = run_trial(spec, BenchConfig(controllers={"open_loop": {}}, trials=1, camera=real_cam))
    ideal = run_trial(spec, BenchConfig(controllers={"open_loop": {}}, trials=1))
    assert real["camera"]["name"] == "real" and "camera" not in ideal
    # the camera changes the images, not the physics: the same slide in ground truth
    assert real["gt"]["max_displacement_mm"] == ideal["gt"]["max_displacement_mm"]
    assert real["clm"]["max_displacement_mm"] != ideal["clm"]["max_displacement_mm"]


def test_the_randomized_profile_draws_each_episodes_camera_around_real():
    rand, real = C.PROFILES["randomized"], C.PROFILES["real"]
    models = [C.TactileCamera(rand, seed).model for seed in range(200)]
    assert models[3] == C.TactileCamera(rand, 3).model  # seeded: the same episode, the same camera
    ideal = [m for m in models if m.is_ideal]
    assert 0.1 < len(ideal) / len(models) < 0.3  # 1 in 5 episodes sees the pristine images
    drawn = [m for m in models if not m.is_ideal]
    assert len({m.shift_px for m in drawn}) == len(drawn)  # every episode its own camera
    for m in drawn:
        assert m.randomize == 0 and m.native_px == real.native_px
        assert abs(m.exposure - 1) <= 0.15 and abs(m.rotation_deg - real.rotation_deg) <= 2
        assert 0 <= m.shot_noise <= 2 * real.shot_noise and m.jpeg_quality in (0, *range(50, 96))
    assert C.TactileCamera(real, 3).model is real  # a fixed camera draws nothing


def test_a_clm_set_can_be_recorded_through_the_randomized_camera(tmp_path):
    from strawpush.cli import main
    from strawpush.data.store import Dataset

    base = ["generate", "clm", "--locations", "2", "--spacing", "8", "--faces", "0"]
    base += ["--penetrations", "2", "--no-progress"]
    assert main([*base, "--out", str(tmp_path / "ideal")]) == 0
    assert main([*base, "--out", str(tmp_path / "rand"), "--camera", "randomized"]) == 0
    ideal, rand = Dataset.open(tmp_path / "ideal"), Dataset.open(tmp_path / "rand")
    assert "camera" not in ideal.info["config"] and rand.info["config"]["camera"] == "randomized"
    a = ideal.read_item(min(ideal.done()))[0]
    b = rand.read_item(min(rand.done()))[0]
    assert np.array_equal(a["location_mm"], b["location_mm"])  # the same presses
    assert not np.array_equal(a["tactile"], b["tactile"])  # seen through another camera


def test_the_shipped_clm_reads_a_real_camera_push():
    """The shipped CLM saw randomised cameras in training: through the `real` camera it reads a
    tip-side open-loop push within 1 mm on average (measured 0.50 mm; the CLM trained on ideal
    images only, shipped before it, read the same push at 3.05 mm)."""
    spec = TrialSpec(Case("I", "single", "linear", 1), "open_loop", 0)
    cfg = BenchConfig(controllers={"open_loop": {}}, trials=1, seed=7, camera=C.camera_from("real"))
    s = run_trial(spec, cfg)["series"]
    gt = np.array([np.nan if v is None else v for v in s["gt_mm"]])
    clm = np.array([np.nan if v is None else v for v in s["clm_mm"]])
    both = np.isfinite(gt) & np.isfinite(clm)
    assert both.sum() > 100  # the push is in contact for most of its frames
    assert np.mean(np.abs(clm[both] - gt[both])) < 1.0
