"""The real tactile camera: a TacTip-style sensor read with OpenCV ``VideoCapture``.

A background thread reads the source (a device index, a stream URL or a video file) as fast as
it delivers frames, makes each the schema's 64x64x3 BGR image
(:func:`~strawpush.sim.camera.preprocess`, the simulated camera's too) and keeps only the
**newest** one with its arrival time: :meth:`CameraTactileSensor.read` returns it without
waiting, so a control loop never sees a queue of old frames. A video file plays at its frame
rate like a camera (frames whose time passed are skipped and counted as dropped), or as fast as
it decodes (``realtime=False``).

Health: ``read()`` raises :class:`SensorStalledError` when the newest frame is older than
``stall_timeout`` or the file has ended, and :class:`SensorError` for good once a frame fails
:class:`FrameChecks` (black, frozen, resized: such a frame is never served);
:meth:`~CameraTactileSensor.frame_age` is what :class:`~strawpush.robots.franka.FrankaRobot`
watches. OpenCV is imported when a camera opens, so importing this module needs no OpenCV.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from strawpush.core.errors import ConfigError, SensorError
from strawpush.robots.base import TactileFrame, TactileSensor
from strawpush.robots.config import CameraConfig
from strawpush.sim.camera import IMAGE_SIZE, circle_mask, preprocess

__all__ = ["CameraStats", "CameraTactileSensor", "FrameChecks", "SensorError", "SensorStalledError"]


class SensorStalledError(SensorError):
    """No new tactile frame arrived for longer than allowed, or the video file ended."""


def _size(shape: tuple[int, ...]) -> str:
    return f"{shape[1]}x{shape[0]}" if len(shape) >= 2 else str(shape)


class FrameChecks:
    """The content checks of one stream's frames (thresholds: ``config``), each failure a
    SensorError saying what is wrong and what is allowed: :meth:`size` (the raw size stays the
    first frame's: crop and mask were set for it) and :meth:`image` (black: brightest pixel
    below ``dark_level``, no dots to see; frozen: ``frozen_frames`` bit-identical in a row)."""

    def __init__(self, config: CameraConfig):
        self.config = config
        self.frames = 0  # frames checked
        self._shape: tuple[int, ...] | None = None  # the first frame's size
        self._last: np.ndarray | None = None
        self._same = 0  # consecutive identical images, the last one included

    def size(self, raw: Any) -> None:
        shape = tuple(np.shape(raw))
        if self._shape is None:
            self._shape = shape
        elif shape != self._shape:
            raise SensorError(
                f"tactile camera {self.config.source!r} changed its frame size from "
                f"{_size(self._shape)} to {_size(shape)} after {self.frames} frames; "
                "camera.crop and the mask were set for the first size"
            )

    def image(self, img: np.ndarray) -> None:
        cfg = self.config
        top = int(img.max())
        if top < cfg.dark_level:
            raise SensorError(
                f"tactile camera {cfg.source!r} delivered a black image (brightest pixel {top} "
                f"< camera.dark_level = {cfg.dark_level} grey levels): are the sensor's LEDs "
                "on and the lens uncovered?"
            )
        same = self._last is not None and np.array_equal(img, self._last)
        self._same = self._same + 1 if same else 1
        if self._same >= cfg.frozen_frames:
            raise SensorError(
                f"tactile camera {cfg.source!r} is frozen: {self._same} bit-identical images in "
                f"a row (allowed: fewer than camera.frozen_frames = {cfg.frozen_frames}; a live "
                "camera's noise changes every frame)"
            )
        self._last = img
        self.frames += 1


@dataclass
class CameraStats:
    """Frame counters of a :class:`CameraTactileSensor` (a snapshot)."""

    frames_captured: int = 0  # frames the reader delivered
    frames_served: int = 0  # distinct frames returned by read()
    frames_skipped: int = 0  # frames superseded before any read() saw them
    frames_dropped: int = 0  # frames missing from the source's timeline (gaps, lag)
    stalls: int = 0  # read() calls that raised SensorStalledError
    fps_measured: float = 0.0  # arrival rate over the frames captured so far
    process_ms: float = 0.0  # mean crop/mask/resize time per frame


class CameraTactileSensor(TactileSensor):
    """A tactile camera over OpenCV ``VideoCapture``, read by a background thread.

    Args:
        config: the camera settings (:class:`~strawpush.robots.config.CameraConfig`).
        capture_factory: builds the capture from the source (default ``cv2.VideoCapture``);
            the dry run passes :class:`~strawpush.robots.dryrun.SimulatedCapture` (same methods).
    """

    def __init__(
        self,
        config: CameraConfig | None = None,
        capture_factory: Callable[[int | str], Any] | None = None,
    ):
        super().__init__()
        self.config = config or CameraConfig()
        self._factory = capture_factory
        r = self.config.mask_radius
        self._mask = circle_mask(IMAGE_SIZE, r) if r is not None else None
        self._cond = threading.Condition()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._cap: Any = None
        self._release_lock = threading.Lock()
        self._reset_state()

    def _reset_state(self) -> None:
        self._latest: np.ndarray | None = None
        self._latest_t = -np.inf
        self._seq = 0
        self._served_seq = 0
        self._first_t: float | None = None
        self._ended = False
        self._error: BaseException | None = None
        self._stats = CameraStats()
        self._proc_total = 0.0
        self._reference: np.ndarray | None = None
        self.native_fps = self.playback_fps = self.nominal_fps = 0.0
        self._checks = FrameChecks(self.config)

    # --- connection ------------------------------------------------------------------------
    def _connect(self) -> None:
        import cv2  # OpenCV: loaded when a camera opens, not when strawpush.robots is imported

        self._reset_state()
        cfg = self.config
        src: int | str = int(cfg.source) if cfg.source_kind == "device" else cfg.source
        if cfg.source_kind == "file" and not Path(str(src)).is_file():
            raise ConfigError(
                f"camera.source {src!r} is neither a device index, a URL (scheme://...) nor "
                "an existing video file"
            )
        self._cap = cap = (self._factory or cv2.VideoCapture)(src)
        if cap is None or not cap.isOpened():
            raise SensorError(
                f"could not open the tactile camera source {src!r} ({cfg.source_kind}); check "
                "the device index / URL / file and that no other program holds the camera"
            )
        if cfg.source_kind != "file":
            for prop, v in (
                (cv2.CAP_PROP_FRAME_WIDTH, cfg.width),
                (cv2.CAP_PROP_FRAME_HEIGHT, cfg.height),
                (cv2.CAP_PROP_FPS, cfg.fps),
            ):
                if v is not None:
                    cap.set(prop, float(v))
            cap.set(cv2.CAP_PROP_BUFFERSIZE, 1.0)  # newest frame, not a driver queue
        native = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.native_fps = native if np.isfinite(native) and native > 0 else 0.0
        is_file = cfg.source_kind == "file"
        #: the rate a video file is played at (0: as fast as it decodes, or a live source)
        self.playback_fps = (
            float(cfg.fps or self.native_fps or 30.0) if is_file and cfg.realtime else 0.0
        )
        #: the rate drops are measured against (0: unknown, no drop counting)
        self.nominal_fps = self.playback_fps if is_file else self.native_fps
        self._stop.clear()
        self._thread = threading.Thread(
            target=self._reader, name=f"tactile-camera:{cfg.source}", daemon=True
        )
        self._thread.start()
        try:
            self._wait_new(0, cfg.open_timeout, what="the first frame")
            self._reference = self._median_of(cfg.reference_frames)
        except BaseException:
            self._disconnect()
            raise

    def _disconnect(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        thread, self._thread = self._thread, None
        if thread is not None:
            thread.join(timeout=2.0)
        if thread is None or not thread.is_alive():
            self._release()
        # else: the reader is stuck in the driver; it releases the capture when it returns

    def _release(self) -> None:
        with self._release_lock:
            cap, self._cap = self._cap, None
        if cap is not None:
            cap.release()

    # --- the reader thread -----------------------------------------------------------------
    def _reader(self) -> None:
        import cv2  # OpenCV: loaded when a camera opens, not when strawpush.robots is imported

        cap, cfg = self._cap, self.config
        is_file = cfg.source_kind == "file"
        fps = self.playback_fps
        t0 = time.monotonic()
        i = 0  # index of the next frame in the file's timeline
        fails = 0
        try:
            while not self._stop.is_set():
                if fps > 0:
                    due = t0 + i / fps
                    now = time.monotonic()
                    if due > now:
                        if self._stop.wait(due - now):
                            break
                    else:  # behind schedule: skip frames whose time is over, as a camera would
                        late = int((now - due) * fps)
                        for _ in range(late):
                            if not cap.grab():
                                break
                            i += 1
                            with self._cond:
                                self._stats.frames_dropped += 1
                ok, raw = cap.read()
                if not ok or raw is None:
                    if is_file:
                        if cfg.loop and self._seq > 0:
                            cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
                            t0, i = time.monotonic(), 0
                            continue
                        with self._cond:
                            self._ended = True
                            self._cond.notify_all()
                        return
                    fails += 1  # a live source hiccup; read() reports it as a stall
                    if self._stop.wait(min(0.005 * fails, 0.05)):
                        break
                    continue
                fails = 0
                i += 1
                self._checks.size(raw)
                p0 = time.perf_counter()
                img = preprocess(raw, cfg.crop, cfg.rotate, self._mask)
                dp = time.perf_counter() - p0
                self._checks.image(img)
                t = time.monotonic()
                with self._cond:
                    st = self._stats
                    if self._latest is not None and self._served_seq < self._seq:
                        st.frames_skipped += 1
                    nominal = self.nominal_fps
                    if not is_file and nominal > 0 and np.isfinite(self._latest_t):
                        missing = round((t - self._latest_t) * nominal) - 1
                        if missing > 0:
                            st.frames_dropped += missing
                    self._latest, self._latest_t = img, t
                    self._seq += 1
                    if self._first_t is None:
                        self._first_t = t
                    st.frames_captured += 1
                    self._proc_total += dp
                    self._cond.notify_all()
        except BaseException as e:  # surfaced by read()
            with self._cond:
                self._error = e
                self._cond.notify_all()
        finally:
            if self._stop.is_set() and self._thread is None:
                self._release()  # shut down while this thread was stuck in the driver

    # --- reading ---------------------------------------------------------------------------
    def _raise_if_failed(self) -> None:  # the reader failed (the content checks: their words)
        if (e := self._error) is not None:
            src = self.config.source
            failed = "" if isinstance(e, SensorError) else f"tactile camera {src!r} reader failed: "
            raise SensorError(f"{failed}{e}") from e

    def _raise_if_unhealthy(self, now: float) -> None:
        """Raise when the reader failed, the file ended, or the newest frame is too old
        (called with the condition held)."""
        self._raise_if_failed()
        age = now - self._latest_t
        if self._ended:
            self._stats.stalls += 1
            raise SensorStalledError(
                f"tactile video {self.config.source!r} ended after "
                f"{self._stats.frames_captured} frames (end of file counts as a stall; set "
                "camera.loop = true to repeat it)"
            )
        if age > self.config.stall_timeout:
            self._stats.stalls += 1
            raise SensorStalledError(
                f"no new tactile frame from {self.config.source!r} for {age:.3f} s (allowed: "
                f"camera.stall_timeout = {self.config.stall_timeout} s); the camera stalled"
            )

    def read(self) -> TactileFrame:
        """The newest frame (64, 64, 3) uint8 BGR and its arrival time [s, monotonic clock].

        Never waits. Raises SensorStalledError if that frame is older than ``stall_timeout``
        or the video file has ended.
        """
        self._require_connected()
        with self._cond:
            self._raise_if_unhealthy(time.monotonic())
            assert self._latest is not None
            if self._served_seq < self._seq:
                self._served_seq = self._seq
                self._stats.frames_served += 1
            return TactileFrame(self._latest.copy(), float(self._latest_t))

    def _wait_new(self, after_seq: int, timeout: float, what: str = "a new frame") -> int:
        """Wait until a frame newer than ``after_seq`` exists; returns its sequence number."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._seq <= after_seq:
                if self._error is not None or self._ended:
                    self._raise_if_unhealthy(time.monotonic())
                left = deadline - time.monotonic()
                if left <= 0:
                    raise SensorStalledError(
                        f"tactile camera {self.config.source!r} delivered no {what} within "
                        f"{timeout:.2f} s"
                    )
                self._cond.wait(min(left, 0.05))
            return self._seq

    def wait_for_frame(self, timeout: float | None = None) -> TactileFrame:
        """Block until a frame newer than the last one served arrives, and return it."""
        self._require_connected()
        self._wait_new(self._served_seq, self.config.stall_timeout if timeout is None else timeout)
        return self.read()

    def _median_of(self, n: int) -> np.ndarray:
        frames: list[np.ndarray] = []
        seq = self._seq - 1 if self._seq else 0
        per_frame = self.config.stall_timeout + (1.0 / self.nominal_fps if self.nominal_fps else 0)
        for _ in range(n):
            seq = self._wait_new(seq, per_frame, what="frame for the reference image")
            with self._cond:
                assert self._latest is not None
                frames.append(self._latest)
        return np.median(np.stack(frames), axis=0).round().astype(np.uint8)

    def capture_median(self, n: int) -> np.ndarray:
        """The per-pixel median of the next ``n`` frames (the newest one included): a steady
        image of a static membrane, with the camera noise removed. ``n`` (>= 1) is a checked
        config count: ``camera.reference_frames`` or ``calibration.frames``."""
        self._require_connected()
        return self._median_of(n)

    def capture_reference(self) -> np.ndarray:
        """Take a new reference image: the median of ``reference_frames`` new frames. Do it
        with nothing touching the membrane."""
        self._reference = self.capture_median(self.config.reference_frames)
        return self._reference

    def reference(self) -> np.ndarray:
        self._require_connected()
        assert self._reference is not None
        return self._reference.copy()

    # --- health ----------------------------------------------------------------------------
    def frame_age(self) -> float:
        """Seconds since the newest frame arrived (inf before the first one or when a file
        ended); SensorError once the stream failed (its reader, or a frame's content checks)."""
        with self._cond:
            self._raise_if_failed()
            if self._ended or self._thread is None:  # a file ended, or not connected
                return float("inf")
            return float(time.monotonic() - self._latest_t)

    @property
    def ended(self) -> bool:
        """The video file has ended (never for a live source)."""
        return self._ended

    @property
    def stats(self) -> CameraStats:
        with self._cond:
            st = CameraStats(**vars(self._stats))
            n = st.frames_captured
            if n > 1 and self._first_t is not None and self._latest_t > self._first_t:
                st.fps_measured = (n - 1) / (self._latest_t - self._first_t)
            st.process_ms = 1000.0 * self._proc_total / n if n else 0.0
            return st
