"""The checks of a real camera's frames (:class:`FrameChecks`) and the errors of the tactile
camera (:mod:`strawpush.robots.camera` reads the frames). A raw frame becomes the 64x64x3 BGR
tactile image through :func:`~strawpush.sim.camera.preprocess` (crop, rotate, resize, mask):
the one function the simulated camera's frames go through too.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from strawpush.core.errors import SensorError
from strawpush.robots.config import CameraConfig

__all__ = ["FrameChecks", "SensorStalledError"]


class SensorStalledError(SensorError):
    """No new tactile frame arrived for longer than allowed, or the video file ended."""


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
