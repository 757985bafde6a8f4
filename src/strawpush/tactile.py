"""Synthetic tactile images: markers on the membrane as the finger's internal camera sees them.

The camera sits on the cone axis at the finger-frame origin (the lens), looking along ``+x`` at the
inside of the half-cone membrane, lit by an LED beside it. Each marker is the inner tip of a pin
(:mod:`strawpush.finger`); when the membrane is indented a pin moves inward along its surface
normal by its joint travel ``q`` and its marker moves toward the cone axis and toward the camera.
Like a TacTip pin, each marker sits at the tip of a pin of length ``pin_length`` normal to the
membrane; where the membrane is dented its normal tilts by the local slope of the travel field,
so the pin tips spread away from the dent's centre by ``pin_length * grad(q)`` (the familiar
radial marker pattern around a TacTip contact). The slope is taken by finite differences on the
marker grid, from the simulated travels alone.

Projection: an equidistant fisheye (image radius proportional to the angle from the optical axis),
the usual model of the wide-angle lenses in TacTip-style sensors. The principal point is shifted
toward the bottom of the image so that the half-cone (``y >= 0``, the membrane side) fills it: the
membrane's base ring is at the top edge, the tip near the bottom centre and the ridge that touches
the stem (``theta = 0``) runs down the vertical centre line.

Shading: a dark interior with an LED vignette; each marker is an anti-aliased white dot whose size
falls with its distance from the lens and whose brightness is the LED's irradiance: inverse square
in the distance times the beam pattern ``cos(angle)^power`` of an LED beside the lens pointing along
the axis, clipped to white. Dot centres are drawn with 1/16 pixel precision (OpenCV ``shift=4``).
Pin travels below ``deadband`` (10 um, ~0.03 px, far below what the camera resolves) are dropped:
accelerating the finger moves untouched pins by at most ~3 um, and without the deadband such
invisible motions could flip a 1/16-px rounding. So an untouched membrane gives exactly the
reference image, while any real contact (0.1-2 mm of travel) is unaffected.

Rendering is pure NumPy + OpenCV (no OpenGL), >1000 frames/s on one core
(``strawpush bench`` prints the figure).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .errors import ConfigError
from .finger import FingerGeometry

__all__ = ["TactileRenderer", "TactileStyle"]

_SHIFT = 4
_SCALE = 1 << _SHIFT


@dataclass(frozen=True)
class TactileStyle:
    """Appearance of the synthetic image (lighting, marker size, noise)."""

    size: int = 64
    pin_length: float = 0.005  # marker (pin tip) depth below the outer surface [m]
    deadband: float = 1e-5  # pin travels below this are invisible (~0.03 px) [m]
    principal_v: float = 0.86  # principal point row, as a fraction of the image height
    fov_half_angle: float = np.deg2rad(60.0)  # angle mapped to the top edge
    marker_radius_px: float = 1.35  # marker dot radius at the reference distance
    marker_ref_dist: float = 0.03  # [m]
    led_gain: float = 2.5  # LED irradiance at the reference distance on the axis (1 = white)
    led_beam_power: float = 2.0  # LED beam pattern cos(angle)^power
    background: tuple[float, float, float] = (18.0, 20.0, 26.0)  # BGR of the dark interior
    vignette: tuple[float, float, float] = (40.0, 44.0, 52.0)  # extra BGR at the LED centre
    marker_color: tuple[float, float, float] = (235.0, 240.0, 245.0)  # BGR at full brightness
    noise_std: float = 0.0  # Gaussian pixel noise (grey levels); 0 = noiseless

    def __post_init__(self) -> None:
        if not (16 <= self.size <= 512):
            raise ConfigError(f"tactile image size must be in [16, 512] px, got {self.size}")
        if not (0.5 <= self.principal_v <= 1.0):
            raise ConfigError(f"principal_v must be in [0.5, 1.0], got {self.principal_v}")
        if self.noise_std < 0:
            raise ConfigError(f"noise_std must be >= 0, got {self.noise_std}")


class TactileRenderer:
    """Turns pin travels (membrane deformation) into 64x64x3 uint8 tactile images.

    Args:
        geometry: finger geometry (marker grid).
        style: appearance.
    """

    def __init__(self, geometry: FingerGeometry | None = None, style: TactileStyle | None = None):
        self.geometry = geometry or FingerGeometry()
        self.style = style or TactileStyle()
        pins = self.geometry.pins()
        st = self.style
        g = self.geometry
        self._normal = pins.normal.copy()
        self._axial = pins.axial.copy()
        self._tangent = np.stack(
            [np.zeros_like(pins.theta), -np.sin(pins.theta), np.cos(pins.theta)], axis=1
        )
        self._rest = pins.position - pins.normal * st.pin_length
        self.n_markers = len(self._rest)
        self._grid = (g.n_rows, g.n_cols)
        self._ds_axial = g.row_spacing * np.sqrt(1.0 + g.slope**2)
        dth = float(g.col_theta()[1] - g.col_theta()[0])
        self._ds_circ = (g.radius(g.row_x()) * dth)[:, None]  # (n_rows, 1)
        s = st.size
        self._c = np.array([0.5 * s, st.principal_v * s])
        self._f = (st.principal_v * s) / st.fov_half_angle  # px per rad (equidistant)
        self._background = self._make_background()
        self._reference = self._render_clean(np.zeros(self.n_markers))

    # --- public -------------------------------------------------------------------------------
    @property
    def reference(self) -> np.ndarray:
        """Image of the untouched membrane (a copy)."""
        return self._reference.copy()

    def marker_positions(self, travel: np.ndarray) -> np.ndarray:
        """Marker 3-D positions in the finger frame for pin travels ``travel`` [m] (inward)."""
        q = self._check_travel(travel)
        db = self.style.deadband
        q = np.sign(q) * np.maximum(np.abs(q) - db, 0.0)
        qg = q.reshape(self._grid)
        ga = np.gradient(qg, self._ds_axial, axis=0).ravel()
        gt = (np.gradient(qg, axis=1) / self._ds_circ).ravel()
        tilt = ga[:, None] * self._axial + gt[:, None] * self._tangent
        return self._rest - self._normal * q[:, None] - self.style.pin_length * tilt

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) of finger-frame points under the fisheye model."""
        x, y, z = points[:, 0], points[:, 1], points[:, 2]
        rho = np.hypot(y, z)
        alpha = np.arctan2(rho, x)
        rad = self._f * alpha
        inv = np.divide(rad, rho, out=np.zeros_like(rho), where=rho > 1e-12)
        u = self._c[0] + inv * z
        v = self._c[1] - inv * y
        return np.stack([u, v], axis=1)

    def render(
        self, travel: np.ndarray, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        """Tactile image (H, W, 3) uint8 for pin travels ``travel`` (n_markers,) [m].

        ``rng`` draws pixel noise when ``style.noise_std > 0``; pass a seeded generator.
        """
        st = self.style
        if st.noise_std > 0 and rng is None:
            raise ConfigError("style.noise_std > 0 needs an np.random.Generator `rng`")
        img = self._render_clean(travel)
        if st.noise_std > 0:
            assert rng is not None
            noisy = img.astype(np.float32) + rng.normal(0.0, st.noise_std, img.shape)
            img = np.clip(noisy, 0, 255).astype(np.uint8)
        return img

    def _render_clean(self, travel: np.ndarray) -> np.ndarray:
        pts = self.marker_positions(travel)
        uv = self.project(pts)
        dist = np.linalg.norm(pts, axis=1)
        st = self.style
        radius = st.marker_radius_px * st.marker_ref_dist / np.maximum(dist, 1e-3)
        cos_a = np.clip(pts[:, 0] / np.maximum(dist, 1e-9), 0.0, 1.0)
        irr = st.led_gain * cos_a**st.led_beam_power * (st.marker_ref_dist / np.maximum(dist, 1e-3)) ** 2
        bright = np.clip(irr, 0.15, 1.0)
        img = self._background.copy()
        uv_i = np.rint(uv * _SCALE).astype(np.int64)
        rad_i = np.maximum(np.rint(radius * _SCALE).astype(np.int64), _SCALE // 2)
        col = np.asarray(st.marker_color)[None, :] * bright[:, None]
        order = np.argsort(-dist)  # far markers first, so nearer ones are drawn on top
        circle, aa = cv2.circle, cv2.LINE_AA
        for (u, v), r, c in zip(
            uv_i[order].tolist(), rad_i[order].tolist(), col[order].tolist(), strict=True
        ):
            circle(img, (u, v), r, c, -1, aa, _SHIFT)
        return img

    # --- helpers ------------------------------------------------------------------------------
    def _check_travel(self, travel: np.ndarray) -> np.ndarray:
        q = np.asarray(travel, dtype=float)
        if q.shape != (self.n_markers,):
            raise ConfigError(
                f"pin travel must have shape ({self.n_markers},), got {q.shape}"
            )
        if not np.all(np.isfinite(q)):
            raise ConfigError("pin travel contains NaN or inf (unstable physics?)")
        return q

    def _make_background(self) -> np.ndarray:
        st = self.style
        s = st.size
        vv, uu = np.mgrid[0:s, 0:s].astype(float)
        du = (uu - self._c[0]) / s
        dv = (vv - self._c[1] * 0.55) / s
        glow = np.exp(-(du**2 + dv**2) / 0.18)
        img = np.asarray(st.background)[None, None, :] + glow[..., None] * np.asarray(st.vignette)
        return np.clip(img, 0, 255).astype(np.uint8)
