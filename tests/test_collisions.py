"""Who collides with whom: plants of different plants, finger <-> plants, arm <-> rig."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from strawpush.core import constants as C
from strawpush.core.errors import ConfigError
from strawpush.scene import BerrySpec, SceneConfig, build_model
from strawpush.scene.build import arm_model
from strawpush.scene.ik import CartesianVelocityIK
from strawpush.scene.layout import (
    ARM_BIT,
    FINGER_BIT,
    HOME_TCP_POS,
    N_PLANT_BITS,
    PLANT_BIT,
    RIG_BIT,
    plant_contact_bits,
)
from strawpush.scene.plants import PLANT_SOLREF
from strawpush.sim.physics import Physics
from strawpush.task.push import PushTask, TaskOptions

RIG_GEOMS = ("table", "gutter", "rig_post_l", "rig_post_r")


def _collide(m: mujoco.MjModel, a: int, b: int) -> bool:
    """MuJoCo's contype / conaffinity rule."""
    t, f = m.geom_contype, m.geom_conaffinity
    return bool(t[a] & f[b] or t[b] & f[a])


def _name(m: mujoco.MjModel, g: int) -> str:
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""


def _groups(m: mujoco.MjModel) -> dict[str, list[int]]:
    """Collision geoms by kind: plant k's, the finger's, the arm's and the rig's."""
    p = Physics(m)
    out: dict[str, list[int]] = {"finger": [], "arm": [], "rig": []}
    for g in range(m.ngeom):
        if m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0:
            continue
        k = p._plant_of_geom[g]
        if k >= 0:
            out.setdefault(f"plant{k}", []).append(g)
        elif p._is_finger_geom[g]:
            out["finger"].append(g)
        elif _name(m, g) in RIG_GEOMS:
            out["rig"].append(g)
        else:
            out["arm"].append(g)
    return out


@pytest.fixture(scope="module")
def cluster() -> mujoco.MjModel:
    return build_model(SceneConfig(kind="cluster"))


def test_contact_bits_pair_the_right_parts(cluster):
    m = cluster
    grp = _groups(m)
    plants = [grp[f"plant{k}"] for k in range(5)]
    assert len(grp["arm"]) >= 20 and len(grp["rig"]) == 4 and grp["finger"]
    for k, mine in enumerate(plants):
        for j, theirs in enumerate(plants):
            want = j != k
            assert all(_collide(m, a, b) == want for a in mine for b in theirs if a != b), (k, j)
        assert all(_collide(m, a, f) for a in mine for f in grp["finger"])
        assert not any(_collide(m, a, r) for a in mine for r in grp["rig"] + grp["arm"])
    arm, rig, finger = grp["arm"], grp["rig"], grp["finger"]
    assert all(_collide(m, a, r) for a in arm for r in rig)
    assert not any(_collide(m, a, b) for a in arm for b in arm + finger)
    assert not any(_collide(m, f, r) for f in finger for r in rig)
    assert not any(_collide(m, f, g) for f in finger for g in finger)


def test_plant_contact_bits_cover_every_berry_a_scene_may_grow():
    bits = [plant_contact_bits(k) for k in range(N_PLANT_BITS)]
    for k, (t, f) in enumerate(bits):
        assert t & PLANT_BIT and f & FINGER_BIT and not (t | f) & (ARM_BIT | RIG_BIT)
        assert not t & f  # never itself
        assert all(t & bits[j][1] for j in range(N_PLANT_BITS) if j != k)
    with pytest.raises(ConfigError, match="at most"):  # a scene never grows more plants
        SceneConfig(kind="cluster", berries=(BerrySpec(),) * (N_PLANT_BITS + 1))


