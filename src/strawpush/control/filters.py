"""Temporal filtering of the contact location the controllers read.

The CLM reads each frame on its own, so its estimate moves by about 0.1 mm from frame to frame
on a steady contact (docs/results.md); a PD or d-FPC derivative term turns that into rate
noise. :class:`AlphaBeta` is the constant-velocity alpha-beta filter (a steady-state Kalman
filter for a location moving at a slowly changing rate): per frame it predicts
``x + v``, then corrects the location by ``alpha`` and the rate by ``beta`` times the
innovation ``z - (x + v)``. It follows a constant rate with no steady lag, unlike a moving
average. ``alpha = 1, beta = 0`` passes the readings through.
"""

from __future__ import annotations

import math

from strawpush.core.errors import ConfigError

__all__ = ["AlphaBeta"]


class AlphaBeta:
    """Alpha-beta filter on one reading per frame; NaN (no contact) restarts it.

    Stable for ``0 < alpha <= 1`` and ``0 <= beta < 4 - 2 alpha``; ``beta <= alpha**2 / (2 -
    alpha)`` (the critically damped choice) avoids overshoot.
    """

    def __init__(self, alpha: float, beta: float):
        if not (0.0 < alpha <= 1.0 and 0.0 <= beta < 4.0 - 2.0 * alpha):
            raise ConfigError(
                f"alpha-beta filter: need 0 < alpha <= 1 and 0 <= beta < 4 - 2 alpha (stable), "
                f"got alpha {alpha}, beta {beta}"
            )
        self.alpha, self.beta = float(alpha), float(beta)
        self.reset()

    def reset(self) -> None:
        #: the filtered location and its rate per frame (NaN / 0 before the first reading)
        self.x, self.v = math.nan, 0.0

    def update(self, z: float) -> float:
        """Feed one reading; the filtered location (NaN, and a restart, when ``z`` is NaN)."""
        if not math.isfinite(z):
            self.reset()
        elif not math.isfinite(self.x):
            self.x, self.v = float(z), 0.0
        else:
            pred = self.x + self.v
            r = z - pred
            self.x, self.v = pred + self.alpha * r, self.v + self.beta * r
        return self.x
