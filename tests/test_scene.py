"""The default scene asset and the MjSpec scene variants built from SceneConfig."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from strawpush.core import constants as C
from strawpush.core.errors import ConfigError, SceneError
from strawpush.scene.asset import default_xml_text
from strawpush.scene.build import build_model, build_spec
from strawpush.scene.config import (
    DEFAULT_CLUSTER,
    BerrySpec,
    MembraneConfig,
    SceneConfig,
    StemConfig,
)
from strawpush.scene.finger import FingerGeometry
from strawpush.scene.layout import HOME_TCP_POS
from strawpush.sim.physics import Physics

REGEN = "strawpush build-assets"


@pytest.fixture(scope="module")
def asset_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(C.DEFAULT_SCENE_XML))


def _names(model: mujoco.MjModel, obj: mujoco.mjtObj, n: int) -> set[str]:
    return {mujoco.mj_id2name(model, obj, i) for i in range(n)} - {None}


def _berries(model: mujoco.MjModel) -> list[str]:
    bodies = _names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody)
    return sorted(
        b for b in bodies if b.startswith(C.BERRY_PREFIX) and b[len(C.BERRY_PREFIX) :].isdigit()
    )


# --- the static asset --------------------------------------------------------------------------
def test_asset_contents(asset_model):
    m = asset_model
    joints = _names(m, mujoco.mjtObj.mjOBJ_JOINT, m.njnt)
    for j in C.ARM_JOINTS:
        assert j in joints
    assert C.ARM_JOINTS == tuple(f"joint{i}" for i in range(1, 8))
    m.camera(C.FINGER_CAMERA)
    m.light(C.FINGER_LIGHT)
    m.site(C.TCP_SITE)
    m.body(C.FINGER_BODY)
    berries = _berries(m)
    assert len(berries) >= 5
    for k in range(5):
        assert f"berry{k}" in berries
        m.body(f"stem{k}_seg0")
    pins = FingerGeometry().pins()
    expected = {f"pin_{r}_{c}" for r, c in zip(pins.row, pins.col, strict=True)}
    pin_joints = {j for j in joints if j.startswith("pin_")}
    assert pin_joints == expected
    assert len(pin_joints) == len(pins.position)
    for name in expected:
        assert m.jnt_type[m.joint(name).id] == mujoco.mjtJoint.mjJNT_SLIDE
    assert m.opt.timestep == pytest.approx(C.TIMESTEP, rel=1e-5)


def test_asset_home_keyframe_puts_finger_at_home(asset_model):
    m = asset_model
    key = m.key("home")
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, key.id)
    mujoco.mj_forward(m, d)
    tcp = m.site(C.TCP_SITE).id
    np.testing.assert_allclose(d.site_xpos[tcp], HOME_TCP_POS, atol=1e-3)
    # finger frame aligned with the world at home: cone axis +x, membrane faces +y
    np.testing.assert_allclose(d.site_xmat[tcp].reshape(3, 3), np.eye(3), atol=1e-3)
    # position actuators hold the home pose: ctrl equals the arm joint angles
    for i, j in enumerate(C.ARM_JOINTS):
        assert key.ctrl[i] == pytest.approx(key.qpos[m.jnt_qposadr[m.joint(j).id]])


def test_asset_is_generated_not_hand_edited():
    committed = C.DEFAULT_SCENE_XML.read_text()
    generated = default_xml_text()
    assert generated == committed, (
        f"{C.DEFAULT_SCENE_XML} differs from default_xml_text(); the asset is generated, "
        f"never hand-edited: regenerate it with {REGEN}"
    )


def test_variant_timestep_is_one_tactile_frame_over_substeps():
    m = build_model(SceneConfig())
    assert m.opt.timestep * C.PHYSICS_SUBSTEPS == pytest.approx(1.0 / C.TACTILE_FPS, rel=1e-9)


# --- variants ----------------------------------------------------------------------------------
@pytest.mark.parametrize(("kind", "n"), [("single", 1), ("cluster", 5)])
def test_kind_sets_number_of_berries(kind, n):
    m = build_model(SceneConfig(kind=kind))
    assert _berries(m) == [f"berry{k}" for k in range(n)]
    assert Physics(m).n_plants == n


@pytest.mark.parametrize("n", [2, 3, 4])
def test_cluster_with_n_berries(n):
    m = build_model(SceneConfig(kind="cluster", berries=DEFAULT_CLUSTER[:n]))
    assert len(_berries(m)) == n


def test_default_build_model_is_single():
    assert len(_berries(build_model())) == 1


def test_stem_parameters_reach_model():
    cfg = SceneConfig(stem=StemConfig(stiffness=0.123, damping=0.0456))
    m = build_model(cfg)
    stem_joints = [j for j in range(m.njnt) if m.joint(j).name.startswith("stem0_j")]
    # two orthogonal bending hinges per stem node
    assert len(stem_joints) == 2 * cfg.stem.segments
    for j in stem_joints:
        assert m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
        assert m.jnt_stiffness[j] == pytest.approx(0.123)
        assert m.dof_damping[m.jnt_dofadr[j]] == pytest.approx(0.0456)
    axes = {tuple(np.round(m.jnt_axis[j], 6)) for j in stem_joints}
    assert axes == {(1.0, 0.0, 0.0), (0.0, 1.0, 0.0)}


def test_stem_segments_reach_model():
    m = build_model(SceneConfig(stem=StemConfig(segments=12, knots=())))
    assert sum(m.joint(j).name.startswith("stem0_j") for j in range(m.njnt)) == 2 * 12


def test_berry_mass_reaches_model():
    light = build_model(SceneConfig(berry_mass=0.010))
    heavy = build_model(SceneConfig(berry_mass=0.060))
    dm = heavy.body("berry0").mass[0] - light.body("berry0").mass[0]
    assert dm == pytest.approx(0.050, abs=1e-9)
    m = build_model(SceneConfig(berry_mass=0.060))
    assert 0.060 <= m.body("berry0").mass[0] < 0.060 + 0.003  # fruit + calyx and sepals
    # the per-berry mass of BerrySpec is used when berry_mass is not given
    a = build_model(SceneConfig(berries=(BerrySpec(mass=0.02),)))
    b = build_model(SceneConfig(berries=(BerrySpec(mass=0.07),)))
    assert b.body("berry0").mass[0] - a.body("berry0").mass[0] == pytest.approx(0.05, abs=1e-9)
    # berry_mass overrides every berry of a cluster
    c = build_model(SceneConfig(kind="cluster", berry_mass=0.03))
    masses = [c.body(f"berry{k}").mass[0] for k in range(5)]
    np.testing.assert_allclose(masses, masses[0], atol=1e-12)


def test_membrane_parameters_reach_model():
    mem = MembraneConfig(model="pins", stiffness=321.0, damping=1.5, travel=0.004)
    cfg = SceneConfig(membrane=mem)
    m = build_model(cfg)
    pins = [j for j in range(m.njnt) if m.joint(j).name.startswith("pin_")]
    assert len(pins) == len(FingerGeometry().pins().position)
    np.testing.assert_allclose(m.jnt_stiffness[pins], 321.0)
    np.testing.assert_allclose(m.dof_damping[m.jnt_dofadr[pins]], 1.5)
    np.testing.assert_allclose(m.jnt_range[pins, 1], 0.004)
    # and not left over from the asset's default
    assert MembraneConfig().stiffness != 321.0


@pytest.mark.parametrize("zone", [1, 2, 3])
def test_zone_places_main_stem_at_zone_location(zone):
    geom = FingerGeometry()
    p = Physics(build_model(SceneConfig(zone=zone)))
    anchor_f = p.to_finger(p.plant_anchor(0))
    assert abs(anchor_f[0] - geom.zone_location(zone)) < 5e-4
    # the stem hangs just in front of the membrane (+y), above the cone axis, not inside it
    assert anchor_f[1] > float(geom.radius(anchor_f[0]))
    assert anchor_f[1] < float(geom.radius(anchor_f[0])) + 0.005
    assert anchor_f[2] > 0
    # and the main stem does not touch the finger at the start
    mujoco.mj_step(p.model, p.data)
    assert not p.contact_state(0).in_contact


def test_zones_are_distinct_and_ordered():
    xs = {}
    for zone in (1, 2, 3):
        p = Physics(build_model(SceneConfig(zone=zone)))
        xs[zone] = p.to_finger(p.plant_anchor(0))[0]
    assert xs[2] < xs[3] < xs[1]  # zone 2 base side, 3 middle, 1 tip side


def test_contact_offset_shifts_stem_along_axis():
    geom = FingerGeometry()
    p = Physics(build_model(SceneConfig(zone=3, contact_offset=0.004)))
    x = p.to_finger(p.plant_anchor(0))[0]
    assert x - geom.zone_location(3) == pytest.approx(0.004, abs=5e-4)


def test_same_config_same_scene():
    cfg = SceneConfig(kind="cluster", jitter=0.01, seed=7)
    assert build_spec(cfg).to_xml() == build_spec(cfg).to_xml()
    assert build_spec(cfg).to_xml() == build_spec(dataclasses.replace(cfg)).to_xml()


def test_seed_changes_jittered_scene():
    a = build_spec(SceneConfig(kind="cluster", jitter=0.01, seed=1)).to_xml()
    b = build_spec(SceneConfig(kind="cluster", jitter=0.01, seed=2)).to_xml()
    assert a != b
    # without jitter the seed has nothing to randomise
    c = build_spec(SceneConfig(kind="cluster", jitter=0.0, seed=1)).to_xml()
    d = build_spec(SceneConfig(kind="cluster", jitter=0.0, seed=2)).to_xml()
    assert c == d


def test_jitter_moves_neighbours_not_main_stem():
    p0 = Physics(build_model(SceneConfig(kind="cluster")))
    p1 = Physics(build_model(SceneConfig(kind="cluster", jitter=0.01, seed=3)))
    np.testing.assert_allclose(p0.plant_anchor(0), p1.plant_anchor(0), atol=1e-12)
    moved = [np.linalg.norm(p1.plant_anchor(k) - p0.plant_anchor(k)) for k in range(1, 5)]
    assert all(0 < d <= 0.01 * np.sqrt(2) + 1e-12 for d in moved)


# --- bad input ---------------------------------------------------------------------------------
NAN = float("nan")


@pytest.mark.parametrize(
    ("make", "word"),
    [
        (lambda: SceneConfig(kind="forest"), "kind"),
        (lambda: SceneConfig(zone=4), "zone"),
        (lambda: SceneConfig(zone=0), "zone"),
        (lambda: StemConfig(stiffness=-0.1), "stem.stiffness"),
        (lambda: StemConfig(damping=-1.0), "stem.damping"),
        (lambda: MembraneConfig(stiffness=-10.0), "membrane.stiffness"),
        (lambda: SceneConfig(berry_mass=1.0), "berry_mass"),
        (lambda: BerrySpec(mass=1.0), "berry.mass"),
        (lambda: StemConfig(stiffness=NAN), "stem.stiffness"),
        (lambda: StemConfig(damping=NAN), "stem.damping"),
        (lambda: MembraneConfig(stiffness=NAN), "membrane.stiffness"),
        (lambda: MembraneConfig(friction=NAN), "membrane.friction"),
        (lambda: SceneConfig(berry_mass=NAN), "berry_mass"),
        (lambda: BerrySpec(dx=NAN), "berry.dx"),
        (lambda: SceneConfig(contact_offset=NAN), "contact_offset"),
        (lambda: SceneConfig(jitter=NAN), "jitter"),
        (lambda: SceneConfig(jitter=-0.001), "jitter"),
        (lambda: SceneConfig(seed=-1), "seed"),
        (lambda: StemConfig(segments=2), "stem.segments"),
        (lambda: SceneConfig(kind="cluster", berries=DEFAULT_CLUSTER[:1]), "cluster"),
        (lambda: SceneConfig(berries=()), "berry"),
        (lambda: SceneConfig(facing=0), "facing"),
        (lambda: SceneConfig(berries=((0.0, 0.0, 0.0),)), "berries"),
        (lambda: StemConfig(knots=(8,)), "stem.knots"),
        (lambda: StemConfig(knots=(-1,)), "stem.knots"),
        (lambda: FingerGeometry(r_tip=0.03), "finger.r_tip"),
        (lambda: FingerGeometry(length=0.0), "finger.length"),
        (lambda: FingerGeometry(lens_offset=NAN), "finger.lens_offset"),
        (lambda: FingerGeometry(theta_max=0.0), "finger.theta_max"),
        (lambda: FingerGeometry(theta_max=2.0), "finger.theta_max"),
        (lambda: FingerGeometry(n_rows=1), "finger.n_rows"),
    ],
)
def test_bad_config_raises_config_error(make, word):
    with pytest.raises(ConfigError, match=word.replace(".", r"\.")):
        make()


@pytest.mark.parametrize(
    ("make", "text"),
    [
        (lambda: MembraneConfig(stiffness=500.0), "membrane.stiffness must be in [5, 400] N/m"),
        (lambda: StemConfig(segments=41), "stem.segments must be in [4, 40]"),
        (lambda: BerrySpec(dx=0.2), "berry.dx must be in [-0.15, 0.15] m"),
        (lambda: SceneConfig(jitter=0.05), "scene.jitter must be in [0, 0.02] m"),
        (lambda: SceneConfig(zone=4), "scene.zone must be one of 1, 2, 3"),
        (lambda: FingerGeometry(length=0.0), "finger.length must be > 0 m"),
        (lambda: FingerGeometry(theta_max=0.0), "finger.theta_max must be in (0, 1.5708] rad"),
    ],
)
def test_config_errors_name_the_field_and_the_allowed_range(make, text):
    with pytest.raises(ConfigError) as ei:
        make()
    assert text in str(ei.value)


def test_configs_accept_numpy_scalars_and_lists():
    a = SceneConfig(zone=np.int64(2), seed=np.int64(3), jitter=np.float32(0.01))
    assert a == SceneConfig(zone=2, seed=3, jitter=float(np.float32(0.01)))
    assert type(a.seed) is int and type(a.jitter) is float
    assert StemConfig(knots=[1, 3]).knots == (1, 3)
    assert SceneConfig(berries=[BerrySpec()]).berries == (BerrySpec(),)


def test_replace_validates_and_refuses_unknown_keys():
    cfg = SceneConfig(kind="cluster")
    assert cfg.replace(zone=1) == SceneConfig(kind="cluster", zone=1)
    with pytest.raises(ConfigError, match="zone"):
        cfg.replace(zone=5)
    with pytest.raises(ConfigError, match="allowed"):
        cfg.replace(colour="red")


def test_unknown_kind_names_allowed():
    with pytest.raises(ConfigError) as ei:
        SceneConfig(kind="forest")
    assert "single" in str(ei.value) and "cluster" in str(ei.value)


def test_config_error_is_value_error():
    with pytest.raises(ValueError):
        SceneConfig(zone=4)


def test_build_spec_missing_asset(tmp_path, monkeypatch):
    monkeypatch.setattr(C, "DEFAULT_SCENE_XML", tmp_path / "nope.xml")
    with pytest.raises(SceneError, match="build-assets"):
        build_spec(SceneConfig())


def test_pad_radius_reaches_model_and_keeps_pads_on_the_surface():
    m = build_model(SceneConfig(membrane=MembraneConfig(model="pins", pad_radius=0.003)))
    g = m.geom("pin_4_3")
    assert g.size[0] == pytest.approx(0.003)
    # the pad's outermost point lies on the cone surface: body origin + radius * normal
    ph = Physics(m)
    pins = FingerGeometry().pins()
    i = int(np.flatnonzero((pins.row == 4) & (pins.col == 3))[0])
    outer = ph.to_finger(ph.data.xpos[m.body("pin_4_3").id]) + 0.003 * pins.normal[i]
    np.testing.assert_allclose(outer, pins.position[i], atol=1e-6)


def test_task_options_select_the_membrane_model():
    from strawpush.scene.build import SHELL_BODY
    from strawpush.task.push import TaskOptions

    # the default: the shear membrane with its own friction (the realistic finger)
    assert TaskOptions().scene_config().membrane == MembraneConfig()
    assert MembraneConfig().model == "shear" == SceneConfig().membrane.model
    opts = TaskOptions.from_dict({"finger": {"membrane": "shear"}, "membrane_stiffness": 80.0})
    cfg = opts.scene_config()
    # the shell's own friction (0.3) unless the options set one; the pins keep theirs (0.12)
    assert cfg.membrane == MembraneConfig(model="shear", stiffness=80.0, friction=0.3)
    opts = TaskOptions.from_dict({"finger": {"membrane": "shear"}, "membrane_friction": 0.12})
    assert opts.scene_config().membrane.friction == 0.12
    pins = TaskOptions(finger={"membrane": "pins"}).scene_config().membrane
    assert MembraneConfig(model="pins") == pins
    assert pins.friction == 0.12 and MembraneConfig(model="pins", friction=0.2).friction == 0.2
    m = build_model(cfg)
    m.body(SHELL_BODY)
    joints = _names(m, mujoco.mjtObj.mjOBJ_JOINT, m.njnt)
    assert not any(j.startswith(C.PIN_PREFIX + "_") for j in joints)
    with pytest.raises(ConfigError, match=r"finger\.membrane must be one of pins, shear"):
        TaskOptions(finger={"membrane": "gel"})
