"""Synthetic tactile images: markers on the membrane as the finger's internal camera sees them.

The camera sits on the cone axis at the finger-frame origin (the lens), looking along ``+x`` at the
inside of the half-cone membrane, lit by an LED beside it. The printed dots and how the pins'
travels move them (the tilt of each dot's pin, the ``deadband``) are :mod:`strawpush.sim.dots`'s
(``pattern = "dense"``, the default, or ``"pins"``: :meth:`TactileStyle.pins`, the old finger);
the lens, an equidistant fisheye whose principal point is shifted so that the membrane half fills
the image, is :class:`FisheyeLens`: the base ring at the top edge, the tip near the bottom centre,
the ridge that touches the stem (``theta = 0``) down the vertical centre line.

Shading: a dark interior with an LED vignette; each marker is an anti-aliased white disk (exact
pixel coverage, splatted for all markers at once with NumPy) whose size
falls with its distance from the lens and whose brightness is the LED's irradiance: inverse square
in the distance times the beam pattern ``cos(angle)^power`` of an LED beside the lens pointing along
the axis, clipped to white. Dot centres keep full sub-pixel precision.

Rendering is pure NumPy + one OpenCV LUT (no OpenGL); ``strawpush perf`` measures its speed;
:mod:`strawpush.sim.render_offscreen` renders the same dots with MuJoCo's OpenGL camera. The
defaults give exactly the images the shipped models were trained on (the dense dots on the shear
membrane, docs/models.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import cv2
import numpy as np

from strawpush.core import constants as C
from strawpush.core.config import Config, setting
from strawpush.core.errors import ConfigError
from strawpush.scene.finger import FingerGeometry
from strawpush.sim.dots import PATTERNS, DotField

__all__ = [
    "DENSE_DOTS",
    "PINS_PRESET",
    "PROJECTIONS",
    "FisheyeLens",
    "TactileRenderer",
    "TactileStyle",
]

#: allowed number of dots of the "dense" pattern
DENSE_DOTS = (120, 4096)
#: the old ``pins`` pattern and its optical layout (TactileStyle.pins): a dot on every pin tip, the
#: camera at the lens, 120 degrees of view; the default is the dense pattern (docs/tactile.md)
PINS_PRESET: dict[str, Any] = {
    "pattern": "pins",
    "camera_x": 0.0,
    "fov_half_angle": float(np.deg2rad(60.0)),
    "principal_v": 0.86,
    "dot_size_exponent": 0.0,
    "marker_radius_px": 1.35,
    "marker_ref_dist": 0.03,
    "led_gain": 2.5,
}


#: lens mapping functions r(alpha): equidistant f*alpha, equisolid 2f*sin(alpha/2),
#: orthographic f*sin(alpha) (compresses the periphery most, magnifies the centre most)
PROJECTIONS = ("equidistant", "equisolid", "orthographic")


@dataclass(frozen=True)
class TactileStyle(Config):
    """Appearance of the synthetic image (lighting, marker size, noise)."""

    SECTION: ClassVar[str] = "tactile"

    size: int = setting(64, lo=16, hi=512, unit="px")
    # marker (pin tip) depth below the outer surface
    pin_length: float = setting(0.005, lo=0.0, hi=0.02, unit="m")
    # pin travels below this are invisible (~0.03 px)
    deadband: float = setting(1e-5, lo=0.0, hi=1e-3, unit="m")
    # principal point row, as a fraction of the image height (the base ring at the top edge)
    principal_v: float = setting(1.0, lo=0.5, hi=1.0)
    # principal point column, as a fraction of the image width (0.5: on the centre line; off
    # it: the camera mounted turned a little about the finger's y axis)
    principal_u: float = setting(0.5, lo=0.4, hi=0.6)
    # angle mapped to the top edge: 1.03 * atan(r_base / (lens_offset + 0.05))
    fov_half_angle: float = setting(0.3835, lo=0.0, hi=np.pi, lo_open=True, unit="rad")
    # marker dot radius at the reference distance
    marker_radius_px: float = setting(0.75, lo=0.0, hi=10.0, unit="px")
    # the membrane's middle, seen from the camera
    marker_ref_dist: float = setting(0.087, lo=0.0, lo_open=True, unit="m")
    # LED irradiance at the reference distance on the axis (1 = white)
    led_gain: float = setting(1.3, lo=0.0)
    led_beam_power: float = setting(2.0, lo=0.0)  # LED beam pattern cos(angle)^power
    # BGR of the dark interior, extra BGR at the LED centre, BGR of a marker at full brightness
    background: tuple[float, float, float] = setting((18.0, 20.0, 26.0), lo=0.0, hi=255.0)
    vignette: tuple[float, float, float] = setting((40.0, 44.0, 52.0), lo=0.0)
    marker_color: tuple[float, float, float] = setting((235.0, 240.0, 245.0), lo=0.0, hi=255.0)
    # Gaussian pixel noise (grey levels); 0 = noiseless
    noise_std: float = setting(0.0, lo=0.0, hi=C.MAX_NOISE_STD, unit="grey levels")
    # printed dot pattern (strawpush.sim.dots): "dense" - dot_rows x dot_cols dots over the
    # whole half cone, moved by the pin field interpolated over (axial position, angle);
    # "pins" - a dot on every pin tip (10 x 7)
    pattern: str = setting("dense", choices=PATTERNS)
    dot_rows: int = setting(24, lo=2, hi=64)
    dot_cols: int = setting(6, lo=2, hi=64)
    # printed dot radius grows as (rest distance / marker_ref_dist)^dot_size_exponent
    # (0: all dots printed alike; 1: all dots imaged alike, 0.75 px radius)
    dot_size_exponent: float = setting(1.0, lo=0.0, hi=2.0)
    # camera position on the cone axis relative to the lens (the finger-frame origin): 50 mm
    # behind it, the tip half is imaged almost as large as the base half
    camera_x: float = setting(-0.05, lo=-0.05, hi=0.01, unit="m")
    # lens mapping (FisheyeLens): equidistant | equisolid | orthographic
    projection: str = setting("equidistant", choices=PROJECTIONS)
    # per-unit printing variation (one finger's dots, drawn from dot_seed; 0: as designed):
    # each dot's position off by N(0, dot_jitter) along the membrane and around it [m], its
    # printed radius scaled by 1 + N(0, dot_size_jitter) (clipped to 0.5..1.5)
    dot_jitter: float = setting(0.0, lo=0.0, hi=0.002, unit="m")
    dot_size_jitter: float = setting(0.0, lo=0.0, hi=0.3)
    dot_seed: int = setting(0, lo=0, hi=2**32 - 1)

    def _check(self) -> None:
        n = self.dot_rows * self.dot_cols
        if self.pattern == "dense" and not DENSE_DOTS[0] <= n <= DENSE_DOTS[1]:
            raise ConfigError(
                f"tactile.dot_rows * tactile.dot_cols must be in [{DENSE_DOTS[0]}, "
                f"{DENSE_DOTS[1]}] dots for pattern 'dense', got {self.dot_rows} x "
                f"{self.dot_cols} = {n}"
            )

    @classmethod
    def pins(cls, **overrides: Any) -> TactileStyle:
        """The old finger's image: a dot on every pin tip and its optical layout
        (:data:`PINS_PRESET`); the default style is the dense pattern."""
        return cls(**{**PINS_PRESET, **overrides})


# --- the lens -------------------------------------------------------------------------------
class FisheyeLens:
    """The finger camera's fisheye lens, shared by both tactile renderers.

    The camera sits on the cone axis ``camera_x`` metres from the finger-frame origin (the lens,
    ``tactile_cam``; 0 by default) and looks along ``+x``. Image right is the finger's ``+z``, image
    up its ``+y`` (the membrane side). The lens is an **equidistant fisheye** by default: the image
    radius grows linearly with the angle ``alpha`` from the optical axis, ``r = f * alpha``, with
    ``f = principal_v * size / fov_half_angle`` px/rad (``projection`` picks the equisolid or the
    orthographic fisheye instead, with ``f`` such that ``fov_half_angle`` still maps to the top
    edge) and the principal point at ``(0.5 * size, principal_v * size)`` (shifted toward the
    bottom so the membrane half fills the image). :class:`FisheyeLens` projects points to pixels
    (the analytic renderer) and turns pixels back into viewing rays (the offscreen renderer, which
    renders a pinhole image and resamples it onto this lens).
    """

    def __init__(self, style: TactileStyle):
        s = style.size
        self.size = s
        self.camera_x = float(style.camera_x)
        self.c = np.array([style.principal_u * s, style.principal_v * s])
        self.projection = style.projection
        # px per rad on the axis: the angle fov_half_angle maps to the top edge
        self.f = (style.principal_v * s) / float(_mapping(self.projection, style.fov_half_angle))

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) of finger-frame points (n, 3); pixel centres at k + 0.5."""
        x, y, z = points[:, 0] - self.camera_x, points[:, 1], points[:, 2]
        rho = np.hypot(y, z)
        alpha = np.arctan2(rho, x)
        rad = self.f * _mapping(self.projection, alpha)
        inv = np.divide(rad, rho, out=np.zeros_like(rho), where=rho > 1e-12)
        out = np.empty((len(points), 2))
        out[:, 0] = self.c[0] + inv * z
        out[:, 1] = self.c[1] - inv * y
        return out

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Distance [m] of finger-frame points (n, 3) from the camera."""
        p = points - np.array([self.camera_x, 0.0, 0.0])
        return np.sqrt(np.einsum("ij,ij->i", p, p))

    def rays(self, uv: np.ndarray) -> np.ndarray:
        """Unit viewing directions (..., 3) in the finger frame of pixel coordinates (..., 2)."""
        du = uv[..., 0] - self.c[0]
        dv = self.c[1] - uv[..., 1]
        rad = np.hypot(du, dv)
        alpha = _inverse(self.projection, rad / self.f)
        s = np.divide(np.sin(alpha), rad, out=np.zeros_like(rad), where=rad > 1e-12)
        return np.stack([np.cos(alpha), s * dv, s * du], axis=-1)

    def max_angle(self) -> float:
        """Largest angle from the optical axis [rad] seen by any pixel (at an image corner)."""
        corners = np.array([[0.0, 0.0], [self.size, 0.0], [0.0, self.size], [self.size] * 2])
        rad = np.hypot(corners[:, 0] - self.c[0], corners[:, 1] - self.c[1])
        return float(_inverse(self.projection, rad.max() / self.f))


def _mapping(projection: str, alpha: np.ndarray | float) -> np.ndarray:
    """Image radius per unit focal length of rays at ``alpha`` [rad] from the axis."""
    if projection == "equisolid":
        return 2.0 * np.sin(0.5 * np.asarray(alpha))
    if projection == "orthographic":
        return np.sin(np.minimum(alpha, 0.5 * np.pi))
    return np.asarray(alpha)


def _inverse(projection: str, r: np.ndarray | float) -> np.ndarray:
    """Ray angle [rad] of image radius ``r`` per unit focal length (the lens's image circle
    clamps the angle to 90 degrees for the orthographic lens, 180 for the equisolid)."""
    if projection == "equisolid":
        return 2.0 * np.arcsin(np.minimum(0.5 * np.asarray(r), 1.0))
    if projection == "orthographic":
        return np.arcsin(np.minimum(r, 1.0))
    return np.asarray(r)


class TactileRenderer:
    """Turns pin travels (membrane deformation) into 64x64x3 uint8 tactile images.

    The analytic backend: NumPy splatting, no OpenGL (see the module docstring);
    :class:`~strawpush.sim.render_offscreen.OffscreenTactileRenderer` is the OpenGL one (this
    class with its own ``_render_clean``).

    Args:
        geometry: finger geometry (pin grid).
        style: appearance and dot pattern.
    """

    def __init__(self, geometry: FingerGeometry | None = None, style: TactileStyle | None = None):
        self.geometry = geometry or FingerGeometry()
        self.style = style or TactileStyle()
        st = self.style
        self.dots = DotField(self.geometry, st)
        self.lens = FisheyeLens(st)
        self.n_markers = self.dots.n_pins  # the length of a travel vector
        self.n_dots = self.dots.n_dots
        # printed dot size per dot (None: all alike, as in the pins pattern)
        self.dot_scale = None
        if st.dot_size_exponent > 0:
            d_rest = self.lens.distance(self.dots.rest)
            self.dot_scale = (d_rest / st.marker_ref_dist) ** st.dot_size_exponent
        if self.dots.size_factor is not None:  # this unit's printing (TactileStyle.dot_seed)
            scale = 1.0 if self.dot_scale is None else self.dot_scale
            self.dot_scale = scale * self.dots.size_factor
        r_max = float(np.max(self.dot_radius_px(self.dots.rest)))
        self._half = max(3, int(np.ceil(1.25 * r_max + 1.0)))  # splat window half-width [px]
        self._pad = self._half + 5  # canvas margin: windows never leave it
        self._background = self._make_background()
        color = np.asarray(self.style.marker_color, dtype=np.float64)
        lut = np.rint(np.linspace(0.0, 1.0, 256)[:, None] * color).astype(np.uint8)
        self._marker_lut = np.ascontiguousarray(lut.reshape(1, 256, 3))
        w = np.arange(-self._half, self._half + 1)
        du, dv = np.meshgrid(w, w)
        self._win_du = du.ravel()[None, :]
        self._win_dv = dv.ravel()[None, :]
        self._reference: np.ndarray | None = None  # drawn on first use (by the subclass's GL)

    # --- public -------------------------------------------------------------------------------
    @property
    def reference(self) -> np.ndarray:
        """Image of the untouched membrane (a copy)."""
        if self._reference is None:
            self._reference = self._render_clean(np.zeros(self.n_markers))
        return self._reference.copy()

    def dot_radius_px(self, points: np.ndarray) -> np.ndarray:
        """Imaged radius [px] of the dots at ``points`` (n_dots, 3)."""
        st = self.style
        inv = st.marker_ref_dist / np.maximum(self.lens.distance(points), 1e-3)
        radius = st.marker_radius_px * inv
        return radius if self.dot_scale is None else radius * self.dot_scale

    def dot_brightness(self, points: np.ndarray) -> np.ndarray:
        """LED irradiance of the dots at ``points`` (n_dots, 3), 0.15..1 (1 = white)."""
        st = self.style
        dist = self.lens.distance(points)
        inv = st.marker_ref_dist / np.maximum(dist, 1e-3)
        x = points[:, 0] - self.lens.camera_x
        cos_a = np.minimum(np.maximum(x, 0.0) / np.maximum(dist, 1e-9), 1.0)
        return np.clip(st.led_gain * cos_a**st.led_beam_power * inv * inv, 0.15, 1.0)

    def render(self, travel: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        """Tactile image (H, W, 3) uint8 for pin travels ``travel`` (n_pins,) [m] (or pin
        displacements (n_pins, 3)).

        ``rng`` draws Gaussian pixel noise of ``style.noise_std`` grey levels (clipped to 0..255)
        when that is > 0; pass a seeded generator (none: ConfigError).
        """
        img, sd = self._render_clean(travel), self.style.noise_std
        if sd <= 0:
            return img
        if rng is None:
            raise ConfigError("style.noise_std > 0 needs an np.random.Generator `rng`")
        noisy = img.astype(np.float32) + rng.normal(0.0, sd, img.shape)
        return np.clip(noisy, 0, 255).astype(np.uint8)

    def _render_clean(self, travel: np.ndarray) -> np.ndarray:
        st = self.style
        pts = self.dots.positions(travel)
        uv = self.lens.project(pts)
        radius = self.dot_radius_px(pts)
        bright = self.dot_brightness(pts)
        # Splat anti-aliased disks, all markers at once: the coverage of each pixel in a
        # window around each marker is clip(radius + 0.5 - distance, 0, 1); overlapping white
        # dots on the dark interior composite by maximum. The canvas has a margin of _pad
        # pixels so that windows never leave it (centres far outside are clamped to the margin,
        # where their coverage of the visible image is zero).
        size, pad, h = st.size, self._pad, self._half
        px = np.clip(np.floor(uv), -pad + h, size + pad - h - 1).astype(np.int64)
        uu = px[:, 0:1] + self._win_du  # (n, (2h+1)^2)
        vv = px[:, 1:2] + self._win_dv
        du = uu + 0.5 - uv[:, 0:1]
        dv = vv + 0.5 - uv[:, 1:2]
        cov = np.clip(radius[:, None] + 0.5 - np.sqrt(du * du + dv * dv), 0.0, 1.0)
        cov *= bright[:, None]
        w = size + 2 * pad
        layer = np.zeros(w * w)
        np.maximum.at(layer, ((vv + pad) * w + (uu + pad)).ravel(), cov.ravel())
        lay = layer.reshape(w, w)[pad : pad + size, pad : pad + size]
        return self.compose((lay * 255.0 + 0.5).astype(np.uint8))

    def compose(self, level: np.ndarray) -> np.ndarray:
        """The image of a marker layer ``level`` (H, W) uint8 (dot coverage x LED irradiance,
        255 = a white dot fully lit): mapped through ``marker_color`` and composited over the
        background by maximum (the dots are light on the dark interior, not paint over it)."""
        markers = cv2.LUT(cv2.cvtColor(level, cv2.COLOR_GRAY2BGR), self._marker_lut)
        return np.maximum(self._background, markers)

    # --- helpers ------------------------------------------------------------------------------
    def _make_background(self) -> np.ndarray:
        st = self.style
        s = st.size
        vv, uu = np.mgrid[0:s, 0:s].astype(float)
        du = (uu - self.lens.c[0]) / s
        dv = (vv - self.lens.c[1] * 0.55) / s
        glow = np.exp(-(du**2 + dv**2) / 0.18)
        img = np.asarray(st.background)[None, None, :] + glow[..., None] * np.asarray(st.vignette)
        return np.clip(img, 0, 255).astype(np.uint8)
