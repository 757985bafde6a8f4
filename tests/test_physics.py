"""Physical validity of the testbed: the phenomenon d-FPC exists to fight must be there.

A push along base y bends the stem; the cone's slope and the stem's restoring force make the
contact slide along the cone axis (toward the tip); a wrist yaw about the contact line moves it
back. All figures here come from the simulation; thresholds are physical requirements.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from strawpush.core.errors import ConfigError
from strawpush.core.spatial import residual_twist
from strawpush.scene.finger import FingerGeometry, zone_of
from strawpush.sim.tactile import TactileStyle
from strawpush.task.push import PushTask, TaskOptions

GEOM = FingerGeometry()
L_MM = 1000 * GEOM.length


def _residual(task: PushTask, rate: float) -> np.ndarray:
    """The twist of a residual rotation ``rate`` about the task's contact line, now."""
    return residual_twist(rate, task.physics.ee_pose(), task.pivot_finger, task.setup.facing)


def _push(options: TaskOptions, rate=0.0, hold_rate=None, hold_frames=0, keep_images=False):
    """Run a push with a constant residual yaw rate; optionally hold still while yawing after."""
    task = PushTask(options)
    loc, force, images, other = [], [], [], []
    images.append(task.observe().image)
    while task.k < task.trajectory.n_steps:
        r = task.step(rate)
        loc.append(r.contact.location_mm)
        force.append(r.contact.force)
        other.append(r.contact.other_force)
        if keep_images:
            images.append(r.image)
    after = []
    for _ in range(hold_frames):
        tw = _residual(task, hold_rate)
        task.robot.send_action(tw)
        after.append(task.physics.contact_state().location_mm)
    return {
        "task": task,
        "loc": np.asarray(loc),
        "force": np.asarray(force),
        "other": np.asarray(other),
        "images": images,
        "after": np.asarray(after),
    }


@functools.cache
def open_loop(zone: int, distance: float = 0.06, scene: str = "single", trajectory="linear"):
    return _push(
        TaskOptions(zone=zone, distance=distance, scene=scene, trajectory=trajectory),
        keep_images=True,
    )


def _disp(loc: np.ndarray) -> float:
    a = loc[np.isfinite(loc)]
    return float(a.max() - a.min())


@pytest.mark.parametrize("zone", [1, 2, 3])
def test_open_loop_push_slides_stem_toward_tip_by_20_percent(zone):
    r = open_loop(zone)
    loc = r["loc"]
    assert np.isfinite(loc).mean() > 0.8, "the stem must stay in contact for most of the push"
    first = loc[np.isfinite(loc)][0]
    # the first contact is where the zone says it is
    assert abs(first - 1000 * GEOM.zone_location(zone)) < 1.0
    assert _disp(loc) >= 0.2 * L_MM, (
        f"zone {zone}: displacement {_disp(loc):.1f} mm < 20% of {L_MM} mm"
    )
    # it slides toward the tip (larger distance from the lens): the cone narrows that way
    assert loc[np.isfinite(loc)][-1] > first + 0.15 * L_MM


def test_displacement_grows_with_push_distance():
    d = [_disp(open_loop(3, dist)["loc"]) for dist in (0.02, 0.04, 0.06)]
    assert d[0] < d[1] < d[2], d
    assert d[2] > 2 * d[0]


def test_contact_force_grows_with_push():
    f = [open_loop(3, dist)["force"].max() for dist in (0.02, 0.04, 0.06)]
    assert f[0] < f[1] < f[2]
    assert 0.05 < f[2] < 5.0  # a wire stem, not a wall


def test_wrist_yaw_about_contact_line_moves_contact_back():
    # the pin lattice's figures (the shell's, later and slower: tests/test_membrane.py)
    pins = TaskOptions(zone=3, finger={"membrane": "pins"})
    base = _push(pins)["loc"]
    end = base[np.isfinite(base)][-1]
    back = _push(pins, hold_rate=+0.5, hold_frames=75)["after"]
    fwd = _push(pins, hold_rate=-0.5, hold_frames=75)["after"]
    assert np.isfinite(back[-1]), "yawing back must keep the stem in contact"
    assert back[-1] < end - 4.0, f"yaw +0.5 rad/s: {end:.1f} -> {back[-1]:.1f} mm"
    # the opposite yaw steepens the cone's angle to the stem: no way back
    assert not (fwd[-1] < end - 1.0)


def test_corotating_the_wrist_during_the_push_keeps_the_stem_in_place():
    base = _disp(open_loop(3)["loc"])
    r = _push(TaskOptions(zone=3), rate=0.3)
    assert np.isfinite(r["loc"]).mean() > 0.8
    assert _disp(r["loc"]) < 0.5 * base


def test_no_contact_image_equals_reference():
    # a push that never reaches the stem (15 cm away): every frame is the reference image
    r = _push(TaskOptions(zone=3, berry_positions=[(0.0, 0.15, 0.0)]), keep_images=True)
    ref = r["task"].sensor.reference()
    assert not np.isfinite(r["loc"]).any()
    for img in r["images"]:
        assert np.array_equal(img, ref)
    # and before the first contact of a real push, too
    ol = open_loop(3)
    first = int(np.argmax(np.isfinite(ol["loc"])))
    assert first > 0
    for img in ol["images"][:first]:
        assert np.array_equal(img, ol["task"].sensor.reference())


