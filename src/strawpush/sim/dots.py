"""The printed dot pattern on the inner membrane and how the pins' motion moves it.

Two patterns (``TactileStyle.pattern``):

* ``"pins"`` (the old finger): one dot at the inner tip of every pin of
  :meth:`~strawpush.scene.finger.FingerGeometry.pins` (10 x 7 = 70 dots).
* ``"dense"`` (the default): a linear pattern of ``dot_rows x dot_cols`` dots (centred bins along
  the membrane's axis, from the base ring to the tip, and around the whole half circumference, from
  -90 to +90 degrees). The physical degrees of freedom stay the pins: the travel field and its
  slopes are interpolated bilinearly over (axial position, angle) from the pin grid (constant beyond
  the outermost pin rows and columns).

Each dot is the tip of a pin of length ``pin_length`` normal to the membrane. A pin with travel
``q`` moves its tip inward along the normal by ``q``; where the membrane is dented its normal tilts
by the local slope of the travel field, so the tip moves by ``-pin_length * grad(q)`` too (the
radial marker pattern around a TacTip contact). The slope is taken by finite differences on the
pin grid (``np.gradient``: central inside, one-sided at the edges). A pin displacement
``(n_pins, 3)`` (normal travel plus tangential shear, finger frame) is accepted as well: its
inward normal component is the travel and its tangential part moves the dots as it is.

``deadband`` (10 um) is subtracted from every travel first, so invisible gravity sag (~2 um)
leaves the image exactly the reference image.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from strawpush.core.errors import ConfigError
from strawpush.scene.finger import FingerGeometry

__all__ = ["PATTERNS", "DotField", "DotStyle"]

#: the printed dot patterns (``TactileStyle.pattern``)
PATTERNS = ("pins", "dense")


class DotStyle(Protocol):
    """The fields of :class:`~strawpush.sim.tactile.TactileStyle` the dot field reads."""

    @property
    def pattern(self) -> str: ...
    @property
    def dot_rows(self) -> int: ...
    @property
    def dot_cols(self) -> int: ...
    @property
    def pin_length(self) -> float: ...
    @property
    def deadband(self) -> float: ...
    @property
    def dot_jitter(self) -> float: ...
    @property
    def dot_size_jitter(self) -> float: ...
    @property
    def dot_seed(self) -> int: ...


class DotField:
    """Dot rest positions and their positions for given pin travels (finger frame, metres).

    Attributes: ``rest`` (n_dots, 3) rest positions; ``n_dots``; ``n_pins``; ``size_factor``
    (n_dots,) each dot's printed radius over the design's (None: as designed).

    A unit's printing variation (``dot_jitter``, ``dot_size_jitter``, drawn from ``dot_seed``)
    moves each rest position in the membrane's tangent plane (along it and around it) and scales
    each dot's radius; the dots then move with the pin field as the design's do.
    """

    def __init__(self, geometry: FingerGeometry, style: DotStyle):
        g = geometry  # style: a TactileStyle, its pattern checked when it was built
        self.style = style
        pins = g.pins()
        self.n_pins = len(pins.position)
        self._normal_pin = pins.normal.copy()
        self._grid = (g.n_rows, g.n_cols)
        self._ds_axial = g.row_spacing * np.sqrt(1.0 + g.slope**2)
        dth = float(g.col_theta()[1] - g.col_theta()[0])
        self._inv_ds_circ = 1.0 / (g.radius(g.row_x()) * dth)[:, None]  # (n_rows, 1)
        if style.pattern == "pins":
            x, th = pins.position[:, 0], pins.theta
            self._interp: np.ndarray | None = None
        else:
            x, th = _dense_grid(g, style.dot_rows, style.dot_cols)
            self._interp = _bilinear(g, x, th)
        self.x, self.theta = x, th
        surface, self.normal, axial = g.surface(x, th)
        self._axial_s = axial / self._ds_axial
        self._tangent = np.stack([np.zeros_like(th), -np.sin(th), np.cos(th)], axis=1)
        self.rest = surface - self.normal * style.pin_length
        self.n_dots = len(self.rest)
        self.size_factor: np.ndarray | None = None
        if style.dot_jitter > 0 or style.dot_size_jitter > 0:
            rng = np.random.default_rng(np.random.SeedSequence([int(style.dot_seed), 0xD07]))
            j = rng.normal(0.0, style.dot_jitter, (self.n_dots, 2))
            tangent_unit = self._tangent  # unit vectors: around the membrane; axial: along it
            self.rest = self.rest + j[:, :1] * axial + j[:, 1:] * tangent_unit
            size = 1.0 + rng.normal(0.0, style.dot_size_jitter, self.n_dots)
            self.size_factor = np.clip(size, 0.5, 1.5) if style.dot_size_jitter > 0 else None

    def check(self, travel: np.ndarray) -> np.ndarray:
        """``travel`` as a float array: pin travels (n_pins,) or displacements (n_pins, 3)."""
        q = np.asarray(travel, dtype=float)
        if q.shape not in ((self.n_pins,), (self.n_pins, 3)):
            raise ConfigError(
                f"pin travel must have shape ({self.n_pins},) (or ({self.n_pins}, 3) "
                f"displacements), got {q.shape}"
            )
        if not np.all(np.isfinite(q)):
            raise ConfigError("pin travel contains NaN or inf (unstable physics?)")
        return q

    def at_dots(self, per_pin: np.ndarray) -> np.ndarray:
        """Per-pin values (n_pins, ...) at the dots (n_dots, ...): the pins' own values for the
        ``pins`` pattern, interpolated bilinearly over (axial position, angle) for ``dense``."""
        return per_pin if self._interp is None else self._interp @ per_pin

    def positions(self, travel: np.ndarray) -> np.ndarray:
        """Dot positions (n_dots, 3) for pin travels (n_pins,) [m, inward] or pin
        displacements (n_pins, 3) [m, finger frame]."""
        q = self.check(travel)
        shear = None
        if q.ndim == 2:
            normal_part = np.einsum("ij,ij->i", q, self._normal_pin)
            shear = q - normal_part[:, None] * self._normal_pin
            q = -normal_part  # inward travel
        db = self.style.deadband
        q = np.sign(q) * np.maximum(np.abs(q) - db, 0.0)
        g_ax, g_c = np.gradient(q.reshape(self._grid))  # per grid step: along, around
        g_ax, g_c = g_ax.ravel(), (g_c * self._inv_ds_circ).ravel()
        if self._interp is not None:
            q, g_ax, g_c = self.at_dots(q), self.at_dots(g_ax), self.at_dots(g_c)
            shear = None if shear is None else self.at_dots(shear)
        tilt = g_ax[:, None] * self._axial_s + g_c[:, None] * self._tangent
        pos = self.rest - self.normal * q[:, None] - self.style.pin_length * tilt
        return pos if shear is None else pos + shear


def _dense_grid(g: FingerGeometry, rows: int, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """(axial position, angle) of a rows x cols linear pattern over the whole half cone."""
    xs = g.x_base + (np.arange(rows) + 0.5) * (g.length / rows)
    ths = -0.5 * np.pi + (np.arange(cols) + 0.5) * (np.pi / cols)
    x, th = np.meshgrid(xs, ths, indexing="ij")
    return x.ravel(), th.ravel()


def _bilinear(g: FingerGeometry, x: np.ndarray, th: np.ndarray) -> np.ndarray:
    """(n_dots, n_pins) weights interpolating the pin grid bilinearly at (x, th), clamped to
    the grid (constant beyond its outermost rows and columns)."""
    w = np.zeros((len(x), g.n_rows * g.n_cols))
    r_lo, r_frac = _cell(g.row_x(), x)
    c_lo, c_frac = _cell(g.col_theta(), th)
    i = np.arange(len(x))
    for dr, wr in ((0, 1.0 - r_frac), (1, r_frac)):
        for dc, wc in ((0, 1.0 - c_frac), (1, c_frac)):
            np.add.at(w, (i, (r_lo + dr) * g.n_cols + c_lo + dc), wr * wc)
    return w


def _cell(knots: np.ndarray, coord: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the grid cell holding each ``coord`` and the fraction across it (clamped)."""
    t = np.interp(coord, knots, np.arange(len(knots), dtype=float))
    lo = np.minimum(np.floor(t).astype(int), len(knots) - 2)
    return lo, t - lo
