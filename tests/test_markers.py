"""The marker tracker: the dots found in a tactile image and followed (strawpush.sim.markers)."""

from __future__ import annotations

import numpy as np
import pytest

from strawpush.core.errors import ConfigError
from strawpush.sim.camera import PROFILES, TactileCamera
from strawpush.sim.markers import MarkerTracker
from strawpush.sim.tactile import TactileRenderer


@pytest.fixture(scope="module")
def renderer():
    return TactileRenderer()


def _press(r):
    pins = r.geometry.pins()[0]
    d = np.linalg.norm(pins - pins[len(pins) // 2], axis=1)
    return 0.0015 * np.exp(-((d / 0.004) ** 2)), pins[len(pins) // 2]


def test_the_reference_reads_no_displacement_and_a_shifted_image_its_shift(renderer):
    ref = renderer.reference
    t = MarkerTracker(ref)
    assert t.n_markers > 60  # of 144 dots; those closer than a window are one marker
    assert np.all(t.displacements(ref) == 0)
    moved = t.displacements(np.roll(ref, 1, axis=1))  # the whole image 1 px to the right
    assert np.median(moved[:, 0]) == pytest.approx(1.0, abs=0.05)
    assert np.median(np.abs(moved[:, 1])) < 0.05


def test_a_press_moves_the_markers_near_it_and_not_those_far_away(renderer):
    travel, at = _press(renderer)
    t = MarkerTracker(renderer.reference)
    d = np.linalg.norm(t.displacements(renderer.render(travel)), axis=1)
    where = renderer.lens.project(at[None])[0] - 0.5  # the press in pixel indices
    dist = np.linalg.norm(t.rest - where, axis=1)
    assert d[dist < 8].max() > 1.0
    assert np.median(d[dist > 20]) == 0 and d[dist > 20].max() < 0.1 * d[dist < 8].max()


def test_a_real_cameras_untouched_frames_read_almost_still(renderer):
    cam = TactileCamera(PROFILES["real"], seed=3)
    t = MarkerTracker(cam.reference(renderer.reference))
    still = np.stack([t.displacements(cam.capture(renderer.reference)) for _ in range(5)])
    assert np.sqrt(np.mean(still**2)) < 0.1  # px: noise and JPEG, no contact
    travel, _ = _press(renderer)
    assert np.abs(t.displacements(cam.capture(renderer.render(travel)))).max() > 1.0


def test_bad_images_are_refused(renderer):
    with pytest.raises(ConfigError, match="no dots found"):
        MarkerTracker(np.zeros((64, 64, 3), np.uint8))
    t = MarkerTracker(renderer.reference)
    with pytest.raises(ConfigError, match="must be uint8"):
        t.displacements(renderer.reference.astype(np.float32))
    with pytest.raises(ConfigError, match="the reference was"):
        t.displacements(np.zeros((32, 32, 3), np.uint8))
