"""A fake live OpenCV capture for the camera and record tests: the package's dry-run capture
(:class:`strawpush.robots.dryrun.SimulatedCapture`) with test-only frames and failures."""

from __future__ import annotations

import time

import numpy as np

from strawpush.robots.dryrun import SimulatedCapture


def level(i: int) -> int:
    return 20 + 4 * i


class FakeLive(SimulatedCapture):
    """A live camera: ``read()`` blocks for one frame period, like a driver. ``pause_after``
    frames it stalls for ``pause`` s, or (None) dies: every read fails after a driver timeout.
    ``frame(n)``, when given, makes frame ``n`` (1, 2, ...; default: a uniform grey that changes
    every frame); ``times[n - 1]`` is when frame ``n`` was delivered (monotonic clock)."""

    def __init__(self, fps=100.0, pause_after=None, pause=None, size=(48, 64), frame=None):
        super().__init__(fps, frame or self.grey)
        self.pause_after, self.pause = pause_after, pause
        self.size = size

    def read(self):
        if self.pause_after is not None and self.n == self.pause_after:
            if self.pause is None:
                time.sleep(0.02)
                return False, None
            time.sleep(self.pause)
        return super().read()

    def grey(self, n: int) -> np.ndarray:
        """The default frame ``n``: a uniform grey level (20 .. 216, cycling)."""
        return np.full((*self.size, 3), level(n % 50), np.uint8)
