"""The alpha-beta filter on the contact location: noise down, no lag on a steady slide."""

import math

import numpy as np
import pytest

from strawpush.control.pd import AlphaBeta
from strawpush.core.errors import ConfigError


def _run(f: AlphaBeta, z: np.ndarray) -> np.ndarray:
    return np.array([f.update(float(v)) for v in z])


def test_tracks_a_constant_slide_without_lag_and_cuts_frame_noise():
    rng = np.random.default_rng(0)
    k = np.arange(400)
    truth = 30.0 + 0.05 * k  # a slide of 0.05 mm per frame
    noisy = truth + rng.normal(0.0, 0.08, k.size)
    out = _run(AlphaBeta(0.3, 0.05), noisy)
    err = out[100:] - truth[100:]
    assert abs(err.mean()) < 0.01  # no steady lag on a constant rate
    raw_jitter = np.diff(noisy[100:] - truth[100:]).std()
    assert np.diff(err).std() < 0.4 * raw_jitter  # frame-to-frame noise cut by more than half


def test_pass_through_restart_and_bad_gains():
    z = np.array([1.0, 2.0, 4.0, 8.0])
    np.testing.assert_allclose(_run(AlphaBeta(1.0, 0.0), z), z)
    f = AlphaBeta(0.5, 0.1)
    f.update(10.0)
    f.update(12.0)
    assert math.isnan(f.update(math.nan))  # contact lost: restarts
    assert f.update(20.0) == 20.0 and f.v == 0.0
    for a, b in ((0.0, 0.1), (1.5, 0.0), (0.5, 3.0), (0.5, -0.1)):
        with pytest.raises(ConfigError, match="alpha-beta"):
            AlphaBeta(a, b)


class _Touching:
    """An estimator stand-in: every frame is in contact (the readings are given)."""

    def in_contact(self, image):
        return True


def test_pd_reads_through_the_filter_only_when_asked():
    from strawpush.control.pd import PDConfig, ReferenceTracker

    rng = np.random.default_rng(1)
    truth = 40.0 + 0.03 * np.arange(120)
    z = truth + rng.normal(0.0, 0.1, truth.size)
    plain = ReferenceTracker(_Touching(), settle=2, ref_frames=4)
    smooth = ReferenceTracker(_Touching(), settle=2, ref_frames=4)
    smooth.smoother = AlphaBeta(0.3, 0.05)
    a = np.array([plain.update(k, None, location_mm=v) for k, v in enumerate(z)])
    b = np.array([smooth.update(k, None, location_mm=v) for k, v in enumerate(z)])
    assert np.array_equal(a, z)  # no smoother: the readings themselves
    assert np.diff(b[20:] - truth[20:]).std() < 0.5 * np.diff(a[20:] - truth[20:]).std()
    assert plain.ready and smooth.ready
    smooth.reset()
    assert math.isnan(smooth.smoother.x)  # a new push starts the filter afresh
    assert PDConfig().smooth_alpha == 1.0 and PDConfig().smooth_beta == 0.0  # off by default
