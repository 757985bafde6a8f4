"""One raw camera frame -> the 64x64x3 BGR tactile image (crop, rotate, mask, resize), the
checks of the frames' content (:class:`FrameChecks`), and the errors of the tactile camera
(:mod:`strawpush.robots.camera` reads the frames).

OpenCV is imported by the first frame processed, not when this module is imported.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from strawpush.core.errors import StrawpushError
from strawpush.robots.config import CameraConfig

__all__ = [
    "IMAGE_SIZE",
    "FrameChecks",
    "SensorError",
    "SensorStalledError",
    "circle_mask",
    "preprocess",
]

#: Side of the tactile image [px] (the dataset schema's).
IMAGE_SIZE = 64


class SensorError(StrawpushError, RuntimeError):
    """The tactile camera could not be opened or read."""


class SensorStalledError(SensorError):
    """No new tactile frame arrived for longer than allowed, or the video file ended."""


def circle_mask(size: int, radius_frac: float) -> np.ndarray:
    """Boolean (size, size): True inside the centred circle of radius ``radius_frac`` times
    half the side."""
    yy, xx = np.mgrid[0:size, 0:size]
    c = (size - 1) / 2.0
    r = radius_frac * size / 2.0
    return ((xx - c) ** 2 + (yy - c) ** 2) <= r * r


_ROTATE = {90: 0, 180: 1, 270: 2}  # cv2.ROTATE_90_CLOCKWISE, ROTATE_180, ROTATE_90_COUNTERCLOCKWISE


def preprocess(
    raw: np.ndarray,
    crop: tuple[int, int, int, int] | None = None,
    rotate: int = 0,
    mask: np.ndarray | None = None,
    size: int = IMAGE_SIZE,
) -> np.ndarray:
    """A raw camera frame -> the (size, size, 3) uint8 BGR tactile image.

    crop: ``(x, y, w, h)`` in the raw frame (None: the centred square); rotate: degrees
    clockwise (0/90/180/270); mask: boolean (size, size), False pixels are set to 0.
    """
    import cv2  # OpenCV: loaded by the first frame, not when strawpush.robots is imported

    img = np.asarray(raw)
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    if img.ndim != 3 or img.shape[2] != 3:
        raise SensorError(f"camera frame has shape {img.shape}; expected (H, W, 3) BGR or (H, W)")
    h, w = img.shape[:2]
    if crop is None:
        s = min(h, w)
        x, y, cw, ch = (w - s) // 2, (h - s) // 2, s, s
    else:
        x, y, cw, ch = crop
        if x + cw > w or y + ch > h:
            raise SensorError(
                f"camera.crop [x, y, w, h] = {list(crop)} exceeds the {w}x{h} camera frame"
            )
    img = img[y : y + ch, x : x + cw]
    if rotate:
        img = cv2.rotate(img, _ROTATE[rotate])
    out = cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)
    if out.dtype != np.uint8:
        out = np.clip(out, 0, 255).astype(np.uint8)
    if mask is not None:
        out[~mask] = 0
    return np.ascontiguousarray(out)


def _size(shape: tuple[int, ...]) -> str:
    return f"{shape[1]}x{shape[0]}" if len(shape) >= 2 else str(shape)


class FrameChecks:
    """The content checks of one camera stream's frames, in order; each failure is a
    SensorError saying what was wrong and what is allowed (thresholds: ``config``):

    * :meth:`size`: the raw frame size stays that of the first frame (crop and mask were set
      for it);
    * :meth:`image`: a 64x64 image whose brightest pixel is below ``dark_level`` is black (no
      dots to see), and ``frozen_frames`` bit-identical images in a row are a frozen camera.
    """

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
