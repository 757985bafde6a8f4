"""Finger units: per-unit dot printing, and the held-out pseudo-real finger (docs/tactile.md)."""

from __future__ import annotations

import numpy as np
import pytest

from strawpush.cli import main as cli_main
from strawpush.collect.clm_plan import ClmConfig
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data.store import Dataset
from strawpush.sim.tactile import TactileRenderer, TactileStyle
from strawpush.task.finger import UNITS, Finger
from strawpush.task.push import PushTask, TaskOptions

PSEUDO = Finger(unit="pseudo_real")


def test_the_nominal_unit_is_the_design_and_records_as_before():
    assert Finger().style() == TactileStyle() and Finger(dots="pins").style() == TactileStyle.pins()
    assert Finger().to_dict() == {"membrane": "shear", "dots": "dense", "renderer": "analytic"}
    assert "finger_unit" not in TaskOptions().to_record()
    # records made before units existed read as the nominal unit
    assert (
        Finger.recorded({"membrane": "shear", "dots": "dense", "renderer": "analytic"}) == Finger()
    )
    r = TactileRenderer(style=TactileStyle())
    assert r.dots.size_factor is None


def test_dot_printing_is_a_seeded_jitter_in_the_membranes_tangent_plane():
    base = TactileRenderer(style=TactileStyle())
    st = TactileStyle(dot_jitter=3e-4, dot_size_jitter=0.15, dot_seed=5)
    a, b = TactileRenderer(style=st), TactileRenderer(style=st)
    other = TactileRenderer(style=st.replace(dot_seed=6))
    d = a.dots.rest - base.dots.rest
    assert np.array_equal(a.dots.rest, b.dots.rest) and np.array_equal(a.reference, b.reference)
    assert not np.allclose(other.dots.rest, a.dots.rest)
    assert np.abs(np.einsum("ij,ij->i", d, base.dots.normal)).max() < 1e-5  # along the surface
    assert 2e-4 < np.sqrt(np.mean(np.sum(d**2, axis=1)) / 2) < 4e-4  # the std asked for
    f = a.dots.size_factor
    assert f is not None and f.min() >= 0.5 and f.max() <= 1.5 and 0.08 < np.std(f) < 0.22
    assert not np.array_equal(a.reference, base.reference)
    # the jittered finger still shows its untouched membrane as exactly its reference
    assert np.array_equal(a.render(np.zeros(a.n_markers)), a.reference)


def test_the_pseudo_real_unit_changes_the_physics_the_dots_the_lights_and_the_camera():
    u = UNITS["pseudo_real"]
    m = PSEUDO.membrane_config()
    nominal = Finger().membrane_config()
    assert m.stiffness == pytest.approx(0.75 * nominal.stiffness)
    assert m.friction == pytest.approx(1.25 * nominal.friction)
    assert m.shear_stiffness == pytest.approx(0.75 * nominal.shear_stiffness)
    st = PSEUDO.style()
    assert st.dot_jitter == u.dot_jitter > 0 and st.led_gain == pytest.approx(0.8 * 1.3)
    assert st.principal_u * 64 == pytest.approx(32.8)
    assert PSEUDO.camera().name == "real" and Finger().camera().is_ideal
    assert PSEUDO.camera("randomized").name == "randomized"  # a camera asked for wins
    with pytest.raises(ConfigError, match="unit"):
        Finger(unit="prototype")
    with pytest.raises(DatasetError, match="unit"):
        Finger.recorded({**Finger().to_dict(), "unit": "prototype"})


def test_a_push_on_the_pseudo_real_finger_runs_its_membrane_and_records_its_unit():
    opts = TaskOptions(zone=3, finger={"unit": "pseudo_real"})
    assert opts.scene_config().membrane == PSEUDO.membrane_config()
    rec = opts.to_record()
    assert rec["finger_unit"] == "pseudo_real"
    assert TaskOptions.from_record(rec) == opts
    assert TaskOptions.from_dict({"finger": {"dots": "dense"}}, base=opts).finger == PSEUDO
    nominal, pseudo = PushTask(TaskOptions(zone=3)), PushTask(opts)
    assert pseudo.camera.name == "real" and pseudo.setup.attrs["finger"]["unit"] == "pseudo_real"
    # the membrane's springs in the compiled model are the unit's (0.75 x the design's)
    k0 = nominal.physics.model.jnt_stiffness.copy()
    k1 = pseudo.physics.model.jnt_stiffness
    changed = k0 != k1
    assert changed.any() and np.allclose(k1[changed] / k0[changed], 0.75)


