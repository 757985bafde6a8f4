"""Markers as a second representation of touch: the dots found in a tactile image and followed.

A TacTip's images are mostly its printed dots moving over a dark interior; a marker field (each
dot's displacement from where it sits on the untouched membrane) carries the contact with little
of the lighting, the LED glow or the camera's tone, which is why it transfers from simulation to a
real sensor where whole images do not. :class:`MarkerTracker` works on any 64x64 tactile image,
synthetic or a real camera's frame after :func:`~strawpush.sim.camera.preprocess`:

1. **the dot layer**: the grey image less its morphological opening (a white top-hat over a
   ``2 * BACKGROUND_PX + 1`` disk), which removes the smooth background and the LED glow and
   keeps what is smaller than that disk: the dots;
2. **finding the dots** (on the reference image, once): local maxima of the dot layer (3x3)
   above ``MIN_LEVEL`` grey levels, each refined to the intensity-weighted centroid of its
   ``(2 * WINDOW + 1)^2`` neighbourhood;
3. **following them** (every image): each dot's window moves to the weighted centroid of the
   dot layer inside it, ``ITERATIONS`` times (mean shift), starting from the dot's rest position;
   the displacement is where it ends minus the rest position, in pixels (u right, v down).

Dots closer than the window (the centre of the dense pattern, where its rays meet) are found as
one marker and followed together; a dot that leaves the image or fades keeps its window where the
weights vanish (displacement 0). The tracker is deterministic and pure NumPy + OpenCV.
"""

from __future__ import annotations

import cv2
import numpy as np

from strawpush.core.errors import ConfigError

__all__ = ["MarkerTracker"]


#: Half-width of each dot's window [px], radius of the background-removing opening [px] (larger
#: than a dot), a dot's least height above the background [grey levels] and the mean-shift steps
#: per image.
WINDOW = 1
BACKGROUND_PX = 3
MIN_LEVEL = 12.0
ITERATIONS = 5


class MarkerTracker:
    """The dots of ``reference`` (H, W, 3) or (H, W) uint8 (the untouched membrane's image, the
    sensor's reference image), followed in later images.

    Attributes: ``rest`` (n, 2) the dots' positions (u, v) in the reference [px]; ``n_markers``.
    """

    def __init__(self, reference: np.ndarray):
        self.shape = self._grey(reference).shape
        w = np.arange(-WINDOW, WINDOW + 1)
        dv, du = np.meshgrid(w, w, indexing="ij")
        self._du, self._dv = du.ravel()[None, :], dv.ravel()[None, :]
        layer = self.dot_layer(reference)
        peak = (layer == cv2.dilate(layer, np.ones((3, 3), np.float32))) & (layer >= MIN_LEVEL)
        v, u = np.nonzero(peak)
        if len(u) == 0:
            raise ConfigError(
                f"no dots found in the reference image (no local maximum {MIN_LEVEL:g} grey "
                "levels above the background): is it a tactile image of the untouched membrane?",
                param="reference",
            )
        self._start = np.stack([u, v], axis=1).astype(np.float64)
        self.rest = self._follow(layer)
        self.n_markers = len(self.rest)

    def _grey(self, image: np.ndarray) -> np.ndarray:
        a = np.asarray(image)
        if a.dtype != np.uint8 or a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] != 3):
            raise ConfigError(
                f"a tactile image must be uint8 (H, W, 3) or (H, W), got {a.dtype} {a.shape}",
                param="image",
            )
        return a.astype(np.float32) if a.ndim == 2 else a.astype(np.float32).mean(axis=2)

    def dot_layer(self, image: np.ndarray) -> np.ndarray:
        """(H, W) float32: the dots alone (the grey image less its opening), grey levels."""
        g = self._grey(image)
        if g.shape != getattr(self, "shape", g.shape):
            raise ConfigError(f"image is {g.shape}, the reference was {self.shape}", param="image")
        r = BACKGROUND_PX
        disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        return cv2.morphologyEx(g, cv2.MORPH_TOPHAT, disk)

    def _centroids(self, layer: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """Each window's weighted centroid, the windows centred on ``pos`` (n, 2) and sampled
        bilinearly (a window moves by fractions of a pixel, so mean shift converges)."""
        h, w = layer.shape
        pad = WINDOW + 2
        padded = np.pad(layer, pad)
        u = np.clip(pos[:, :1], 0.0, w - 1.0) + self._du  # (n, k) sample points
        v = np.clip(pos[:, 1:], 0.0, h - 1.0) + self._dv
        u0, v0 = np.floor(u), np.floor(v)
        fu, fv = u - u0, v - v0
        iu, iv = u0.astype(np.int64) + pad, v0.astype(np.int64) + pad
        wts = (
            padded[iv, iu] * (1 - fu) * (1 - fv)
            + padded[iv, iu + 1] * fu * (1 - fv)
            + padded[iv + 1, iu] * (1 - fu) * fv
            + padded[iv + 1, iu + 1] * fu * fv
        )
        total = wts.sum(axis=1)
        out = pos.copy()
        ok = total > 1e-6
        out[ok, 0] = (wts[ok] * u[ok]).sum(axis=1) / total[ok]
        out[ok, 1] = (wts[ok] * v[ok]).sum(axis=1) / total[ok]
        return out

    def positions(self, image: np.ndarray) -> np.ndarray:
        """(n, 2) float64: where each reference dot is in ``image`` (u, v) [px]."""
        return self._follow(self.dot_layer(image))

    def _follow(self, layer: np.ndarray) -> np.ndarray:
        # the same start (the reference's peaks) and steps for every image: the reference
        # itself reads displacement 0 exactly
        pos = self._start
        for _ in range(ITERATIONS):
            pos = self._centroids(layer, pos)
        return pos

    def displacements(self, image: np.ndarray) -> np.ndarray:
        """(n, 2) float32: each dot's displacement from its rest position (u, v) [px]."""
        return (self.positions(image) - self.rest).astype(np.float32)
