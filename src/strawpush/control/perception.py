"""What the controllers read from a tactile image: contact or not, and where (the CLM).

:class:`ContactEstimator` holds the untouched reference image and a CLM and gives, for uint8
tactile images, the stem location along the cone axis [mm]; :meth:`~ContactEstimator.in_contact`
decides from the image alone whether anything touches the membrane. The CLM runs as an ONNX
Runtime graph on one thread (:func:`~strawpush.models.onnx_files.clm_onnx`, exported when the
estimator is made, or the ``clm.onnx`` of a folder ``strawpush models export`` wrote): 0.32 ms
for one frame on one core of the development VM, against 0.77 ms for the fastest PyTorch
forward we wrote (docs/models.md).

**A second contact.** In a cluster a neighbour can press on the membrane beside the main stem,
and the CLM then reads the mixture: 13-16 mm toward the neighbour when it presses above 0.3 N
in the cluster circular push (docs/models.md, "Several contacts"). In the default finger's image
the dots run along rays from the cone's tip (the bottom centre), and a contact's distance from
there falls with its location along the axis (:func:`radius_px`, :data:`RADIUS_FIT`). Given the
main stem's last location, :meth:`ContactEstimator.separate` looks for difference energy more
than :attr:`~ContactEstimator.second_px` toward the tip of it (where the closed loop turns the
finger into the neighbours); above :attr:`~ContactEstimator.second_energy` it flags a second
contact and reads the CLM on the image with that part masked out.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np

from strawpush.core.errors import ConfigError
from strawpush.models.onnx_files import clm_onnx, ort_session
from strawpush.models.weights import exported, weights_path

if TYPE_CHECKING:  # pragma: no cover - the models load torch
    from strawpush.models.clm import CLMNet

__all__ = ["RADIUS_FIT", "ContactEstimator", "onnx_file", "radius_px"]

#: a contact at ``x`` mm from the lens shows ``a * x + b`` px from the tip in the default finger's
#: image: least squares of the difference energy's mean radius on the frames where the main stem
#: touches alone, 80 cluster pushes (``experiments/neighbour_contacts.py`` prints the fit)
RADIUS_FIT = (-0.900, 51.0)


def radius_px(size: int = 64) -> np.ndarray:
    """(size, size): each pixel's distance from the bottom centre of the image, where the
    default finger's dot rays meet (the cone's tip) [px]."""
    v, u = np.mgrid[0:size, 0:size]
    return np.hypot(u - (size - 1) / 2, v - (size - 0.5))


def onnx_file(kind: str, spec: Any) -> Path | None:
    """The exported ``.onnx`` file a ``kind`` weights ``spec`` names, else None."""
    if not spec or not isinstance(spec, (str, Path)):
        return None
    p = weights_path(kind, spec)
    return p if p.suffix == ".onnx" else None


_RADIUS = radius_px()


class ContactEstimator:
    """CLM location [mm] and contact detection on uint8 (64, 64, 3) BGR tactile images.

    ``clm``: a CLM run folder / ``.pt`` file, a loaded ``CLMNet``, None for the shipped weights
    (:func:`~strawpush.models.checkpoints.load_model`), or a folder of exported ONNX files (its
    ``clm.onnx``, run as it is: :attr:`net` is None). :attr:`source` and :attr:`trained_on` say
    where the CLM came from and what it was trained under (None for a CLMNet given). A frame is
    "in contact" when at least :attr:`contact_pixels` pixel channels differ from the reference
    by more than :attr:`contact_grey` grey levels.
    """

    backend: ClassVar[str] = "onnxruntime"
    contact_grey: ClassVar[float] = 12.0
    contact_pixels: ClassVar[int] = 6
    #: a second contact: difference energy (the sum of |image - reference| over pixels and
    #: channels, in units of 255 grey levels) more than ``second_px`` toward the tip of the main
    #: stem above ``second_energy``; chosen on recorded cluster pushes (not the benchmark's
    #: trials), where no frame with the main stem alone passed it (docs/models.md)
    second_px: ClassVar[float] = 14.0
    second_energy: ClassVar[float] = 4.0

    def __init__(self, clm: Any = None):
        #: the exported file the CLM runs from (None: built from weights)
        self.file = onnx_file("clm", clm)
        self.net: CLMNet | None = None
        if self.file is not None:
            entry = exported(self.file)
            _, c, h, w = entry["inputs"][0]["shape"]
            self.image_shape = (int(h), int(w), int(c))
            self.source = str(self.file)
            self.trained_on = entry["weights"]["clm"]["trained_on"]
            self._session = ort_session(self.file)
        else:
            from strawpush.models.checkpoints import load_model  # loads torch

            loaded = load_model("clm", clm)
            self.source, self.trained_on = loaded.source, loaded.trained_on
            net = self.net = cast("CLMNet", loaded.net).float().eval()
            self.image_shape = net.image_shape
            self._session = ort_session(clm_onnx(net))
        self._ref: tuple[np.ndarray, np.ndarray] | None = None

    def set_reference(self, reference: np.ndarray) -> None:
        ref = np.asarray(reference)
        if ref.shape != self.image_shape or ref.dtype != np.uint8:
            raise ConfigError(
                f"reference image must be uint8 {self.image_shape}, got {ref.dtype} {ref.shape}"
            )
        self._ref = (ref, np.ascontiguousarray((ref.astype(np.float32) / 255.0).transpose(2, 0, 1)))

    def _refs(self) -> tuple[np.ndarray, np.ndarray]:
        """The reference image as given (uint8) and as the CLM's input reads it."""
        if self._ref is None:
            raise ConfigError("ContactEstimator: set_reference() first")
        return self._ref

    @property
    def reference(self) -> np.ndarray:
        """The reference image (3, 64, 64) float32 in [0, 1]."""
        return self._refs()[1]

    def in_contact(self, image: np.ndarray) -> bool:
        """Whether the membrane is touched, from the image alone."""
        d = np.abs(image.astype(np.int16) - self._refs()[0])
        return int(np.count_nonzero(d > self.contact_grey)) >= self.contact_pixels

    def diff(self, images: np.ndarray, references: np.ndarray | None = None) -> np.ndarray:
        """(N, 3, 64, 64) float32 ``image - reference`` in [-1, 1] (N uint8 images, or one);
        ``references``: one uint8 image per image, or one for all (None: the one set)."""
        a = self._images(images, "tactile images")
        if references is None:
            ref = self.reference
        else:
            r = self._images(references, "reference images")
            if len(r) not in (1, len(a)):
                raise ConfigError(f"{len(r)} reference images for {len(a)} images: give 1 or N")
            ref = (r.astype(np.float32) / 255.0).transpose(0, 3, 1, 2)
        return (a.astype(np.float32) / 255.0).transpose(0, 3, 1, 2) - ref

    def _images(self, images: np.ndarray, what: str) -> np.ndarray:
        a = np.asarray(images)
        if a.ndim == 3:
            a = a[None]
        if a.shape[1:] != self.image_shape or a.dtype != np.uint8:
            raise ConfigError(
                f"{what} must be uint8 {self.image_shape} (one, or N of them), got {a.dtype} "
                f"{a.shape}"
            )
        return a

    def locate_diff_mm(self, diff: Any) -> np.ndarray:
        """Locations [mm] (N,) float32 of difference images (N, 3, 64, 64)."""
        x = np.ascontiguousarray(np.asarray(diff), dtype=np.float32)
        return self._session.run(None, {"x": x})[0]

    def locate_mm(self, images: np.ndarray, references: np.ndarray | None = None) -> np.ndarray:
        """Locations [mm] (N,) of uint8 images (N, 64, 64, 3) or one image (64, 64, 3), against
        the reference set (or ``references``: one per image, or one; :meth:`diff`)."""
        return self.locate_diff_mm(self.diff(images, references)).astype(float)

    def separate(self, diff: np.ndarray, last_mm: float) -> float | None:
        """The main stem's location [mm] in the difference image ``diff`` (:meth:`diff`, one
        frame) read without a second contact found more than :attr:`second_px` toward the tip
        of ``last_mm`` (the main stem's last location); None when there is none (module
        docstring)."""
        if not np.isfinite(last_mm):
            return None
        d = diff
        a, b = RADIUS_FIT
        far = (a * last_mm + b) - _RADIUS > self.second_px  # toward the tip (smaller radius)
        if float(np.abs(d[0][:, far]).sum()) <= self.second_energy:
            return None
        return float(self.locate_diff_mm(d * ~far)[0])