def _worst_penetration(task: PushTask) -> tuple[float, float, int]:
    """Run the push open loop; max over frames of -dist [m] over active plant <-> plant and
    arm <-> rig contacts, and how many plant <-> plant contacts were seen."""
    m, d = task.physics.model, task.physics.data
    plant = task.physics._plant_of_geom
    armrig = (m.geom_contype & (ARM_BIT | RIG_BIT)) != 0
    worst_pp = worst_ar = 0.0
    seen = 0
    while task.k < task.trajectory.n_steps:
        task.step(0.0)
        n = d.ncon
        g = d.contact.geom[:n]
        active = d.contact.efc_address[:n] >= 0
        depth = -d.contact.dist[:n]
        pp = active & (plant[g[:, 0]] >= 0) & (plant[g[:, 1]] >= 0)
        ar = active & armrig[g[:, 0]] & armrig[g[:, 1]]
        seen += int(pp.sum())
        worst_pp = max(worst_pp, float(depth[pp].max(initial=0.0)))
        worst_ar = max(worst_ar, float(depth[ar].max(initial=0.0)))
    return worst_pp, worst_ar, seen


@pytest.mark.parametrize(
    ("zone", "trajectory", "membrane", "friction"),
    [
        (3, "linear", "pins", None),
        (2, "linear", "pins", None),
        (1, "circular", "pins", None),
        (3, "linear", "shear", None),
        (2, "linear", "shear", None),
        (1, "circular", "shear", None),
        # the stem slides off the smooth shell's tip and the main berry swings free into berry 1
        (1, "linear", "shear", 0.12),
    ],
)
def test_cluster_push_has_no_deep_interpenetration(zone, trajectory, membrane, friction):
    task = PushTask(
        TaskOptions(
            scene="cluster",
            zone=zone,
            trajectory=trajectory,
            finger={"membrane": membrane},
            membrane_friction=friction,
        )
    )
    worst_pp, worst_ar, seen = _worst_penetration(task)
    assert seen > 0, "the neighbours should touch in a cluster push"
    # measured (plant <-> plant solref 12 ms, scene.plants.PLANT_SOLREF): pins 0.13 / 0.20 /
    # 0.03 mm, shear 0.14 / 0.28 / 0.05 mm, shear at friction 0.12 off the tip 0.17 mm; with
    # MuJoCo's default 20 ms: pins 0.29 / 0.76 / 0.18 mm, shear 0.24 / 0.23 / 0.28 mm and 2.7 mm
    # off the tip (the main berry's leaf ring inside berry 1); 8.6 mm before plants of different
    # plants collided
    assert worst_pp < 1e-3
    assert worst_ar < 1e-3


@pytest.mark.parametrize("membrane", ["pins", "shear"])
def test_plant_contacts_with_the_finger_keep_the_fingers_parameters(membrane):
    """The contacts MuJoCo makes in a cluster push: finger <-> plant take the finger geom's
    solref, solimp, friction and condim exactly; plant <-> plant the plants' own."""
    task = PushTask(TaskOptions(scene="cluster", zone=3, finger={"membrane": membrane}))
    m, d = task.physics.model, task.physics.data
    plant = task.physics._plant_of_geom
    seen = {"finger": 0, "plant": 0}
    while task.k < 60:
        task.step(0.0)
        for c in d.contact[: d.ncon]:
            a, b = c.geom
            if (plant[a] >= 0) == (plant[b] >= 0):
                if plant[a] >= 0:  # two plants
                    np.testing.assert_allclose(c.solref, PLANT_SOLREF)
                    seen["plant"] += 1
                continue
            other = b if plant[a] >= 0 else a
            assert task.physics._is_finger_geom[other], _name(m, other)
            np.testing.assert_array_equal(c.solref, m.geom_solref[other])
            np.testing.assert_array_equal(c.solimp, m.geom_solimp[other])
            np.testing.assert_array_equal(c.friction[[0, 2, 3]], m.geom_friction[other])
            assert c.dim == m.geom_condim[other]
            seen["finger"] += 1
    assert seen["finger"] > 0 and seen["plant"] > 0, seen
    fingers = task.physics._is_finger_geom & (m.geom_contype != 0)
    assert not np.allclose(m.geom_solref[fingers], PLANT_SOLREF)  # the test can tell them apart


def _old_bits(m: mujoco.MjModel) -> None:
    """The contacts before plants collided with each other: plant geoms met the finger only."""
    plant = Physics(m)._plant_of_geom >= 0
    plant &= m.geom_contype != 0
    m.geom_contype[plant] = PLANT_BIT
    m.geom_conaffinity[plant] = FINGER_BIT


