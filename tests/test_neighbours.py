"""The neighbours' contact the simulator labels: a cluster's other plants pressing on the finger."""

import numpy as np

from strawpush.collect.record import episode_arrays
from strawpush.control.base import OpenLoop, run_push
from strawpush.control.pd import PDController, ReferenceTracker
from strawpush.control.perception import ContactEstimator
from strawpush.sim.physics import CONTACT_FORCE_MIN
from strawpush.task.push import PushTask, TaskOptions


def _push(scene: str):
    task = PushTask(TaskOptions(scene=scene, zone=3, trajectory="circular"))
    log = run_push(task.setup, OpenLoop(), keep_images=True)
    return log, episode_arrays(log, task.setup)


def test_a_cluster_push_labels_the_neighbours_apart_from_the_main_stem():
    log, a = _push("cluster")
    f, x = a["neighbour_force"], a["neighbour_location_mm"]
    touched = f > CONTACT_FORCE_MIN
    # the circular push turns the finger into the neighbours (measured: 64 of 136 frames, up
    # to 0.35 N, 14-21 mm from the lens while the main stem is at 37-48 mm)
    assert touched.sum() >= 10
    assert np.isfinite(x[touched]).all() and np.isnan(x[~touched]).all()
    # the labels are the physics' own, frame by frame
    assert np.allclose(f, [c.other_force for c in log.truth], rtol=1e-6)
    # a neighbour presses elsewhere along the finger than the main stem does
    both = touched & a["in_contact"]
    assert both.any()
    assert np.abs(x[both] - a["stem_location_mm"][both]).max() > 10.0
    # ... and the main stem's label is its own contact, not the mixture
    assert np.nanmax(a["stem_location_mm"]) < 62.0 + 3.0


def test_a_single_stem_has_no_neighbour():
    _, a = _push("single")
    assert (a["neighbour_force"] == 0).all()
    assert np.isnan(a["neighbour_location_mm"]).all()
    assert a["in_contact"].any()


def _readings(log, separate: bool) -> tuple[np.ndarray, np.ndarray]:
    """The controllers' readings of a push's frames, and where a second contact was read apart."""
    est = ContactEstimator(None)
    est.set_reference(log.reference_image)
    tracker = ReferenceTracker(est, settle=2, ref_frames=4, separate=separate)
    out, second = [], []
    for k, image in enumerate(log.tactile):
        out.append(tracker.update(k, image))
        second.append(tracker.second)
    return np.array(out), np.array(second)


def test_a_second_contact_is_read_apart_from_the_main_stem():
    # PD turns the finger into a neighbour that presses 0.4-0.7 N toward the tip (zone 2)
    task = PushTask(TaskOptions(scene="cluster", zone=2, trajectory="circular"))
    log = run_push(task.setup, PDController(), keep_images=True)
    a = episode_arrays(log, task.setup)
    plain, _ = _readings(log, separate=False)
    apart, second = _readings(log, separate=True)
    hard = np.isfinite(a["stem_location_mm"]) & (a["neighbour_force"] > 0.3)
    assert hard.sum() >= 10
    truth = a["stem_location_mm"][hard]
    # measured: the whole image reads 13 mm off (the neighbour), the separated one 0.6 mm
    assert np.abs(plain[hard] - truth).mean() > 5.0
    assert np.abs(apart[hard] - truth).mean() < 1.5
    assert second[hard].mean() > 0.9
    # with the main stem alone nothing is flagged and the readings are the CLM's own
    alone = np.isfinite(plain) & (a["neighbour_force"] <= CONTACT_FORCE_MIN)
    assert not second[alone].any()
    assert np.array_equal(plain[alone], apart[alone])
