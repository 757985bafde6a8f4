"""One CLM sample's printing and mounting of the finger: its dots, LEDs and principal point.

``strawpush generate clm``'s ``--dot-jitter-range``, ``--dot-size-jitter-range``,
``--mounting``, ``--led-range`` and ``--glow-range`` (``ClmConfig``) draw, per sample, what a
finger unit fixes once (``FingerUnit``: the pseudo-real unit's jittered dots, LEDs and camera
mounting), so that a model trained on the set has seen many units' printing. A sample's draw
(:func:`draw_print`, from a stream of its own) is a :class:`PrintDraw`, which
:meth:`PrintDraw.apply` turns into the sample's ``TactileStyle`` and :meth:`PrintDraw.record`
into the shard's per-sample record (docs/dataset.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from strawpush.sim.tactile import TactileStyle

__all__ = ["PRINT_STREAM", "PrintDraw", "draw_print"]

#: the third entropy word of a sample's printing-and-mounting stream (:func:`draw_print`)
PRINT_STREAM = 0xD075


class PrintDraw(NamedTuple):
    """One sample's printing and mounting of the finger (:func:`draw_print`): the dots' jitter
    [mm] and radius jitter and their seed, the principal point's move [tactile px, u right, v
    down], the LEDs' gain and glow scales; None: the finger's own."""

    dot_jitter_mm: float | None
    dot_size_jitter: float | None
    dot_seed: int | None
    mounting_px: tuple[float, float] | None
    led_scale: float | None
    glow_scale: float | None

    def apply(self, style: TactileStyle) -> TactileStyle:
        """``style`` (the finger's, :meth:`Finger.style`) printed and mounted as drawn: the
        dots' jitters and seed replaced, the principal point moved (kept inside its range, as
        a unit's own offset is), the LED gain and glow scaled."""
        ch: dict = {}
        if self.dot_seed is not None:
            ch["dot_seed"] = self.dot_seed
        if self.dot_jitter_mm is not None:
            ch["dot_jitter"] = self.dot_jitter_mm / 1000.0
        if self.dot_size_jitter is not None:
            ch["dot_size_jitter"] = self.dot_size_jitter
        if self.mounting_px is not None:
            du, dv = self.mounting_px
            ch["principal_u"] = style.principal_u + du / style.size
            ch["principal_v"] = min(style.principal_v + dv / style.size, 1.0)
        if self.led_scale is not None:
            ch["led_gain"] = style.led_gain * self.led_scale
        if self.glow_scale is not None:
            ch["vignette"] = tuple(c * self.glow_scale for c in style.vignette)
        return style.replace(**ch)

    def record(self) -> dict:
        """The drawn fields (the shard's per-sample attributes; mounting as [u, v])."""
        d = {k: v for k, v in self._asdict().items() if v is not None}
        if self.mounting_px is not None:
            d["mounting_px"] = list(self.mounting_px)
        return d


def draw_print(
    seed: int,
    k: int,
    dot_jitter_range_mm: tuple[float, float] | None = None,
    dot_size_jitter_range: tuple[float, float] | None = None,
    mounting_px: tuple[float, float] | None = None,
    led_range: tuple[float, float] | None = None,
    glow_range: tuple[float, float] | None = None,
) -> PrintDraw:
    """Sample ``k``'s printing and mounting under the ranges (``ClmConfig``'s fields of the
    same names; None: the finger's own).

    Drawn from a stream of its own, ``SeedSequence([seed, k, PRINT_STREAM])``: six uniforms
    and a 32-bit dot seed, always all of them, so each option's draw does not depend on the
    others and every other draw of the sample is that of a set made without them. The dot
    seed is kept when either dot range is set (each sample prints its own dots)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, k, PRINT_STREAM]))
    u = rng.random(6)
    dot_seed = int(rng.integers(0, 2**32))

    def draw(r: tuple[float, float] | None, x: float) -> float | None:
        return None if r is None else float(r[0] + (r[1] - r[0]) * x)

    mount = None
    if mounting_px is not None:
        hu, hv = mounting_px
        mount = (float(hu * (2.0 * u[2] - 1.0)) + 0.0, float(hv * (2.0 * u[3] - 1.0)) + 0.0)
    dots = dot_jitter_range_mm is not None or dot_size_jitter_range is not None
    return PrintDraw(
        dot_jitter_mm=draw(dot_jitter_range_mm, u[0]),
        dot_size_jitter=draw(dot_size_jitter_range, u[1]),
        dot_seed=dot_seed if dots else None,
        mounting_px=mount,
        led_scale=draw(led_range, u[4]),
        glow_scale=draw(glow_range, u[5]),
    )