def _push_stem_into_neighbour(old: bool) -> tuple[float, float, set[tuple[str, str]]]:
    """Push the main stem's segment 3 toward +y with a ramped 0.8 N for 1 s; the neighbour
    hangs 20 mm further along +y (longer, so the berries and leaf rings stay clear). Returns
    the y travel [m] of the main stem's segment 3 and of the neighbour's, and the stem <-> stem
    contact pairs seen."""
    cfg = SceneConfig(kind="cluster", berries=(BerrySpec(), BerrySpec(dy=0.02, length_scale=1.3)))
    m = build_model(cfg)
    if old:
        _old_bits(m)
    p = Physics(m)
    d = p.data
    main, other = m.body(f"{C.STEM_PREFIX}0_seg3").id, m.body(f"{C.STEM_PREFIX}1_seg3").id
    y0 = d.xipos[[main, other], 1].copy()
    pairs: set[tuple[str, str]] = set()
    steps = round(1.0 / m.opt.timestep)
    for i in range(steps):
        d.xfrc_applied[main, 1] = 0.8 * min(1.0, 2.0 * i / steps)
        mujoco.mj_step(m, d)
        for j in range(d.ncon):
            names = tuple(sorted(_name(m, int(g)) for g in d.contact.geom[j]))
            if all(n.startswith(C.STEM_PREFIX) for n in names):
                pairs.add(names)  # type: ignore[arg-type]
    dy = d.xipos[[main, other], 1] - y0
    return float(dy[0]), float(dy[1]), pairs


def test_a_stem_pushed_into_its_neighbour_moves_it():
    main_new, other_new, pairs_new = _push_stem_into_neighbour(old=False)
    main_old, other_old, pairs_old = _push_stem_into_neighbour(old=True)
    # before: the main stem swept through the neighbour, which did not move
    assert main_old > 0.03 and abs(other_old) < 1e-4 and not pairs_old
    # now: the stems touch, the neighbour is pushed along and holds the main stem back
    assert any(
        a.startswith(f"{C.STEM_PREFIX}0") and b.startswith(f"{C.STEM_PREFIX}1")
        for a, b in pairs_new
    )
    assert other_new > 0.008
    assert main_new < main_old - 0.005


def _drive_finger_forward(gutter: bool) -> tuple[np.ndarray, float]:
    """Command the arm to the IK pose 40 mm further along +x (the wrist runs into the gutter);
    returns the finger's travel [m] after 2 s and the deepest arm <-> rig contact [m]."""
    m = build_model(SceneConfig())
    g = m.geom("gutter").id
    if not gutter:
        m.geom_contype[g] = m.geom_conaffinity[g] = 0
    p = Physics(m)
    d = p.data
    ik = CartesianVelocityIK(arm_model(), C.TCP_SITE)
    d.ctrl[:7] = ik.solve_pose(p.arm_qpos, HOME_TCP_POS + np.array([0.04, 0.0, 0.0]), np.eye(3))
    rig = (m.geom_contype & RIG_BIT) != 0
    worst = 0.0
    for _ in range(360):
        mujoco.mj_step(m, d)
        n = d.ncon
        hit = rig[d.contact.geom[:n]].any(axis=1)
        worst = max(worst, float((-d.contact.dist[:n][hit]).max(initial=0.0)))
    return p.tcp_pos() - HOME_TCP_POS, worst


def test_arm_driven_into_the_gutter_is_stopped_by_it():
    free, worst_free = _drive_finger_forward(gutter=False)
    blocked, worst = _drive_finger_forward(gutter=True)
    np.testing.assert_allclose(free, [0.04, 0.0, 0.0], atol=1e-3)
    assert worst_free == 0.0
    assert blocked[0] < 0.035  # measured: stopped at +29.8 mm, the wrist on the gutter
    assert 0.0 < worst < 3e-3  # measured 2.3 mm at full servo effort


def test_single_scene_has_one_plant_and_no_plant_contacts_of_its_own():
    m = build_model(SceneConfig(kind="single"))
    grp = _groups(m)
    assert [k for k in grp if k.startswith("plant")] == ["plant0"]
    assert not any(_collide(m, a, b) for a in grp["plant0"] for b in grp["plant0"])
