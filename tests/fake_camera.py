"""A fake live OpenCV capture (``cv2.VideoCapture`` stand-in) for the camera and record tests."""

from __future__ import annotations

import time

import cv2
import numpy as np


def level(i: int) -> int:
    return 20 + 4 * i


class FakeLive:
    """A live camera: ``read()`` blocks for one frame period, like a driver. ``pause_after``
    frames it stalls for ``pause`` s, or (None) dies: every read fails after a driver timeout.
    ``frame(n)``, when given, makes frame ``n`` (1, 2, ...; default: a uniform grey that changes
    every frame); ``times[n - 1]`` is when frame ``n`` was delivered (monotonic clock)."""

    def __init__(self, fps=100.0, pause_after=None, pause=None, size=(48, 64), frame=None):
        self.fps, self.pause_after, self.pause = fps, pause_after, pause
        self.n = 0
        self.size = size
        self.frame = frame
        self.times: list[float] = []
        self.released = False
        self.props: dict[int, float] = {}

    def isOpened(self):
        return True

    def set(self, prop, v):
        self.props[prop] = v
        return True

    def get(self, prop):
        return self.fps if prop == cv2.CAP_PROP_FPS else 0.0

    def grab(self):
        return True

    def read(self):
        if self.pause_after is not None and self.n == self.pause_after:
            if self.pause is None:
                time.sleep(0.02)
                return False, None
            time.sleep(self.pause)
        else:
            time.sleep(1.0 / self.fps)
        self.n += 1
        img = self.grey(self.n) if self.frame is None else self.frame(self.n)
        self.times.append(time.monotonic())
        return True, img

    def grey(self, n: int) -> np.ndarray:
        """The default frame ``n``: a uniform grey level (20 .. 216, cycling)."""
        return np.full((*self.size, 3), level(n % 50), np.uint8)

    def release(self):
        self.released = True
