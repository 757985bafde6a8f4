"""The ``"shear"`` membrane: a smooth shell on a compliant mount whose slide friction sets.

The pin lattice (the old finger's, ``MembraneConfig(model="pins")``) lets the stem slide by where
its pads end; the shell (the default ``MembraneConfig()``) must not: pushes
started more than one pin pitch apart slide alike, the largest per-frame move goes with the
start, friction shears the marker field before the stem slips, and what holds for the pins (the
slide, the wrist's way back, the time step) holds for it. The full figures:
``experiments/membrane_slide.py``.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, replace

import numpy as np
import pytest

from strawpush.core import constants as C
from strawpush.core.errors import ConfigError, PhysicsError
from strawpush.core.spatial import residual_twist
from strawpush.robots.sim import SimRobot, SimTactileSensor
from strawpush.scene import FingerGeometry, MembraneConfig, SceneConfig, build_model, drag_rig
from strawpush.sim.physics import Physics
from strawpush.task.push import PushTask, TaskOptions

GEOM = FingerGeometry()
SHEAR = MembraneConfig()  # the default membrane, the sheared shell
L_MM = 1000 * GEOM.length
PITCH_MM = 1000 * GEOM.row_spacing


@dataclass(frozen=True)
class _Options(TaskOptions):
    """TaskOptions with a whole membrane config (the task's own options carry its stiffness)."""

    membrane: MembraneConfig = SHEAR

    def scene_config(self) -> SceneConfig:
        return replace(super().scene_config(), membrane=self.membrane)


def _residual(task: PushTask, rate: float) -> np.ndarray:
    """The twist of a residual rotation ``rate`` about the task's contact line, now."""
    return residual_twist(rate, task.physics.ee_pose(), task.pivot_finger, task.setup.facing)


def _task(timestep: float | None = None, **kw) -> PushTask:
    task = PushTask(_Options(**kw))
    if timestep is not None:  # the same scene on another step (a copy: models are cached)
        model = build_model(task.scene_config)
        model.opt.timestep = timestep
        task.physics = Physics(model)
        task.robot = SimRobot(task.physics)
        task.sensor = SimTactileSensor(task.physics)
        task.robot.connect()
        task.sensor.connect()  # step() makes its loop from the setup on first use
        task.setup = dataclasses.replace(
            task.setup, robot=task.robot, sensor=task.sensor, truth=task.physics.contact_state
        )
    return task


def _run(task: PushTask, hold_rate: float | None = None, hold_frames: int = 0):
    loc = []
    while task.k < task.trajectory.n_steps:
        loc.append(task.step(0.0).contact.location_mm)
    after = []
    for _ in range(hold_frames):
        task.robot.send_action(_residual(task, hold_rate))
        after.append(task.physics.contact_state().location_mm)
    return np.asarray(loc), np.asarray(after)


@functools.cache
def _push(zone=3, offset=0.0, friction=SHEAR.friction, scene_kind="single"):
    mem = replace(SHEAR, friction=friction)
    return _run(_task(zone=zone, contact_offset=offset, membrane=mem, scene=scene_kind))[0]


def _slide(loc: np.ndarray) -> float:
    a = loc[np.isfinite(loc)]
    return float(a.max() - a.min())


def _largest_jump_at(loc: np.ndarray) -> float:
    return float(loc[int(np.nanargmax(np.abs(np.diff(loc))))])


# --- 1. the slide does not depend on where the pins are ---------------------------------------
def test_slide_does_not_depend_on_the_start_offset():
    offsets_mm = (0.0, 3.0, 6.0)  # more than one pin pitch (5 mm)
    assert offsets_mm[-1] - offsets_mm[0] > PITCH_MM
    locs = [_push(offset=1e-3 * o) for o in offsets_mm]
    s = np.array([_slide(x) for x in locs])
    assert (s.max() - s.min()) / s.mean() < 0.10, s
    jumps = [_largest_jump_at(x) for x in locs]
    slope = np.polyfit(offsets_mm, jumps, 1)[0]
    assert 0.5 <= slope <= 1.5, (jumps, slope)


# --- 2. friction shears the membrane ------------------------------------------------------------
class _DragRig:
    """The fixed finger and a rod (:mod:`strawpush.scene.drag_rig`) pressed 1.5 mm into the
    ridge in zone 3 and dragged along the generatrix; the rod is plant 0 for contact_state."""

    def __init__(self, mem: MembraneConfig, rod_radius: float = 0.0015):
        spec, self.ridge = drag_rig.drag_rig_spec(mem, rod_radius)
        self.physics = Physics(spec.compile())
        self.target = self.physics.model.body(drag_rig.DRAG_TARGET).mocapid[0]
        self.radius = rod_radius
        self.pins = GEOM.pins()

    def go(self, depth: float, along: float, frames: int = 1) -> tuple[float, float]:
        """Rod ``depth`` into the surface, ``along`` the generatrix; (shear [m], friction [N])
        after ``frames`` 60 Hz frames: the indentation-weighted marker shear along the
        generatrix, and the friction force on the membrane along it."""
        self.physics.data.mocap_pos[self.target] = drag_rig.rod_target(
            self.ridge, self.radius, depth, along
        )
        self.physics.step(frames * C.PHYSICS_SUBSTEPS)
        shear = drag_rig.patch_shear(self.physics.pin_displacement(), self.pins)
        _, _, friction = self.physics.shell.contacts(self.physics.data)
        return shear, float(friction.sum(axis=0) @ self.ridge.axial) if len(friction) else 0.0

    def press_drag(self, drag: float, frames: int = 60, depth: float = 0.0015):
        """Press in, then drag to ``drag`` [m] (rows: friction [N], shear [m] per frame)."""
        for i in range(30):
            self.go(-0.001 + (depth + 0.001) * (i + 1) / 30, 0.0)
        self.go(depth, 0.0, frames=20)
        return np.array([self.go(depth, drag * (i + 1) / frames)[::-1] for i in range(frames)])


@functools.cache
def _rig(friction: float = SHEAR.friction) -> _DragRig:
    return _DragRig(replace(SHEAR, friction=friction))


def test_friction_shears_the_markers_until_the_rod_slips():
    rig = _rig()
    rig.physics.reset()
    rows = rig.press_drag(0.004)
    friction, shear = rows[:, 0], rows[:, 1]
    # the markers move along the surface with the friction force, toward the drag, and stop
    # growing at gross slip (the friction saturates)
    assert friction[-1] > 0.02 and shear[-1] > 1e-4, rows[-1]
    stick = friction < 0.8 * friction.max()
    assert stick.sum() >= 3
    assert np.all(np.diff(shear[stick]) > -1e-6), "shear grows with the drag force"
    assert np.corrcoef(friction[stick], shear[stick])[0, 1] > 0.95
    slip = shear[-20:]
    assert slip.max() - slip.min() < 0.2 * shear[-1], "gross slip: the shear saturates"
    # and comes back when the load is released
    for i in range(40):
        sh, _ = rig.go(0.0015 - 0.0035 * (i + 1) / 40, 0.004)
    assert not rig.physics.contact_state().in_contact
    assert abs(sh) < 0.02 * shear[-1]


def test_shear_reverses_with_the_drag_direction():
    rig = _rig()
    rig.physics.reset()
    fwd = rig.press_drag(0.003)[-1]
    rig.physics.reset()
    back = rig.press_drag(-0.003)[-1]
    assert fwd[1] > 1e-4 and back[1] < -1e-4, (fwd, back)
    assert abs(fwd[1] + back[1]) < 0.2 * fwd[1]


def test_a_frictionless_membrane_does_not_shear():
    rig = _rig(0.0)
    rig.physics.reset()
    rows = rig.press_drag(0.004)
    assert np.abs(rows[:, 1]).max() < 1e-6
    assert rig.physics.contact_state().in_contact


def test_pin_displacement_is_the_marker_field_in_the_finger_frame():
    pins = GEOM.pins()
    task = _task(membrane=MembraneConfig(model="pins"))  # the pin lattice: normal travel only
    for _ in range(60):
        task.step(0.0)
    d, q = task.physics.pin_displacement(), task.physics.pin_travel()
    assert d.shape == (len(pins.position), 3) and q.max() > 5e-4
    np.testing.assert_allclose(d, -q[:, None] * pins.normal)
    task = _task()  # the shell: normal travel plus shear; pin_travel is its normal part
    for _ in range(60):
        task.step(0.0)
    d, q = task.physics.pin_displacement(), task.physics.pin_travel()
    np.testing.assert_allclose(q, -np.einsum("ij,ij->i", d, pins.normal))
    assert q.max() > 5e-4 and task.physics.membrane_model == "shear"
    assert np.abs(np.einsum("ij,ij->i", d, pins.axial)).max() > 1e-5  # the push shears it


# --- 4. bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"model": "flex"}, "membrane.model must be one of pins, shear"),
        ({"shear_stiffness": 0.0}, "membrane.shear_stiffness must be in (0, 1000] N/m"),
        ({"shear_stiffness": -5.0}, "membrane.shear_stiffness must be in (0, 1000] N/m"),
        ({"spread": 0.0}, "membrane.spread must be in [0.001, 0.02] m"),
    ],
)
def test_bad_membrane_settings_name_the_field_and_the_range(kwargs, text):
    with pytest.raises(ConfigError) as ei:
        MembraneConfig(**kwargs)
    assert text in str(ei.value)