def test_a_clm_set_on_the_pseudo_real_finger_records_it_and_presses_its_membrane(tmp_path):
    base = ["generate", "clm", "--locations", "2", "--spacing", "8", "--faces", "0"]
    base += ["--penetrations", "2", "--no-progress"]
    assert cli_main([*base, "--out", str(tmp_path / "nom")]) == 0
    assert cli_main([*base, "--out", str(tmp_path / "pr"), "--finger", "pseudo_real"]) == 0
    nom, pr = Dataset.open(tmp_path / "nom"), Dataset.open(tmp_path / "pr")
    assert "unit" not in nom.info["config"] and pr.info["config"]["unit"] == "pseudo_real"
    assert ClmConfig.from_json(pr.info["config"]).finger == PSEUDO
    a = nom.read_item(min(nom.done()))
    b = pr.read_item(min(pr.done()))
    assert b[1]["finger"]["unit"] == "pseudo_real"
    assert np.allclose(b[0]["membrane_stiffness"], 0.75 * a[0]["membrane_stiffness"])
    # the softer membrane gives way more to the same press: less force
    assert np.all(b[0]["force"] < a[0]["force"])
    assert not np.array_equal(a[0]["reference"], b[0]["reference"])


def test_the_marker_field_is_the_markers_motion_and_the_marker_clm_fits_and_reloads(tmp_path):
    from strawpush.models.marker_clm import (
        GRID,
        MarkerCLM,
        fit_marker_clm,
        flow_field,
        marker_features,
    )

    r = TactileRenderer(style=TactileStyle())
    ref = r.reference
    assert np.array_equal(marker_features(ref, ref), np.zeros((1, 2, GRID, GRID), np.float32))
    rest = np.array([[10.0, 10.0], [40.0, 50.0]])
    f = flow_field(rest, np.array([[1.0, -2.0], [0.0, 0.0]]))
    cell = (2, 2)  # (v, u) of the first marker's cell (4 px cells)
    assert f[0][cell] > 0.6 and f[1][cell] < -1.2 and abs(f[0][12, 10]) < 1e-6
    # a blob of motion whose row says the location: the fit learns it, the mean does not
    rng = np.random.default_rng(0)
    loc = rng.uniform(15.0, 60.0, 200)
    x = np.zeros((200, 2, GRID, GRID), np.float32)
    rows = np.clip(((loc - 12.0) / 50.0 * GRID).astype(int), 0, GRID - 1)
    x[np.arange(200), 1, rows, GRID // 2] = 1.0
    m = fit_marker_clm(x, loc, epochs=60, seed=1)
    err = np.abs(m.predict_features(x) - loc)
    assert np.mean(err) < 0.25 * np.mean(np.abs(loc - loc.mean()))
    back = MarkerCLM.load(m.save(tmp_path / "m.pt"))
    assert np.array_equal(back.predict_features(x), m.predict_features(x))
    with pytest.raises(DatasetError, match="marker CLM"):
        MarkerCLM.load(tmp_path / "nothing.pt")


def test_a_benchmark_trial_and_the_env_run_on_the_pseudo_real_finger():
    from strawpush.bench.experiments import Case, TrialSpec, run_trial
    from strawpush.bench.run import bench_config
    from strawpush.core.config import parse_set
    from strawpush.task.env import StemPushEnv

    cfg = bench_config(["open_loop"], parse_set(['scene.finger={"unit": "pseudo_real"}']))
    cfg = cfg.replace(trials=1)
    spec = TrialSpec(Case("I", "single", "linear", 3), "open_loop", 0)
    rec = run_trial(spec, cfg)
    assert rec["options"]["finger_unit"] == "pseudo_real" and rec["camera"]["name"] == "real"
    env = StemPushEnv(options={"finger": {"unit": "pseudo_real"}})
    env.reset(seed=0)
    assert env.task.options.finger == PSEUDO and env.task.camera.name == "real"
    env.close()


def test_a_push_sets_config_names_the_unit_only_off_the_design():
    from strawpush.collect.generate_push import GeneratorConfig

    nominal, pseudo = GeneratorConfig(), GeneratorConfig(finger=PSEUDO)
    assert "unit" not in nominal.to_json() and pseudo.to_json()["unit"] == "pseudo_real"
    assert Finger.recorded(pseudo.to_json()) == PSEUDO
