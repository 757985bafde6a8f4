"""`strawpush generate clm`: the CLM calibration set (a rod pressed on the fixed finger)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from strawpush.cli import main as cli_main
from strawpush.collect import generate_clm as G
from strawpush.collect.clm_plan import ClmConfig, plan_sample
from strawpush.collect.clm_rig import CalibrationRig
from strawpush.core.errors import ConfigError, DatasetError, PhysicsError
from strawpush.data.info import dataset_info
from strawpush.data.schema import CLM_KEYS
from strawpush.data.store import Dataset
from strawpush.scene.config import MembraneConfig
from strawpush.sim.tactile import TactileRenderer
from strawpush.task.finger import Finger

#: the default finger's image (the dense dots; the rig's default membrane is the shell)
DEFAULT_STYLE = Finger().style()

# 3 locations x 2 faces x 2 penetrations = 12 samples in 3 shards of 4
SMALL = [
    "--locations", "3", "--spacing", "10", "--faces", "-30", "0",
    "--penetrations", "1", "2", "--samples-per-shard", "4", "--no-progress",
]  # fmt: skip


def _gen(out, *extra: str) -> int:
    return cli_main(["generate", "clm", "--out", str(out), *SMALL, *extra])


def _load(out) -> dict[str, np.ndarray]:
    ds = Dataset.open(out)
    cols: dict[str, list] = {}
    for _, arrays, meta in ds.iter_items():
        for k, v in arrays.items():
            cols.setdefault(k, []).append(v)
        cols.setdefault("index", []).append(np.asarray(meta["sample_index"]))
        cols.setdefault("commanded", []).append(np.asarray(meta["commanded_location_mm"]))
    return {k: np.concatenate(v) for k, v in cols.items()}


def _change(a: np.ndarray) -> np.ndarray:
    """|tactile - reference| summed per sample."""
    return np.abs(a["tactile"].astype(np.int64) - a["reference"]).sum(axis=(1, 2, 3))


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("clm") / "small"
    assert _gen(out) == 0
    return out, _load(out)


def test_small_set_follows_the_schema(small):
    out, a = small
    ds = Dataset.open(out)
    assert ds.kind == "clm" and len(ds.item_paths()) == 3
    assert sorted(a["index"].tolist()) == list(range(12))
    for name, key in CLM_KEYS.items():
        assert a[name].shape == (12, *key.shape), name
        assert a[name].dtype == np.dtype(key.dtype), name
        assert np.all(np.isfinite(a[name].astype(np.float64))), name
    cfg = ds.info["config"]
    assert cfg["locations"] == 3 and cfg["faces_deg"] == [-30.0, 0.0]
    assert cfg["penetrations_mm"] == [1.0, 2.0] and "workers" not in cfg
    assert set(np.unique(a["face_deg"])) == {-30.0, 0.0}
    assert set(np.unique(a["penetration_mm"])) == {1.0, 2.0}
    np.testing.assert_allclose(np.unique(a["commanded"]), [27.0, 37.0, 47.0])
    assert np.all(a["rod_angle_deg"] == 0) and np.all(a["membrane_stiffness"] == 60.0)
    stats = ds.stats()
    assert stats is not None and stats["keys"]["force"]["count"] == 12
    assert ds.failures() == []


def test_default_grid_is_the_papers_150_samples():
    cfg = ClmConfig()
    assert cfg.n_samples == 150 and cfg.n_shards == 3
    x = cfg.locations_mm()
    np.testing.assert_allclose(np.diff(x), 5.0)
    np.testing.assert_allclose([x[0], x[-1]], [14.5, 59.5])  # centred on the membrane
    combos = {(cfg.grid_index(k)) for k in range(cfg.n_samples)}
    assert len(combos) == 150


def test_ground_truth_location_is_measured_and_close_to_commanded(small):
    _, a = small
    err = a["location_mm"] - a["commanded"]
    assert np.abs(err).max() < 1.5
    assert np.abs(err).min() > 0  # measured from contacts, not a copy of the command
    assert np.all(a["force"] > 0.01)


def test_deeper_press_gives_more_force_and_more_image_change(small):
    _, a = small
    change = _change(a)
    for face in (-30.0, 0.0):
        for x in (27.0, 37.0, 47.0):
            sel = (a["face_deg"] == face) & np.isclose(a["commanded"], x)
            i1 = np.flatnonzero(sel & (a["penetration_mm"] == 1.0))[0]
            i2 = np.flatnonzero(sel & (a["penetration_mm"] == 2.0))[0]
            assert a["force"][i2] > a["force"][i1]
            assert change[i2] > change[i1] > 0


def test_imprint_moves_along_the_image_with_the_location(small):
    _, a = small
    change = np.abs(a["tactile"].astype(np.float64) - a["reference"]).sum(axis=-1)
    rows = np.arange(change.shape[1])
    for face in (-30.0, 0.0):
        for pen in (1.0, 2.0):
            sel = np.flatnonzero((a["face_deg"] == face) & (a["penetration_mm"] == pen))
            sel = sel[np.argsort(a["commanded"][sel])]
            imgs = a["tactile"][sel]
            for i in range(len(sel)):
                for j in range(i + 1, len(sel)):
                    assert not np.array_equal(imgs[i], imgs[j])
            # base ring at the top of the image, tip near the bottom: the imprint's centroid
            # row grows with the distance from the lens
            centroid = [(change[k].sum(axis=1) * rows).sum() / change[k].sum() for k in sel]
            assert np.all(np.diff(centroid) > 2.0), centroid


def test_pressed_image_differs_from_reference_and_touching_equals_it(small):
    _, a = small
    ref = TactileRenderer(style=DEFAULT_STYLE).reference
    assert np.all(a["reference"] == ref)  # noiseless: the renderer's untouched image
    assert np.all(_change(a) > 0)
    rig = CalibrationRig()
    rend = TactileRenderer(rig.geometry, DEFAULT_STYLE)
    touching = rig.press(0.037, 0.0, 0.0)  # rod surface exactly on the membrane
    assert not touching.in_contact and touching.force < 1e-3
    assert np.array_equal(rend.render(touching.travel), ref)
    pressed = rig.press(0.037, 0.0, 0.001)
    assert pressed.in_contact and not np.array_equal(rend.render(pressed.travel), ref)


def test_zero_penetration_is_dropped_as_no_contact(tmp_path):
    out = tmp_path / "zero"
    argv = ["generate", "clm", "--out", str(out), "--locations", "2", "--faces", "0"]
    assert cli_main([*argv, "--penetrations", "0", "1", "--no-progress"]) == 0
    a = _load(out)
    assert a["penetration_mm"].tolist() == [1.0, 1.0]
    fails = Dataset.open(out).failures()
    assert sorted(f["index"] for f in fails) == [0, 2]
    assert {f["reason"] for f in fails} == {"no_contact"}


def test_resume_regenerates_only_the_missing_shard(tmp_path, small, capsys):
    out = tmp_path / "resume"
    assert _gen(out) == 0
    ds = Dataset.open(out)
    paths = ds.item_paths()
    mtimes = {p.name: p.stat().st_mtime_ns for p in paths}
    before, _ = ds.read_item(1)
    paths[1].unlink()
    capsys.readouterr()
    assert _gen(out) == 0
    text = capsys.readouterr().out
    assert "4 new samples in 1 shards (2 finished shards kept)" in text
    assert "samples/s" in text and "KiB per sample" in text
    after = {p.name: p.stat().st_mtime_ns for p in ds.item_paths()}
    assert set(after) == set(mtimes)
    for name in (paths[0].name, paths[2].name):
        assert after[name] == mtimes[name]
    regenerated, _ = ds.read_item(1)
    for k in CLM_KEYS:
        np.testing.assert_array_equal(regenerated[k], before[k])
    # a run with nothing left to do changes nothing
    assert _gen(out) == 0
    assert {p.name: p.stat().st_mtime_ns for p in ds.item_paths()} == after


def test_other_options_on_the_same_folder_are_refused(small, capsys):
    out, _ = small
    with pytest.raises(DatasetError, match="different config"):
        G.generate(ClmConfig(locations=3, spacing_mm=10.0, seed=1), out)
    capsys.readouterr()
    assert _gen(out, "--noise", "1") == 2
    assert "different config" in capsys.readouterr().err


def test_same_seed_gives_identical_arrays_whatever_the_workers(tmp_path, small):
    _, a = small
    out = tmp_path / "two_workers"
    assert _gen(out, "--workers", "2") == 0
    b = _load(out)
    order_a, order_b = np.argsort(a["index"]), np.argsort(b["index"])
    for k in CLM_KEYS:
        np.testing.assert_array_equal(a[k][order_a], b[k][order_b])


def test_randomisation_is_seeded_and_in_range(tmp_path):
    base = [
        "--locations", "1", "--faces", "0", "--penetrations", "1", "2",
        "--random-angles", "10", "--stiffness-range", "40", "80", "--noise", "2",
        "--lighting", "0.2", "--no-progress",
    ]  # fmt: skip
    runs = {}
    for name, seed in (("a", "5"), ("b", "5"), ("c", "6")):
        out = tmp_path / name
        assert cli_main(["generate", "clm", "--out", str(out), *base, "--seed", seed]) == 0
        runs[name] = _load(out)
    a, b, c = runs["a"], runs["b"], runs["c"]
    for k in CLM_KEYS:
        np.testing.assert_array_equal(a[k], b[k])
    assert not np.array_equal(a["tactile"], c["tactile"])
    assert not np.array_equal(a["rod_angle_deg"], c["rod_angle_deg"])
    for r in runs.values():
        assert np.all(np.abs(r["rod_angle_deg"]) <= 10) and np.all(r["rod_angle_deg"] != 0)
        s = r["membrane_stiffness"]
        assert np.all((s >= 40) & (s <= 80)) and s[0] != s[1]
        # noisy reference: not the clean renderer image, but close to it
        ref = TactileRenderer(style=DEFAULT_STYLE).reference.astype(np.float64)
        assert not np.array_equal(r["reference"][0], ref)
        assert np.abs(r["reference"][0] - ref).mean() < 10
        assert np.all(np.abs(r["location_mm"] - 37.0) < 1.5)


def test_friction_range_is_drawn_per_sample_recorded_and_what_the_physics_uses(tmp_path):
    base = ["--locations", "1", "--faces", "0", "--penetrations", "1", "2", "--no-progress"]
    out = tmp_path / "fr"
    argv = ["generate", "clm", "--out", str(out), *base, "--friction-range", "0.7", "1.3"]
    assert cli_main(argv) == 0
    ds = Dataset.open(out)
    assert ds.info["config"]["friction_range"] == [0.7, 1.3]
    ((_, _, meta),) = ds.iter_items()
    mu = np.asarray(meta["membrane_friction"])
    cfg = ClmConfig.from_json(ds.info["config"])
    drawn = [plan_sample(cfg, k)[0].friction_scale for k in range(2)]
    own = Finger().membrane_config().friction  # the shell's 0.3
    np.testing.assert_allclose(mu, own * np.asarray(drawn), rtol=0, atol=1e-12)
    assert mu[0] != mu[1] and np.all((mu >= 0.7 * own) & (mu <= 1.3 * own))
    assert dataset_info(out)["friction_range"] == pytest.approx([mu.min(), mu.max()])
    # the physics of a sample: the rod's and the shell's friction are the recorded one
    rig = CalibrationRig()
    _, extra = G.make_sample(rig, cfg, 1)
    assert extra["membrane_friction"] == mu[1]
    for name in ("stem0_rod", "membrane_shell"):
        assert rig.model.geom(name).friction[0] == mu[1], name
    # without the range: the finger's own friction (the pseudo-real unit's 1.25x), and the
    # set's config reads as before (no friction_range key)
    pr = ClmConfig(locations=1, faces_deg=(0.0,), finger=Finger(unit="pseudo_real"))
    assert "friction_range" not in pr.to_json() and plan_sample(pr, 0)[0].friction_scale == 1.0
    G.make_sample(rig, pr, 0)
    assert rig.model.geom("membrane_shell").friction[0] == pytest.approx(0.375, abs=1e-12)


def test_friction_draw_leaves_the_other_draws_as_they_were():
    cfg = ClmConfig(random_angles_deg=10.0, stiffness_range=(50.0, 75.0), lighting=0.2)
    fr = cfg.replace(friction_range=(0.7, 1.3))
    for k in range(5):
        a, b = plan_sample(cfg, k)[0], plan_sample(fr, k)[0]
        assert a._replace(friction_scale=0.0) == b._replace(friction_scale=0.0)
        assert a.friction_scale == 1.0 and 0.7 <= b.friction_scale <= 1.3


@pytest.mark.parametrize("membrane", ["shear", "pins"])
def test_in_place_friction_equals_a_rebuilt_rig(membrane):
    rig = CalibrationRig(membrane=MembraneConfig(model=membrane))
    rig.set_friction(0.45)
    rebuilt = CalibrationRig(membrane=MembraneConfig(model=membrane, friction=0.45))
    np.testing.assert_array_equal(rig.model.geom_friction, rebuilt.model.geom_friction)
    assert rig.friction == 0.45
    with pytest.raises(ConfigError, match="friction"):
        rig.set_friction(3.0)


@pytest.mark.parametrize("membrane", ["shear", "pins"])
def test_in_place_stiffness_equals_a_rebuilt_scene(membrane):
    rig = CalibrationRig(membrane=MembraneConfig(model=membrane))
    rig.set_stiffness(120.0)
    rebuilt = CalibrationRig(membrane=MembraneConfig(model=membrane, stiffness=120.0))
    m1, m2 = rig.model, rebuilt.model
    compared = 0
    for name in dir(m1):
        if name.startswith("_"):
            continue
        v1 = getattr(m1, name)
        if isinstance(v1, np.ndarray):
            np.testing.assert_array_equal(v1, getattr(m2, name), err_msg=name)
            compared += 1
    assert compared > 100
    with pytest.raises(ConfigError, match="stiffness"):
        rig.set_stiffness(1.0)


def test_unstable_sample_is_dropped_and_recorded_once(tmp_path, monkeypatch):
    real = G.make_sample

    def flaky(rig, cfg, k):
        if k == 1:
            raise PhysicsError("simulation diverged (test)")
        return real(rig, cfg, k)

    monkeypatch.setattr(G, "make_sample", flaky)
    out = tmp_path / "flaky"
    assert _gen(out) == 0
    a = _load(out)
    assert sorted(a["index"].tolist()) == [i for i in range(12) if i != 1]
    fails = Dataset.open(out).failures()
    assert [(f["index"], f["reason"], f["shard"]) for f in fails] == [(1, "physics", 0)]
    # resuming after losing that shard redoes it but does not record the drop twice
    Dataset.open(out).item_path(0).unlink()
    assert _gen(out) == 0
    assert len(Dataset.open(out).failures()) == 1
    assert json.loads((out / "meta" / "stats.json").read_text())["keys"]["force"]["count"] == 11


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--locations", "0"], "--locations"),
        (["--penetrations", "-1"], "--penetrations"),
        (["--penetrations", "1", "1"], "distinct"),
        (["--faces", "95"], "--faces"),
        (["--locations", "12"], "use fewer locations"),
        (["--spacing", "0"], "--spacing"),
        (["--stiffness-range", "100", "50"], "LO <= HI"),
        (["--stiffness-range", "1", "50"], "--stiffness-range"),
        (["--friction-range", "1.3", "0.7"], "friction_range needs LO <= HI"),
        (["--friction-range", "0.1", "1"], "--friction-range"),
        (["--samples-per-shard", "0"], "--samples-per-shard"),
        (["--noise", "-1"], "--noise"),
        (["--lighting", "2"], "--lighting"),
        (["--workers", "0"], "--workers"),
        (["--seed", "-3"], "--seed"),
    ],
)
def test_bad_options_fail_clearly(tmp_path, capsys, argv, needle):
    out = tmp_path / "bad"
    assert _exit_code(["generate", "clm", "--out", str(out), "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and "error" in err
    assert not (out / "shards").exists() or not any((out / "shards").iterdir())


def _exit_code(argv):
    """The command's exit code, whether argparse (a flag's form) or the config refused it."""
    try:
        return cli_main(argv)
    except SystemExit as e:
        return e.code


def test_unparsable_options_exit_2(tmp_path, capsys):
    for argv in (
        ["--locations", "abc"],
        ["--locations", "[1,"],
        ["--faces", "x"],
        ["--stiffness-range", "5"],
    ):
        assert _exit_code(["generate", "clm", "--out", str(tmp_path / "x"), *argv]) == 2
        assert argv[0] in capsys.readouterr().err


def test_config_round_trips_through_json():
    cfg = ClmConfig(faces_deg=(0.0, 45.0), stiffness_range=(20.0, 90.0), random_angles_deg=5.0)
    assert ClmConfig.from_json(cfg.to_json()) == cfg
    plan, _ = plan_sample(cfg, 3)
    assert abs(plan.rod_angle_deg) <= 5.0 and 20.0 <= plan.stiffness <= 90.0