def test_an_unstable_membrane_raises_physics_error_not_nan():
    # the stiffest normal spring of the range, undamped, outruns the 1/180 s step
    mem = replace(SHEAR, stiffness=400.0, damping=0.0)
    with pytest.raises(PhysicsError, match=r"unstable|diverged"):
        _run(_task(membrane=mem))


# --- 6. what holds for the pins holds for the shell ---------------------------------------------
@pytest.mark.parametrize("zone", [1, 2, 3])
def test_open_loop_slide_is_20_to_40_percent_toward_the_tip(zone):
    loc = _push(zone)
    assert np.isfinite(loc).mean() > 0.8
    first = loc[np.isfinite(loc)][0]
    assert abs(first - 1000 * GEOM.zone_location(zone)) < 1.0
    assert 0.2 * L_MM <= _slide(loc) <= 0.4 * L_MM, _slide(loc)
    assert loc[np.isfinite(loc)][-1] > first + 0.15 * L_MM


def test_the_slide_is_set_by_friction():
    s = [_slide(_push(3, friction=f)) for f in (0.2, 0.3, 0.5)]
    assert s[0] > s[1] > s[2], s


def test_cluster_slide_and_wrist_yaw_moves_the_contact_back():
    assert 0.2 * L_MM <= _slide(_push(3, scene_kind="cluster")) <= 0.4 * L_MM
    end = _push(3)[np.isfinite(_push(3))][-1]
    # The stem slides back once the yaw psi passes alpha + arctan(mu) (the far edge of the
    # friction cone): 22.8 + 16.7 = 39.5 deg on the shell (mu 0.3) against 29.6 deg on the pins
    # (mu 0.12), so at 0.5 rad/s the shell starts later: 4 mm back after 77 frames (pins: 66),
    # 9.5 mm after 90 (pins 18.7), 20.2 mm after 120 (pins 25.3); docs/scene.md
    back = _run(_task(zone=3), hold_rate=+0.5, hold_frames=120)[1]
    assert np.isfinite(back).all(), "yawing back keeps the stem in contact"
    assert back[89] < end - 4.0, (end, back[89])  # 1.5 s, 43 deg: more than twice the 4 mm
    assert back[-1] < end - 15.0, (end, back[-1])
    fwd = _run(_task(zone=3), hold_rate=-0.5, hold_frames=90)[1]
    assert not (np.nanmin(fwd) < end - 1.0)  # the opposite yaw: no way back


def test_timestep_convergence():
    s = [_slide(_run(_task(timestep=dt, zone=3))[0]) for dt in (1 / 180, 1 / 360)]
    assert abs(s[0] - s[1]) < 1.0, s


def test_the_loop_images_show_the_shear_membranes_whole_marker_field():
    """SimTactileSensor renders the shear membrane's full displacement field (normal and along
    the surface), so a controller sees the markers shear; the pin lattice's images still come
    from the pins' normal travel alone."""
    task = _task(zone=2, membrane=SHEAR)
    for _ in range(70):  # into the push: the stem loads the membrane
        task.step(0.0)
    ph, sensor = task.physics, task.sensor
    field = ph.pin_displacement()
    img = sensor.renderer.render(field)
    np.testing.assert_array_equal(sensor.read().image, img)
    assert np.abs(img.astype(int) - sensor.renderer.render(ph.pin_travel())).max() > 10
    pins = PushTask(TaskOptions(zone=2, finger={"membrane": "pins"}))  # the pin lattice
    for _ in range(70):
        pins.step(0.0)
    np.testing.assert_array_equal(
        pins.sensor.read().image, pins.sensor.renderer.render(pins.physics.pin_travel())
    )
