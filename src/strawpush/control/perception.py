"""What the controllers read from a tactile image: contact or not, and where (the CLM).

:class:`ContactEstimator` holds the untouched reference image and a CLM network and gives, for
uint8 tactile images, the stem location along the cone axis [mm]; :meth:`in_contact` decides
from the image alone whether anything touches the membrane (enough pixels changed from the
reference). Inference runs under ``torch.inference_mode`` - the per-step budget of the
controllers is a few ms - with three rewrites of the CLM's forward pass that give the same
numbers (tested against ``CLMNet.forward``):

* each 2x2 max pool is the max of four strided views (equal to ``MaxPool2d(2)``, ~8x faster
  at batch 10 on one core), taken *before* the ReLU (``max`` and ``relu`` commute), so the
  ReLU runs on a quarter of the values;
* the dense layers multiply by weights transposed once, contiguous (``addmm(b, x, W.T)``):
  the 4096x512 first layer takes half the time of ``F.linear``'s transposed read.

``backend="onnxruntime"`` (or ``"auto"``, the default, when onnxruntime and onnx are installed)
runs the CLM as an ONNX Runtime graph on one thread instead: 0.32 vs 0.77 ms for one frame on
one core of the development VM, the same locations to ~1e-5 mm (tested).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from strawpush.core.errors import ConfigError

__all__ = ["BACKENDS", "ContactEstimator", "check_backend", "onnx_or_none"]

#: where the controllers' models run (PDConfig / DFPCConfig / ContactEstimator ``backend``)
BACKENDS = ("auto", "torch", "onnxruntime")


def check_backend(backend: Any) -> str:
    """``backend`` if it is one of :data:`BACKENDS`, else a ConfigError."""
    if backend not in BACKENDS:
        raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    return str(backend)


def onnx_or_none(backend: str, what: str, build: Any, why_not: str | None = None) -> Any:
    """``build()`` (an ONNX Runtime session or step) for backend "onnxruntime" or "auto", or
    None for the PyTorch path: with "torch"; with "auto" when onnxruntime is missing, when
    ``why_not`` names a reason, or when building fails (a RuntimeWarning says so). With
    "onnxruntime" each of those is a ConfigError naming ``what`` and the reason."""
    if check_backend(backend) == "torch":
        return None
    from strawpush.models.fast_step import INSTALL_HINT, onnxruntime_available  # torch, onnx

    if why_not is None and not onnxruntime_available():
        why_not = f"onnxruntime and onnx are not installed ({INSTALL_HINT})"
    if why_not is not None:
        if backend == "onnxruntime":
            raise ConfigError(f"{what}: the onnxruntime backend cannot run: {why_not}")
        return None
    try:
        return build()
    except Exception as e:  # an export or runtime failure: say so, keep the torch path
        msg = f"{what}: the ONNX Runtime graph could not be built ({type(e).__name__}: {e})"
        if backend == "onnxruntime":
            raise ConfigError(msg) from e
        warnings.warn(f"{msg}; running it in PyTorch", RuntimeWarning, stacklevel=3)
        return None


def _pool(x: Any) -> Any:
    import torch  # the models: importing the controllers must not load torch

    return torch.maximum(
        torch.maximum(x[..., ::2, ::2], x[..., 1::2, ::2]),
        torch.maximum(x[..., ::2, 1::2], x[..., 1::2, 1::2]),
    )


class ContactEstimator:
    """CLM location [mm] and contact detection on uint8 (64, 64, 3) BGR tactile images.

    ``clm``: a CLM run folder / ``.pt`` file, a loaded ``CLMNet``, or None for the shipped
    weights. A frame is "in contact" when at least ``contact_pixels`` pixel channels differ from
    the reference by more than ``contact_grey`` grey levels.
    """

    def __init__(
        self,
        clm: Any = None,
        contact_grey: float = 12.0,
        contact_pixels: int = 6,
        backend: str = "auto",
    ):
        import torch  # the models: importing the controllers must not load torch

        from strawpush.models.clm import CLMNet, CLMPredictor  # loads torch

        #: where the CLM came from and what it was trained under (``trained_on``,
        #: :mod:`strawpush.models.trained_on`; None: not recorded, or a CLMNet given)
        self.source, self.trained_on = "the given CLM", None
        if isinstance(clm, CLMNet):
            net = clm
        elif clm is None or isinstance(clm, (str, Path)):
            loaded = CLMPredictor(clm)
            net, self.source, self.trained_on = loaded.model, loaded.source, loaded.trained_on
        else:
            raise ConfigError(
                f"clm must be a run folder, a .pt file, a CLMNet or None, got {type(clm).__name__}"
            )
        if not contact_grey > 0 or int(contact_pixels) < 1:
            raise ConfigError(
                f"contact_grey must be > 0 and contact_pixels >= 1, got {contact_grey}, "
                f"{contact_pixels}"
            )
        self.net = net.float().eval()
        # (conv, ) per feature stage and (weight^T contiguous, bias) per dense layer
        self._convs = [m for m in self.net.features if isinstance(m, torch.nn.Conv2d)]
        with torch.no_grad():
            self._dense = [
                (m.weight.detach().t().contiguous(), m.bias.detach().clone())
                for m in self.net.head
                if isinstance(m, torch.nn.Linear)
            ]
        self.contact_grey = float(contact_grey)
        self.contact_pixels = int(contact_pixels)
        self._torch = torch
        self._session = self._onnx_session(backend)
        #: where the CLM runs: "torch" or "onnxruntime"
        self.backend = "torch" if self._session is None else "onnxruntime"
        self._ref_u8: np.ndarray | None = None
        self._ref: Any = None

    def _onnx_session(self, backend: str) -> Any:
        def build() -> Any:
            from strawpush.models.fast_step import CLMmm, onnx_session  # loads torch and onnx

            h, w, c = self.net.image_shape
            example = (self._torch.zeros(2, c, h, w),)
            return onnx_session(CLMmm(self.net), example, ["x"], ["mm"], dynamic={"x": {0: "n"}})

        return onnx_or_none(backend, "the CLM", build)

    @property
    def image_shape(self) -> tuple[int, int, int]:
        return tuple(self.net.image_shape)  # type: ignore[return-value]

    def set_reference(self, reference: np.ndarray) -> None:
        ref = np.asarray(reference)
        if ref.shape != self.image_shape or ref.dtype != np.uint8:
            raise ConfigError(
                f"reference image must be uint8 {self.image_shape}, got {ref.dtype} {ref.shape}"
            )
        self._ref_u8 = ref
        t = self._torch.from_numpy(ref.astype(np.float32) / 255.0).permute(2, 0, 1)
        self._ref = t.contiguous()

    def _need_ref(self) -> None:
        if self._ref is None:
            raise ConfigError("ContactEstimator: set_reference() first")

    def in_contact(self, image: np.ndarray) -> bool:
        """Whether the membrane is touched, from the image alone."""
        self._need_ref()
        assert self._ref_u8 is not None
        d = np.abs(image.astype(np.int16) - self._ref_u8)
        return int(np.count_nonzero(d > self.contact_grey)) >= self.contact_pixels

    def diff(self, images: np.ndarray) -> Any:
        """(N, 3, 64, 64) float tensor of ``image - reference`` in [-1, 1] (N images uint8)."""
        self._need_ref()
        a = np.asarray(images)
        if a.ndim == 3:
            a = a[None]
        if a.shape[1:] != self.image_shape:
            raise ConfigError(f"tactile images must be {self.image_shape}, got {a.shape[1:]}")
        t = self._torch.from_numpy(a.astype(np.float32) / 255.0).permute(0, 3, 1, 2)
        return t - self._ref

    def locate_diff_mm(self, diff: Any) -> Any:
        """Locations [mm] (N,) tensor of difference tensors (N, 3, 64, 64) (no grad)."""
        torch = self._torch
        net = self.net
        if self._session is not None:
            x = np.ascontiguousarray(diff.detach().numpy(), dtype=np.float32)
            return torch.from_numpy(self._session.run(None, {"x": x})[0])
        with torch.inference_mode():
            x = diff * net.input_scale if net.input_scale != 1.0 else diff
            for conv in self._convs:  # conv, ReLU, MaxPool2d(2): pool first (they commute)
                x = torch.relu(_pool(conv(x)))
            x = x.flatten(1)
            last = len(self._dense) - 1
            for j, (wt, b) in enumerate(self._dense):
                x = torch.addmm(b, x, wt)
                if j < last:
                    x = torch.relu(x)
            return net.to_mm(x.squeeze(-1))

    def locate_mm(self, images: np.ndarray) -> np.ndarray:
        """Locations [mm] of uint8 images (N, 64, 64, 3) or one image (64, 64, 3)."""
        return self.locate_diff_mm(self.diff(images)).numpy().astype(float)

    def frame_diff(self, frames: Any) -> Any:
        """``frames - reference`` for float frames (N, 3, 64, 64) in [0, 1]."""
        self._need_ref()
        return frames - self._ref

    def locate_frames_mm(self, frames: Any) -> Any:
        """Locations [mm] of float frames (N, 3, 64, 64) in [0, 1] (e.g. TFM predictions)."""
        return self.locate_diff_mm(self.frame_diff(frames))
