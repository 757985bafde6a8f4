"""The neighbours' contact the simulator labels: a cluster's other plants pressing on the finger."""

import numpy as np

from strawpush.collect.record import episode_arrays
from strawpush.control.base import OpenLoop, run_push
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