@pytest.mark.parametrize("zone", [1, 2, 3])
def test_contact_changes_the_image_visibly(zone):
    r = open_loop(zone)
    ref = r["task"].sensor.reference().astype(int)
    k = int(np.argmax(r["force"] > 0.3))  # first frame pressing with 0.3 N
    diff = np.abs(r["images"][k + 1].astype(int) - ref).max(axis=2)
    # markers move by a visible amount in every zone (the tip is imaged smallest)
    assert diff.max() >= 80, f"zone {zone}: max change {diff.max()} grey levels"
    assert (diff > 30).sum() >= 20


def _diff_centroid(img: np.ndarray, ref: np.ndarray) -> np.ndarray:
    d = np.abs(img.astype(float) - ref.astype(float)).sum(axis=2)
    vv, uu = np.mgrid[0 : d.shape[0], 0 : d.shape[1]]
    return np.array([(d * vv).sum(), (d * uu).sum()]) / d.sum()


def test_contacts_at_different_places_along_the_axis_change_the_image_differently():
    # the same push in zones 2 (base side), 3 (middle), 1 (tip side), imaged at equal force
    cents, imgs = [], []
    for zone in (2, 3, 1):
        r = open_loop(zone)
        k = int(np.argmax(r["force"] > 0.1))  # first frame with 0.1 N
        img = r["images"][k + 1]
        imgs.append(img.astype(int))
        cents.append(_diff_centroid(img, r["task"].sensor.reference()))
    # the tip is imaged near the bottom centre, the base near the top: the centroid of the
    # change moves down the image as the contact moves toward the tip
    v = [c[0] for c in cents]
    assert v[0] < v[1] < v[2], v
    for a in range(3):
        for b in range(a + 1, 3):
            assert np.abs(imgs[a] - imgs[b]).max() >= 60


def test_cluster_neighbours_touch_the_finger():
    r = open_loop(3, scene="cluster")
    assert r["other"].max() > 0.01, "leaves, stems or berries of neighbours must touch the finger"
    assert _disp(r["loc"]) >= 0.2 * L_MM


@pytest.mark.parametrize("scene", ["single", "cluster"])
def test_longest_push_is_stable(scene):
    # the longest reference of the benchmark: the 3-DOF circular push in a cluster (and single)
    r = open_loop(3, scene=scene, trajectory="circular")
    ph = r["task"].physics
    assert np.all(np.isfinite(ph.data.qpos)) and np.all(np.isfinite(ph.data.qvel))
    assert np.abs(ph.data.qvel).max() < 50.0
    travel = ph.pin_travel()
    assert travel.max() < 0.006 + 1e-4  # pins inside their travel
    assert np.isfinite(r["loc"]).mean() > 0.8
    # the wrist turned by the planned 45 degrees about base x
    assert abs(ph.ee_pose()[3] - np.pi / 4) < 0.03


def test_runs_are_deterministic():
    a = _push(TaskOptions(zone=1, scene="cluster", jitter=0.004, seed=7), keep_images=True)
    b = _push(TaskOptions(zone=1, scene="cluster", jitter=0.004, seed=7), keep_images=True)
    np.testing.assert_array_equal(a["loc"], b["loc"])
    for x, y in zip(a["images"], b["images"], strict=True):
        assert np.array_equal(x, y)
    c = _push(TaskOptions(zone=1, scene="cluster", jitter=0.004, seed=8))
    assert not np.array_equal(np.nan_to_num(a["other"]), np.nan_to_num(c["other"]))


def test_nan_residual_is_rejected():
    task = PushTask(TaskOptions())
    with pytest.raises(ConfigError, match="finite"):
        task.step(float("nan"))


def test_pushes_along_minus_y_with_the_mirrored_mount_behave_the_same():
    plus = open_loop(3)
    r = _push(TaskOptions(zone=3, direction=-1), keep_images=True)
    task = r["task"]
    # the finger went to -y and the stem slid toward the tip just as much
    assert task.physics.ee_pose()[1] < -0.055
    assert abs(_disp(r["loc"]) - _disp(plus["loc"])) < 1.0
    # the same sensor: the untouched image is the same, and the pressed images are alike
    np.testing.assert_array_equal(task.sensor.reference(), plus["task"].sensor.reference())
    # and a positive residual still pushes the stem back (it turns the tip toward the stem)
    back = _push(TaskOptions(zone=3, direction=-1), rate=0.3)
    assert _disp(back["loc"]) < 0.5 * _disp(r["loc"])


def test_zone_is_defined_for_every_contact_and_only_for_contacts():
    g = GEOM
    assert zone_of(g, g.x_tip + 0.001) == 1  # on the rounded tip
    assert zone_of(g, g.x_base - 0.001) == 2  # at the base ring
    assert zone_of(g, g.zone_location(3)) == 3
    assert zone_of(g, float("nan")) == 0
    r = open_loop(1)  # slides up to the tip
    assert np.nanmax(r["loc"]) > 60.0


@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"size": 8}, "tactile.size must be in [16, 512] px"),
        ({"principal_v": 0.2}, "tactile.principal_v must be in [0.5, 1]"),
        ({"noise_std": -1.0}, "tactile.noise_std must be in [0, 50] grey levels"),
        ({"fov_half_angle": 0.0}, "tactile.fov_half_angle must be in (0, 3.14159] rad"),
        ({"marker_color": (0.0, 0.0, 300.0)}, "tactile.marker_color[2] must be in [0, 255]"),
    ],
)
def test_bad_tactile_style_names_the_field_and_the_range(kwargs, text):
    with pytest.raises(ConfigError) as ei:
        TactileStyle(**kwargs)
    assert text in str(ei.value)
