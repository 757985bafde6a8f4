"""CameraTactileSensor on small video files written by the tests, and on fake live captures."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from fake_camera import FakeLive
from strawpush.core.errors import ConfigError, StrawpushError
from strawpush.robots.base import DeviceNotConnectedError, TactileSensor
from strawpush.robots.camera import CameraTactileSensor, SensorError, SensorStalledError
from strawpush.robots.config import CameraConfig
from strawpush.sim.camera import preprocess

FPS = 50.0


def _level(i: int) -> int:
    return 20 + 4 * i


def _index(img: np.ndarray) -> int:
    """Frame index encoded as a uniform grey level (robust to MJPG)."""
    return round((float(img[24:40, 24:40].mean()) - 20) / 4)


def _write_video(path, n: int, fps: float = FPS, levels=None, size=(96, 128)) -> str:
    h, w = size
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (w, h))
    assert vw.isOpened()
    for i in range(n):
        v = _level(i) if levels is None else levels[i]
        vw.write(np.full((h, w, 3), v, np.uint8))
    vw.release()
    return str(path)


@pytest.fixture
def video(tmp_path):
    return _write_video(tmp_path / "tactile.avi", 55)


# --- pure image processing ---------------------------------------------------------------------
def test_preprocess_crops_rotates_masks_and_resizes():
    raw = np.zeros((120, 160, 3), np.uint8)
    raw[10:30, 100:120] = (0, 0, 255)  # a red patch inside the crop's top-left corner area
    crop = (100, 10, 40, 40)  # x, y, w, h
    out = preprocess(raw, crop)
    assert out.shape == (64, 64, 3) and out.dtype == np.uint8
    # the patch covers the crop's top-left quarter -> the output's top-left quarter is red
    assert out[:30, :30, 2].min() > 200 and out[34:, 34:].max() == 0
    rot = preprocess(raw, crop, rotate=90)  # clockwise: top-left goes to top-right
    assert rot[:30, 34:, 2].min() > 200 and rot[:30, :30].max() == 0
    full = np.full((120, 160, 3), 200, np.uint8)
    yy, xx = np.mgrid[0:64, 0:64]
    mask = (xx - 31.5) ** 2 + (yy - 31.5) ** 2 <= 20**2
    masked = preprocess(full, None, mask=mask)  # centred square crop by default
    assert masked[0, 0].max() == 0 and masked[32, 32].min() == 200
    grey = preprocess(np.full((50, 50), 77, np.uint8))
    assert grey.shape == (64, 64, 3) and int(grey[5, 5, 0]) == 77
    with pytest.raises(SensorError, match=r"exceeds the 160x120"):
        preprocess(raw, (150, 0, 40, 40))


# --- video files -------------------------------------------------------------------------------
def test_file_plays_at_native_fps_and_read_serves_the_newest_frame(video):
    cfg = CameraConfig(source=video, reference_frames=2)
    with CameraTactileSensor(cfg) as cam:
        assert isinstance(cam, TactileSensor)
        t_start = time.monotonic()
        f0 = cam.read()
        assert f0.image.shape == (64, 64, 3) and f0.image.dtype == np.uint8
        i0 = _index(f0.image)
        time.sleep(0.3)
        f1 = cam.read()
        i1 = _index(f1.image)
        elapsed = time.monotonic() - t_start
        # the newest frame, not the next one: ~15 frames went by at 50 fps
        assert abs((i1 - i0) - elapsed * FPS) <= 4, (i0, i1, elapsed)
        assert f1.timestamp > f0.timestamp
        again = cam.read()  # no new frame yet: same frame, same timestamp
        if again.timestamp == f1.timestamp:
            assert _index(again.image) == i1
        st = cam.stats
        assert st.frames_skipped >= 10  # frames nobody read while we slept
        assert st.frames_served >= 2
        assert abs(st.fps_measured - FPS) / FPS < 0.15, st


def test_end_of_file_counts_as_a_stall(tmp_path):
    video = _write_video(tmp_path / "short.avi", 10)
    cam = CameraTactileSensor(CameraConfig(source=video, reference_frames=1))
    with cam:
        time.sleep(10 / FPS + 0.15)
        assert cam.ended
        assert cam.frame_age() == float("inf")
        with pytest.raises(SensorStalledError, match="ended after 10 frames"):
            cam.read()
        assert cam.stats.stalls == 1 and cam.stats.frames_captured == 10
    assert issubclass(SensorStalledError, StrawpushError)
    with pytest.raises(DeviceNotConnectedError):
        cam.read()


def test_loop_restarts_the_file(tmp_path):
    video = _write_video(tmp_path / "short.avi", 6)
    with CameraTactileSensor(CameraConfig(source=video, reference_frames=1, loop=True)) as cam:
        time.sleep(15 / FPS)
        cam.read()
        assert not cam.ended and cam.stats.frames_captured >= 12


def test_reference_is_the_median_of_n_frames(tmp_path):
    # frame 2 is an outlier (someone touched the membrane): the median ignores it
    levels = [100, 102, 250, 98, 100, 101, 100] + [60] * 20
    video = _write_video(tmp_path / "ref.avi", len(levels), levels=levels)
    with CameraTactileSensor(CameraConfig(source=video, reference_frames=5)) as cam:
        ref = cam.reference()
        assert ref.shape == (64, 64, 3) and ref.dtype == np.uint8
        assert abs(float(ref.mean()) - 100) < 3
        time.sleep(0.25)  # later frames are darker (60): a fresh reference shows it
        new = cam.capture_reference()
        assert abs(float(new.mean()) - 60) < 3
        assert abs(float(cam.reference().mean()) - 60) < 3


def test_crop_and_mask_from_the_config(tmp_path):
    video = _write_video(tmp_path / "v.avi", 30, size=(96, 128))
    cfg = CameraConfig(source=video, crop=(16, 8, 80, 80), mask_radius=0.8, reference_frames=1)
    with CameraTactileSensor(cfg) as cam:
        img = cam.read().image
        assert img[0, 0].max() == 0 and img[63, 63].max() == 0  # outside the circle
        assert img[32, 32].min() > 0
    bad = CameraConfig(source=video, crop=(100, 0, 80, 80), reference_frames=1)
    with pytest.raises(SensorError, match="exceeds the 128x96"):
        CameraTactileSensor(bad).connect()


def test_bad_sources_are_clear_errors(tmp_path):
    with pytest.raises(ConfigError, match="neither a device index"):
        CameraTactileSensor(CameraConfig(source=str(tmp_path / "nope.avi"))).connect()

    class Closed:
        def isOpened(self):
            return False

    with pytest.raises(SensorError, match=r"could not open the tactile camera source 3"):
        CameraTactileSensor(CameraConfig(source=3), capture_factory=lambda s: Closed()).connect()
    with pytest.raises(ConfigError, match=r"camera\.stall_timeout must be in \[0.01, 10\] s"):
        CameraConfig.from_dict({"stall_timeout": 0})
    with pytest.raises(ConfigError, match=r"unknown key\(s\) camera\.fsp"):
        CameraConfig.from_dict({"fsp": 30})
    with pytest.raises(ConfigError, match=r"camera\.rotate must be one of 0, 90, 180, 270"):
        CameraConfig(rotate=45)


# --- live sources (fake captures) ---------------------------------------------------------------
def test_a_stalled_live_camera_raises_after_stall_timeout():
    fake = FakeLive(pause_after=8)
    cfg = CameraConfig(source=0, stall_timeout=0.08, reference_frames=2, width=640, fps=100)
    cam = CameraTactileSensor(cfg, capture_factory=lambda s: fake)
    with cam:
        assert fake.props[cv2.CAP_PROP_FRAME_WIDTH] == 640.0
        assert fake.props[cv2.CAP_PROP_BUFFERSIZE] == 1.0
        time.sleep(0.2)  # the camera delivered 8 frames and went silent
        assert cam.frame_age() > 0.08
        with pytest.raises(
            SensorStalledError, match=r"no new tactile frame .*camera.stall_timeout = 0.08"
        ):
            cam.read()
        assert cam.stats.stalls == 1
        with pytest.raises(SensorStalledError):
            cam.wait_for_frame(timeout=0.05)
    assert fake.released


def test_dropped_frames_are_counted_from_arrival_gaps():
    fake = FakeLive(fps=50.0, pause_after=10, pause=0.2)  # ~9 frames missing
    with CameraTactileSensor(
        CameraConfig(source=0, reference_frames=1), capture_factory=lambda s: fake
    ) as cam:
        time.sleep(0.5)
        f = cam.wait_for_frame(timeout=0.2)
        assert f.image.shape == (64, 64, 3)
        d = cam.stats.frames_dropped
        assert 7 <= d <= 16, d  # 9, plus a frame or two of sleep jitter on a loaded machine
