"""Upper bounds on the sizes a model config asks for, checked before a network is built.

A config comes from the trainer's overrides or from a checkpoint file; either may ask for a
network that would not fit in memory (``hidden=[1e6, 1e6]``: 16 GB of weights). Every size -
channels, hidden units, context, horizon, kernel, image size - has a stated upper bound here,
and the parameter count of the whole network is bounded by :data:`MAX_PARAMETERS`, so a bad
config is a one-line :class:`~strawpush.core.errors.ConfigError` before anything is allocated.
"""

from __future__ import annotations

import numbers
from typing import Any

from strawpush.core.errors import ConfigError

__all__ = [
    "MAX_CHANNELS",
    "MAX_HIDDEN",
    "MAX_IMAGE_SIDE",
    "MAX_KERNEL",
    "MAX_LAYERS",
    "MAX_PARAMETERS",
    "MAX_STEPS",
    "POSE_DIM",
    "ACTION_DIM",
    "check_clm_sizes",
    "check_parameters",
    "check_tfm_sizes",
    "size",
    "sizes",
]

#: the most channels of a convolution (CLM ``channels``, TFM ``enc_channels``, ``hidden``, ...)
MAX_CHANNELS = 256
#: the most units of a dense layer (CLM ``hidden``)
MAX_HIDDEN = 4096
#: the most layers of a list of sizes (CLM ``channels`` and ``hidden``, TFM ``hidden``)
MAX_LAYERS = 4
#: the longest image side [pixels] (CLM ``image_shape``)
MAX_IMAGE_SIDE = 512
#: the most frames of a TFM ``context`` or ``horizon``
MAX_STEPS = 64
#: the largest (odd) convolution kernel of a TFM
MAX_KERNEL = 7
#: the most parameters of one network (200 MB of float32 weights)
MAX_PARAMETERS = 50_000_000
#: the TFM's pose (position and rotation vector) and action (past, planned and their change)
POSE_DIM = 6
ACTION_DIM = 3 * POSE_DIM


def size(model: str, name: str, v: Any, hi: int, lo: int = 1) -> int:
    """``v`` as an int in ``[lo, hi]`` (a float with an integer value, as JSON may give it, is
    taken), else a ConfigError naming the model's config key ``name`` and the range."""
    ok = isinstance(v, numbers.Real) and not isinstance(v, bool) and float(v).is_integer()
    if not ok or not lo <= int(v) <= hi:
        raise ConfigError(f"{model}: {name} must be an integer in [{lo}, {hi}], got {v!r}")
    return int(v)


def sizes(
    model: str, name: str, v: Any, hi: int, count: tuple[int, int] = (1, MAX_LAYERS)
) -> list[int]:
    """``v`` as a list of ``count[0]..count[1]`` ints in ``[1, hi]``, else a ConfigError."""
    n_lo, n_hi = count
    want = f"{n_lo}" if n_lo == n_hi else f"{n_lo} to {n_hi}"
    if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or not n_lo <= len(v) <= n_hi:
        raise ConfigError(
            f"{model}: {name} must be a list of {want} integers in [1, {hi}], got {v!r}"
        )
    return [size(model, f"{name}[{i}]", x, hi) for i, x in enumerate(v)]


def check_parameters(model: str, n: int) -> None:
    """ConfigError when a config's network would have more than :data:`MAX_PARAMETERS`."""
    if n > MAX_PARAMETERS:
        raise ConfigError(
            f"{model}: the config describes a network of {n:,} parameters; at most "
            f"{MAX_PARAMETERS:,} are allowed (smaller channels or hidden sizes)"
        )


def check_clm_sizes(
    channels: Any, hidden: Any, image_shape: Any
) -> tuple[list[int], list[int], tuple[int, int, int]]:
    """The CLM's sizes as ints, each in its bounds , the image
    halvable once per conv layer and the whole network at most ``MAX_PARAMETERS``; else a
    ConfigError. Called before any layer is built."""
    ch = sizes("clm", "channels", channels, MAX_CHANNELS)
    hid = sizes("clm", "hidden", hidden, MAX_HIDDEN, count=(0, MAX_LAYERS))
    h, w, c = sizes("clm", "image_shape", image_shape, MAX_IMAGE_SIDE, count=(3, 3))
    if c > 4:
        raise ConfigError(f"clm: image_shape has {c} colour channels; at most 4")
    if h % (2 ** len(ch)) or w % (2 ** len(ch)):
        raise ConfigError(f"image {h}x{w} cannot be halved {len(ch)} times")
    n_params, cin = 0, c
    for cout in ch:
        n_params += cin * cout * 9 + cout
        cin = cout
    n = cin * (h // 2 ** len(ch)) * (w // 2 ** len(ch))
    for k in [*hid, 1]:
        n_params += n * k + k
        n = k
    check_parameters("clm", n_params)
    return ch, hid, (h, w, c)


def check_tfm_sizes(
    context: Any,
    horizon: Any,
    enc_channels: Any,
    hidden: Any,
    dec_channels: Any,
    kernel: Any,
) -> tuple[int, int, list[int], list[int], list[int], int]:
    """The TFM's sizes as ints, each in its bounds (:mod:`strawpush.models.sizes`, kernel odd
    and at most :data:`MAX_KERNEL`) and the whole network at most ``MAX_PARAMETERS``; else a
    ConfigError. Called before any layer is built."""
    c, h = size("TFM", "context", context, MAX_STEPS), size("TFM", "horizon", horizon, MAX_STEPS)
    enc = sizes("TFM", "enc_channels", enc_channels, MAX_CHANNELS, count=(2, 2))
    hid = sizes("TFM", "hidden", hidden, MAX_CHANNELS)
    dec = sizes("TFM", "dec_channels", dec_channels, MAX_CHANNELS, count=(2, 2))
    k = size("TFM", "kernel", kernel, MAX_KERNEL)
    if k % 2 == 0:
        raise ConfigError(f"TFM: kernel must be odd, got {k}")
    kk = k * k
    n = 6 * enc[0] * kk + enc[0] + enc[0] * enc[1] * kk + enc[1]
    cin = enc[1]
    for j, u in enumerate(hid):
        n += (cin + u) * 4 * u * kk + 4 * u + (ACTION_DIM * 4 * u if j == 0 else 0)
        cin = u
    n += hid[-1] * enc[1] + enc[1] + hid[-1] * dec[0] * kk + dec[0] + dec[0] * dec[1] * kk
    n += dec[1] + (dec[1] + 24) * 12 * kk + 12 + h + hid[-1] + ACTION_DIM + 1
    check_parameters("TFM", n)
    return c, h, enc, hid, dec, k
