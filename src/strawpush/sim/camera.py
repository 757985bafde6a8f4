"""The tactile camera between the membrane and the image: what a real capture does to it.

The renderers (:mod:`strawpush.sim.tactile`) draw the membrane as a perfect 64x64 camera would
see it. A real TacTip-style sensor is a small camera behind an LED-lit membrane, streamed as
MJPEG and preprocessed on the host; :class:`CameraModel` applies that chain to every rendered
frame, in the order light goes through it:

1. **exposure and LED drift**: the image scaled by ``exposure`` times a per-episode LED factor
   drawn uniformly in ``[1 - led_drift, 1 + led_drift]``;
2. **optics**: the camera mounted ``shift_px`` (x, y) off and ``rotation_deg`` turned about the
   image centre, ``blur_px`` of defocus (a Gaussian, in tactile pixels) and ``vignetting`` (the
   corners ``vignetting`` darker than the centre, falling off as r^2);
3. **the sensor** at its native resolution (``native_px``: the frame is resampled up to it):
   shot noise (``shot_noise`` grey levels at white, ~sqrt of the signal) and read noise
   (``read_noise`` grey levels), quantised to 8 bits;
4. **the stream**: MJPEG at ``jpeg_quality`` (0: lossless), a frame dropped (the previous one
   arrives again) with probability ``repeat_prob``;
5. **the host**: :func:`preprocess`, the same function the real camera's frames go through
   (:mod:`strawpush.robots.camera`): a crop, a rotation, a LANCZOS (or area) resize to 64x64 and
   the mask.

:data:`PROFILES`: ``ideal`` does nothing at all (bit-identical to the renderer), ``real`` is the
authors' rig as far as it is known (docs/tactile.md gives each value's source or marks it an
estimate). :func:`camera_from` reads a profile name, ``"real,jpeg_quality=50"`` or a dict, as
``--camera`` does; :class:`TactileCamera` is one episode's camera (its LED factor, its random
stream, its last frame), seeded like the loop's delays.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from strawpush.core.config import Config, profile_spec, setting
from strawpush.core.constants import MAX_NOISE_STD
from strawpush.core.errors import SensorError

__all__ = [
    "IMAGE_SIZE",
    "PROFILES",
    "CameraModel",
    "TactileCamera",
    "camera_from",
    "camera_setting",
    "circle_mask",
    "preprocess",
]

#: Side of the tactile image [px] (the dataset schema's).
IMAGE_SIZE = 64
_ROTATE = {90: 0, 180: 1, 270: 2}  # cv2.ROTATE_90_CLOCKWISE, ROTATE_180, ROTATE_90_COUNTERCLOCKWISE
_INTERPOLATION = ("area", "lanczos")
#: frames averaged into a captured reference image (what the real camera's reference_frames does)
REFERENCE_FRAMES = 10


def circle_mask(size: int, radius_frac: float) -> np.ndarray:
    """Boolean (size, size): True inside the centred circle of radius ``radius_frac`` times
    half the side."""
    yy, xx = np.mgrid[0:size, 0:size]
    c = (size - 1) / 2.0
    r = radius_frac * size / 2.0
    return ((xx - c) ** 2 + (yy - c) ** 2) <= r * r


def preprocess(
    raw: np.ndarray,
    crop: tuple[int, int, int, int] | None = None,
    rotate: int = 0,
    mask: np.ndarray | None = None,
    size: int = IMAGE_SIZE,
    interpolation: str = "area",
) -> np.ndarray:
    """A raw camera frame -> the (size, size, 3) uint8 BGR tactile image: the real camera's and
    the simulated one's (one function).

    crop: ``(x, y, w, h)`` in the raw frame (None: the centred square); rotate: degrees
    clockwise (0/90/180/270); mask: boolean (size, size), False pixels are set to 0;
    interpolation: ``area`` or ``lanczos`` (the authors' pipeline).
    """
    import cv2  # OpenCV: loaded by the first frame, not when a module importing this is

    img = np.asarray(raw)
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    if img.ndim != 3 or img.shape[2] != 3:
        raise SensorError(f"camera frame has shape {img.shape}; expected (H, W, 3) BGR or (H, W)")
    h, w = img.shape[:2]
    if crop is None:
        s = min(h, w)
        x, y, cw, ch = (w - s) // 2, (h - s) // 2, s, s
    else:
        x, y, cw, ch = crop
        if x + cw > w or y + ch > h:
            raise SensorError(
                f"camera.crop [x, y, w, h] = {list(crop)} exceeds the {w}x{h} camera frame"
            )
    img = img[y : y + ch, x : x + cw]
    if rotate:
        img = cv2.rotate(img, _ROTATE[rotate])
    inter = cv2.INTER_LANCZOS4 if interpolation == "lanczos" else cv2.INTER_AREA
    out = cv2.resize(img, (size, size), interpolation=inter)
    if out.dtype != np.uint8:
        out = np.clip(out, 0, 255).astype(np.uint8)
    if mask is not None:
        out[~mask] = 0
    return np.ascontiguousarray(out)


@dataclass(frozen=True)
class CameraModel(Config):
    """The capture chain of the module docstring, one field per stage (all off: ``ideal``)."""

    SECTION: ClassVar[str] = "camera_model"

    name: str = "custom"
    exposure: float = setting(1.0, lo=0.1, hi=4.0)
    led_drift: float = setting(0.0, lo=0.0, hi=0.5)
    shift_px: tuple[float, float] = setting((0.0, 0.0), lo=-8.0, hi=8.0, unit="px")
    rotation_deg: float = setting(0.0, lo=-20.0, hi=20.0, unit="deg")
    blur_px: float = setting(0.0, lo=0.0, hi=4.0, unit="px")
    vignetting: float = setting(0.0, lo=0.0, hi=0.9)
    native_px: int = setting(64, lo=64, hi=1024, unit="px")
    shot_noise: float = setting(0.0, lo=0.0, hi=MAX_NOISE_STD, unit="grey levels")
    read_noise: float = setting(0.0, lo=0.0, hi=MAX_NOISE_STD, unit="grey levels")
    jpeg_quality: int = setting(0, lo=0, hi=100)
    repeat_prob: float = setting(0.0, lo=0.0, hi=0.5)
    interpolation: str = setting("lanczos", choices=_INTERPOLATION)
    #: domain randomisation: 0 uses these values; r > 0 draws each episode's camera around them
    #: (:meth:`draw`, r scales every spread), for training data that any camera near it reads
    randomize: float = setting(0.0, lo=0.0, hi=2.0)

    @property
    def is_ideal(self) -> bool:
        """Whether the chain changes nothing (every stage off)."""
        return self.replace(name="ideal", interpolation="lanczos") == PROFILES["ideal"]

    def draw(self, rng: np.random.Generator) -> CameraModel:
        """One camera drawn around this one with spreads times ``randomize`` (itself when 0):
        exposure x U(1 -+ 0.15r), shift U(-+1r) px each way, rotation U(-+2r) deg, blur, shot and
        read noise and vignetting x U(0, 1 + r) (r = 1: from none to twice this model's), MJPEG
        quality U(50, 95) and in 1 of 5 episodes none (lossless); 1 episode in 5 gets the
        ``ideal`` camera, so that data drawn this way covers the pristine images too."""
        r = self.randomize
        if r == 0:
            return self
        if rng.random() < 0.2:
            return PROFILES["ideal"]
        u = rng.uniform
        sx, sy = self.shift_px
        return self.replace(
            name=f"{self.name}~",
            randomize=0.0,
            exposure=float(np.clip(self.exposure * u(1 - 0.15 * r, 1 + 0.15 * r), 0.1, 4.0)),
            shift_px=[float(sx + u(-r, r)), float(sy + u(-r, r))],
            rotation_deg=float(self.rotation_deg + u(-2 * r, 2 * r)),
            blur_px=float(min(self.blur_px * u(0, 1 + r), 4.0)),
            vignetting=float(min(self.vignetting * u(0, 1 + r), 0.9)),
            shot_noise=float(min(self.shot_noise * u(0, 1 + r), MAX_NOISE_STD)),
            read_noise=float(min(self.read_noise * u(0, 1 + r), MAX_NOISE_STD)),
            jpeg_quality=0 if rng.random() < 0.2 else int(rng.integers(50, 96)),
        )


#: the built-in cameras (docs/tactile.md): ``ideal`` changes nothing; ``real`` the authors' rig
#: (480 px MJPEG frames, LANCZOS to 64) with estimated optics and noise
PROFILES: dict[str, CameraModel] = {
    "ideal": CameraModel(name="ideal"),
    "real": CameraModel(
        name="real",
        led_drift=0.05,
        shift_px=(0.4, -0.3),
        rotation_deg=1.0,
        blur_px=0.5,
        vignetting=0.15,
        native_px=480,
        shot_noise=3.0,
        read_noise=1.5,
        jpeg_quality=75,
        repeat_prob=0.02,
    ),
}
#: ``randomized``: each episode's camera drawn around ``real`` (:meth:`CameraModel.draw`), the
#: training cameras of models meant to survive a real one
PROFILES["randomized"] = PROFILES["real"].replace(name="randomized", randomize=1.0)


def camera_from(spec: Any) -> CameraModel:
    """A :class:`CameraModel` from a profile name (optionally with ``,key=value`` overrides:
    ``"real,jpeg_quality=50"``), a dict of fields (``"profile"`` the base), a CameraModel, or
    None (``ideal``)."""
    return profile_spec(spec, CameraModel, PROFILES, "camera", "real,jpeg_quality=50")


def camera_setting() -> Any:
    """The field of a config that names its tactile camera: a :func:`camera_from` spec, ``ideal``
    by default, checked when the config is made."""
    return setting(
        "ideal",
        doc="the tactile camera: ideal (none), real (480 px MJPEG, noise, optics), randomized "
        "(each episode's drawn around real; docs/tactile.md) or CameraModel fields, e.g. "
        "real,jpeg_quality=50",
        check=camera_from,
    )


class TactileCamera:
    """One episode's camera: ``capture`` turns a rendered image into the delivered one.

    ``seed`` draws the episode's LED factor and every frame's noise and drops; an ``ideal``
    model returns the images it is given, untouched, and draws nothing.
    """

    def __init__(self, model: CameraModel, seed: int = 0):
        self._rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xCA3E]))
        #: this episode's camera (drawn from ``model`` when it randomizes)
        self.model = model = model.draw(self._rng)
        self.ideal = model.is_ideal
        self.led = float(self._rng.uniform(1 - model.led_drift, 1 + model.led_drift))
        self._last: np.ndarray | None = None
        self._warp: np.ndarray | None = None
        self._vignette: np.ndarray | None = None

    def reference(self, clean: np.ndarray) -> np.ndarray:
        """The untouched membrane as this camera captures it: the mean of
        :data:`REFERENCE_FRAMES` captures (as the real camera averages its reference frames)."""
        if self.ideal:
            return clean
        frames = [self._chain(clean) for _ in range(REFERENCE_FRAMES)]
        return np.rint(np.mean(frames, axis=0)).astype(np.uint8)

    def capture(self, img: np.ndarray) -> np.ndarray:
        """The delivered 64x64x3 uint8 image of the rendered ``img``."""
        if self.ideal:
            return img
        if self._last is not None and self._rng.random() < self.model.repeat_prob:
            return self._last  # this frame was dropped: the previous one arrives again
        self._last = self._chain(img)
        return self._last

    def expected(self, img: np.ndarray) -> np.ndarray:
        """The delivered image of the rendered ``img`` without the sensor noise and the dropped
        frames: everything of the camera a perfect predictor of its frames could know (what the
        privileged ``oracle_frames`` reads); draws nothing."""
        return img if self.ideal else self._chain(img, noise=False)

    def _chain(self, img: np.ndarray, noise: bool = True) -> np.ndarray:
        import cv2  # the first non-ideal frame loads OpenCV

        m = self.model
        s = img.shape[0]
        # the optics are linear and smooth: applied at the tactile image's size, then the frame
        # is resampled to the sensor's (the noise and the codec act on its pixels)
        x: Any = img.astype(np.float32) * np.float32(m.exposure * self.led)
        if m.shift_px != (0.0, 0.0) or m.rotation_deg:
            if self._warp is None:
                c = (s - 1) / 2.0
                w = cv2.getRotationMatrix2D((c, c), m.rotation_deg, 1.0)
                w[:, 2] += np.asarray(m.shift_px)
                self._warp = w
            x = cv2.warpAffine(
                x, self._warp, (s, s), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT
            )
        if m.blur_px:
            x = cv2.GaussianBlur(x, (0, 0), m.blur_px)
        if m.vignetting:
            if self._vignette is None:
                yy, xx = np.mgrid[0:s, 0:s].astype(np.float32)
                c = (s - 1) / 2.0
                r2 = ((xx - c) ** 2 + (yy - c) ** 2) / (2 * c * c)
                self._vignette = (1.0 - m.vignetting * r2)[..., None].astype(np.float32)
            x = x * self._vignette
        n = m.native_px
        if n != s:
            x = cv2.resize(x, (n, n), interpolation=cv2.INTER_CUBIC)
        if noise and (m.shot_noise or m.read_noise):  # shot noise ~ sqrt(signal), read flat
            sd = cv2.sqrt(cv2.max(x, 0.0) * np.float32(m.shot_noise**2 / 255.0) + m.read_noise**2)
            noise = np.empty_like(x)
            cv2.setRNGSeed(int(self._rng.integers(2**31)))  # OpenCV's fast normals, seeded
            cv2.randn(noise, 0.0, 1.0)  # type: ignore[call-overload]
            x = cv2.add(x, cv2.multiply(sd, noise))
        raw = np.clip(x, 0, 255).round().astype(np.uint8)
        if m.jpeg_quality:
            _, buf = cv2.imencode(".jpg", raw, [cv2.IMWRITE_JPEG_QUALITY, m.jpeg_quality])
            raw = cv2.imdecode(buf, cv2.IMREAD_COLOR)
        return preprocess(raw, size=s, interpolation=m.interpolation)
