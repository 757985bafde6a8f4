"""What the controllers read from a tactile image: contact or not, and where (the CLM).

:class:`ContactEstimator` holds the untouched reference image and a CLM and gives, for uint8
tactile images, the stem location along the cone axis [mm]; :meth:`~ContactEstimator.in_contact`
decides from the image alone whether anything touches the membrane. The CLM runs as an ONNX
Runtime graph on one thread (:func:`~strawpush.models.onnx_files.clm_onnx`, exported when the
estimator is made, or the ``clm.onnx`` of a folder ``strawpush models export`` wrote): 0.32 ms
for one frame on one core of the development VM, against 0.77 ms for the fastest PyTorch
forward we wrote (docs/models.md).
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

__all__ = ["ContactEstimator", "onnx_file"]


def onnx_file(kind: str, spec: Any) -> Path | None:
    """The exported ``.onnx`` file a ``kind`` weights ``spec`` names, else None."""
    if not spec or not isinstance(spec, (str, Path)):
        return None
    p = weights_path(kind, spec)
    return p if p.suffix == ".onnx" else None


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

    def diff(self, images: np.ndarray) -> np.ndarray:
        """(N, 3, 64, 64) float32 ``image - reference`` in [-1, 1] (N uint8 images, or one)."""
        ref = self.reference
        a = np.asarray(images)
        if a.ndim == 3:
            a = a[None]
        if a.shape[1:] != self.image_shape:
            raise ConfigError(f"tactile images must be {self.image_shape}, got {a.shape[1:]}")
        return (a.astype(np.float32) / 255.0).transpose(0, 3, 1, 2) - ref

    def locate_diff_mm(self, diff: Any) -> np.ndarray:
        """Locations [mm] (N,) float32 of difference images (N, 3, 64, 64)."""
        x = np.ascontiguousarray(np.asarray(diff), dtype=np.float32)
        return self._session.run(None, {"x": x})[0]

    def locate_mm(self, images: np.ndarray) -> np.ndarray:
        """Locations [mm] of uint8 images (N, 64, 64, 3) or one image (64, 64, 3)."""
        return self.locate_diff_mm(self.diff(images)).astype(float)
