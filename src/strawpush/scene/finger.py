"""Geometry of the TacTip-like tactile finger: a soft half-cone membrane carried by pins.

Finger frame ``F`` (site ``tcp``): origin at the camera lens on the cone axis; ``+x`` along the cone
axis toward the tip; ``+y`` the direction the membrane faces (the push direction); ``+z`` completes
a right-handed frame. All lengths in metres.

The membrane is the half (``y >= 0``) of a truncated cone: radius ``r_base`` at ``x = lens_offset``
(the membrane base ring, where it meets the rigid housing) tapering linearly to ``r_tip`` at
``x = lens_offset + length`` where a rounded tip closes it. Markers sit on a regular grid
(rows along the axis, columns around the half circumference) - the "linear pattern" of the TacTip.
Each marker is the inner tip of a pin: a soft pad on a spring-loaded slide joint along the local
inward surface normal (the Winkler-foundation picture of a gel-filled membrane). Pads are
capsules lying along the cone generatrix, two row spacings long so that they overlap their
neighbours and the collision surface stays smooth while the stem slides over it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from strawpush.core.config import Config, setting
from strawpush.core.errors import ConfigError

__all__ = ["FingerGeometry", "PinLayout", "zone_of"]


class PinLayout(NamedTuple):
    """Per-pin geometry in the finger frame; arrays have shape (n_pins, ...)."""

    position: np.ndarray  # (n, 3) rest position of the pad's outer surface point [m]
    normal: np.ndarray  # (n, 3) unit outward surface normal
    axial: np.ndarray  # (n, 3) unit generatrix direction (toward the tip)
    row: np.ndarray  # (n,) row index (0 = base)
    col: np.ndarray  # (n,) column index
    theta: np.ndarray  # (n,) angle around the axis from +y toward +z [rad]


@dataclass(frozen=True)
class FingerGeometry(Config):
    """Dimensions of the finger. Defaults resemble a TacTip-style half-cone fingertip."""

    SECTION: ClassVar[str] = "finger"

    lens_offset: float = setting(0.012, lo=0.0, lo_open=True, unit="m")  # lens to base ring
    length: float = setting(0.050, lo=0.0, lo_open=True, unit="m")  # membrane length (axis)
    r_base: float = setting(0.024, lo=0.0, lo_open=True, unit="m")  # radius at the base ring
    r_tip: float = setting(0.003, lo=0.0, lo_open=True, unit="m")  # radius at the tip
    n_rows: int = setting(10, lo=2)
    n_cols: int = setting(7, lo=2)
    # the half cone covers |theta| <= theta_max
    theta_max: float = setting(
        float(np.deg2rad(80.0)), lo=0.0, hi=np.pi / 2, lo_open=True, unit="rad"
    )

    def _check(self) -> None:
        if self.r_tip >= self.r_base:
            raise ConfigError(
                f"finger.r_tip ({self.r_tip}) must be smaller than finger.r_base ({self.r_base})"
            )

    # --- shape -------------------------------------------------------------------------------
    @property
    def x_base(self) -> float:
        return self.lens_offset

    @property
    def x_tip(self) -> float:
        return self.lens_offset + self.length

    @property
    def slope(self) -> float:
        """dr/dx magnitude of the cone flank."""
        return (self.r_base - self.r_tip) / self.length

    @property
    def half_angle(self) -> float:
        """Cone half-angle [rad]: the angle between the flank and the axis."""
        return float(np.arctan(self.slope))

    def radius(self, x: np.ndarray | float) -> np.ndarray:
        """Membrane radius at axial position(s) ``x`` (finger frame, clipped to the membrane)."""
        xc = np.clip(x, self.x_base, self.x_tip)
        return self.r_base - self.slope * (xc - self.x_base)

    def contact_point(self, x: float, facing: int, stem_radius: float) -> np.ndarray:
        """The point (finger frame [m]) of the contact line - the axis the residual rotation
        turns about - for a stem of ``stem_radius`` touching at ``x`` on the ``facing`` side:
        on the stem's axis, where the membrane meets it."""
        return np.array([x, facing * (float(self.radius(x)) + stem_radius), 0.0])

    @property
    def row_spacing(self) -> float:
        return self.length / self.n_rows

    def row_x(self) -> np.ndarray:
        """Axial positions of the pin rows (centres of equal bins along the membrane)."""
        return self.x_base + (np.arange(self.n_rows) + 0.5) * self.row_spacing

    def col_theta(self) -> np.ndarray:
        return np.linspace(-self.theta_max, self.theta_max, self.n_cols)

    def pins(self) -> PinLayout:
        xs, ths = np.meshgrid(self.row_x(), self.col_theta(), indexing="ij")
        rows, cols = np.meshgrid(np.arange(self.n_rows), np.arange(self.n_cols), indexing="ij")
        xs, ths = xs.ravel(), ths.ravel()
        r = self.radius(xs)
        c, s = np.cos(ths), np.sin(ths)
        pos = np.stack([xs, r * c, r * s], axis=1)
        k = self.slope
        normal = np.stack([np.full_like(xs, k), c, s], axis=1) / np.sqrt(1 + k * k)
        axial = np.stack([np.ones_like(xs), -k * c, -k * s], axis=1) / np.sqrt(1 + k * k)
        return PinLayout(pos, normal, axial, rows.ravel(), cols.ravel(), ths)

    # --- contact zones -----------------------------------------------------------------------
    def zone_location(self, zone: int) -> float:
        """Nominal initial contact location [m from the lens] for contact zone 1, 2 or 3.

        Zone 1: between the middle and the tip; zone 2: between the middle and the base;
        zone 3: near the middle (centre line across the finger).
        """
        frac = {1: 0.70, 2: 0.30, 3: 0.50}
        if zone not in frac:
            raise ConfigError(f"contact zone must be one of 1, 2, 3; got {zone!r}")
        return self.x_base + frac[zone] * self.length


def zone_of(geom: FingerGeometry, location: float) -> int:
    """Contact zone (1, 2, 3) of a contact location [m from the lens]; 0 if NaN (no contact).

    Contacts just beyond the membrane's ends (on the rounded tip, or at the base ring) belong to
    the zone on that side: 1 beyond the tip, 2 behind the base.
    """
    u = (location - geom.x_base) / geom.length
    if not np.isfinite(u):
        return 0
    if abs(u - 0.5) <= 0.1:
        return 3
    return 1 if u > 0.5 else 2
