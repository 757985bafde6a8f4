"""The finger of a dataset: ``--membrane``, ``--dots``, ``--renderer`` of ``generate push|clm``
(and ``record``) and ``TaskOptions(finger=Finger(...))``: the new finger (shear + dense) by
default, recorded always, effective, checked; a dataset made before the finger was recorded
is the old finger's (pins + pins) and resumes only on it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from strawpush.bench.experiments import BenchConfig
from strawpush.bench.run import bench_config
from strawpush.cli import main as cli_main
from strawpush.collect import generate_clm as G
from strawpush.collect.clm_plan import ClmConfig
from strawpush.collect.clm_rig import CalibrationRig
from strawpush.collect.generate_push import GeneratorConfig, make_episode
from strawpush.core.config import parse_set
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data.itemfile import name_index
from strawpush.data.store import Dataset
from strawpush.scene.config import MembraneConfig
from strawpush.sim.tactile import TactileRenderer, TactileStyle
from strawpush.task.finger import Finger
from strawpush.task.push import PushTask, TaskOptions

OLD = ["--membrane", "pins", "--dots", "pins"]
NEW_FINGER = {"membrane": "shear", "dots": "dense", "renderer": "analytic"}
OLD_FINGER = {"membrane": "pins", "dots": "pins", "renderer": "analytic"}
CLM_SMALL = [
    "--locations", "2", "--spacing", "10", "--faces", "0",
    "--penetrations", "2", "--samples-per-shard", "4", "--no-progress",
]  # fmt: skip


def _config(out) -> dict:
    return json.loads((out / "meta" / "info.json").read_text())["config"]


def _items(out) -> list[tuple[dict, dict]]:
    return [(arrays, meta) for _, arrays, meta in Dataset.open(out).iter_items()]


def _push(out, *extra: str, episodes: int = 1) -> int:
    argv = ["generate", "push", "--out", str(out), "--episodes", str(episodes), "--no-progress"]
    return cli_main([*argv, *extra])


def _clm(out, *extra: str) -> int:
    return cli_main(["generate", "clm", "--out", str(out), *CLM_SMALL, *extra])


def _as_legacy(made, out, kind: str, items: bool = True) -> None:
    """``made`` (on the old finger) rewritten as strawpush wrote it before the finger was
    recorded: no finger keys in the config, no ``finger`` (nor image options) in the items."""
    src = Dataset.open(made)
    config = {k: v for k, v in src.info["config"].items() if k not in OLD_FINGER}
    ds = Dataset.create(out, kind, config, fps=src.info["fps"])
    for path, arrays, meta in src.iter_items() if items else ():
        meta.pop("finger")
        for k in ("tactile_style", "tactile_renderer"):
            meta.get("options", {}).pop(k, None)
        ds.write_item(name_index(path), arrays, meta)


@pytest.fixture(scope="module")
def push_sets(tmp_path_factory):
    root = tmp_path_factory.mktemp("push")
    assert _push(root / "old", *OLD) == 0
    assert _push(root / "new") == 0
    return root / "old", root / "new"


@pytest.fixture(scope="module")
def clm_sets(tmp_path_factory):
    root = tmp_path_factory.mktemp("clm")
    assert _clm(root / "old", *OLD) == 0
    assert _clm(root / "new") == 0
    return root / "old", root / "new"


def test_the_defaults_are_the_new_finger():
    assert Finger().to_dict() == NEW_FINGER
    opts = TaskOptions()
    assert opts.finger == Finger() and opts.scene_config().membrane == MembraneConfig()
    assert MembraneConfig().model == "shear" and MembraneConfig().friction == 0.3
    for cfg in (GeneratorConfig(), ClmConfig()):
        assert cfg.finger == Finger()
    assert CalibrationRig().membrane_model == "shear"


def test_a_default_push_set_is_on_the_new_finger_and_records_it(push_sets):
    old, new = push_sets
    cfg = _config(new)
    assert {k: cfg[k] for k in NEW_FINGER} == NEW_FINGER == Finger.recorded(cfg).to_dict()
    (a_new, m_new), (a_old, _) = _items(new)[0], _items(old)[0]
    assert m_new["finger"] == NEW_FINGER
    assert m_new["options"]["membrane_model"] == "shear"
    assert m_new["options"]["tactile_style"] == "dense"
    assert m_new["options"]["tactile_renderer"] == "analytic"
    assert not np.array_equal(a_new["tactile"][0], a_old["tactile"][0])  # another dot pattern
    assert cli_main(["dataset", "validate", str(new)]) == 0


def test_the_old_finger_is_recorded_explicitly_too(push_sets, clm_sets):
    for out in (push_sets[0], clm_sets[0]):
        assert {k: _config(out)[k] for k in OLD_FINGER} == OLD_FINGER
        for _, meta in _items(out):
            assert meta["finger"] == OLD_FINGER
    _, meta = _items(push_sets[0])[0]
    assert meta["options"]["membrane_model"] == "pins"
    assert meta["options"]["tactile_style"] == "pins"


def test_a_record_without_the_finger_is_refused_saying_regenerate():
    with pytest.raises(DatasetError, match=r"dots, renderer missing.*regenerate"):
        Finger.recorded({"membrane": "pins", "seed": 3}, "old.json")
    with pytest.raises(DatasetError, match=r"old.json: finger.dots must be one of"):
        Finger.recorded({**OLD_FINGER, "dots": "zebra"}, "old.json")
    old = {k: v for k, v in ClmConfig().to_json().items() if k not in OLD_FINGER}
    with pytest.raises(ConfigError, match=r"unknown key\(s\) clm.bogus"):
        ClmConfig.from_json({**old, "bogus": 1})
    assert ClmConfig.from_json(ClmConfig().to_json()) == ClmConfig()


@pytest.mark.parametrize("kind", ["push", "clm"])
def test_a_set_made_before_the_finger_was_recorded_is_refused(
    push_sets, clm_sets, tmp_path, capsys, kind
):
    made = (push_sets if kind == "push" else clm_sets)[0]
    old = tmp_path / f"old_{kind}"
    _as_legacy(made, old, kind, items=kind == "push")
    # resuming it, on either finger, is refused, saying why and what to do; nothing is written
    for extra in ((), OLD):
        assert (_push(old, *extra, episodes=2) if kind == "push" else _clm(old, *extra)) == 2
        err = capsys.readouterr().err
        assert "different config" in err and "does not record" in err and "regenerate" in err
    assert len(Dataset.open(old).done()) == (1 if kind == "push" else 0)
    # nor can a model learn from it: the trainer's record of its data refuses it
    from strawpush.models.trained_on import training_conditions

    with pytest.raises(DatasetError, match=r"does not record its finger.*regenerate"):
        training_conditions([old])


def test_changed_finger_options_are_refused_on_resume(push_sets, clm_sets, capsys):
    old, new = push_sets
    for argv in (
        (old, "--dots", "dense"),
        (old,),  # the defaults are the new finger now
        (new, "--membrane", "pins"),
        (new, *OLD),
    ):
        assert _push(*argv) == 2
        assert "different config" in capsys.readouterr().err
    assert _clm(clm_sets[0]) == 2
    assert "different config" in capsys.readouterr().err
    assert _clm(clm_sets[1], "--dots", "pins") == 2
    assert "different config" in capsys.readouterr().err


def test_clm_set_on_the_new_finger_records_it_and_its_images_differ(clm_sets):
    old, new = clm_sets
    assert {k: _config(new)[k] for k in NEW_FINGER} == NEW_FINGER
    (a_new, m_new), (a_old, _) = _items(new)[0], _items(old)[0]
    assert m_new["finger"] == NEW_FINGER
    assert not np.array_equal(a_new["reference"][0], a_old["reference"][0])
    assert (a_new["tactile"] != a_new["reference"]).any()  # the shell's markers moved
    np.testing.assert_allclose(a_new["location_mm"], a_old["location_mm"], atol=1.0)
    assert (a_new["force"] > 0).all()


def test_a_sim_recording_records_its_finger_and_one_without_it_is_refused(tmp_path, capsys):
    def rec(out, *extra: str) -> int:
        argv = [
            "record",
            "--out",
            str(out),
            "--episodes",
            "1",
            "--duration",
            "0.5",
            "--no-progress",
        ]
        return cli_main([*argv, *extra])

    assert rec(tmp_path / "new") == 0 and rec(tmp_path / "old", *OLD) == 0
    cfg = _config(tmp_path / "new")
    assert Finger.recorded(cfg).to_dict() == NEW_FINGER and set(NEW_FINGER) <= set(cfg)
    ((a_new, meta),), ((a_old, _),) = _items(tmp_path / "new"), _items(tmp_path / "old")
    assert meta["finger"] == NEW_FINGER and meta["options"]["tactile_style"] == "dense"
    assert not np.array_equal(a_new["tactile"][0], a_old["tactile"][0])
    legacy = tmp_path / "legacy"
    _as_legacy(tmp_path / "old", legacy, "push", items=False)
    assert rec(legacy, *OLD) == 2
    err = capsys.readouterr().err
    assert "it does not record dots, membrane" in err and "regenerate" in err
    assert not Dataset.open(legacy).done()


@pytest.mark.parametrize("cmd", ["push", "clm"])
@pytest.mark.parametrize(
    ("flag", "allowed"),
    [
        ("--membrane", "pins, shear"),
        ("--dots", "pins, dense"),
        ("--renderer", "analytic, offscreen"),
    ],
)
def test_an_unknown_choice_is_a_one_line_error(tmp_path, capsys, cmd, flag, allowed):
    out = tmp_path / "bad"
    run = _push if cmd == "push" else _clm
    assert run(out, flag, "zebra") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and allowed in err and flag in err and "zebra" in err
    assert not out.exists()  # refused before anything is created


def test_task_options_build_the_chosen_sensor():
    task = PushTask(TaskOptions())  # the default: the dense dots on the shell
    assert isinstance(task.sensor.renderer, TactileRenderer)
    assert task.sensor.renderer.style == TactileStyle()
    assert task.sensor.renderer.n_dots == 144 and task.physics.membrane_model == "shear"
    old = PushTask(TaskOptions(finger=Finger(dots="pins", membrane="pins")))
    assert old.sensor.renderer.style == TactileStyle.pins() and old.physics.membrane_model == "pins"
    assert not np.array_equal(old.sensor.reference(), task.sensor.reference())
    for key in ("dots", "renderer"):
        with pytest.raises(ConfigError, match=rf"finger\.{key} must be one of") as e:
            TaskOptions.from_dict({"finger": {key: "zebra"}})
        assert e.value.param == key
    # the keys given are over the base's finger
    base = TaskOptions(finger=Finger(membrane="pins"))
    assert TaskOptions.from_dict({"finger": {"dots": "pins"}}, base).finger == Finger(
        "pins", "pins"
    )


def test_bench_takes_the_finger_as_a_scene_setting():
    dense = {"finger": {"dots": "dense"}}
    assert BenchConfig(scene=dense).scene == dense
    cfg = bench_config(["open_loop"], parse_set(['scene.finger={"dots": "dense"}']))
    assert cfg.scene == dense and cfg.controllers == {"open_loop": {}}
    with pytest.raises(ConfigError, match=r"finger\.renderer must be one of analytic, offscreen"):
        BenchConfig(scene={"finger": {"renderer": "zebra"}})


def test_a_bench_folder_records_its_finger_and_refuses_another(tmp_path):
    import hashlib

    from strawpush.bench.run import _config_id, run_bench

    kw = {"tables": ["I"], "zones": [3], "progress": False, "quiet": True, "plots": False}
    pins = {"finger": {"membrane": "pins", "dots": "pins"}}
    old = BenchConfig(controllers={"open_loop": {}}, trials=1, scene=pins)
    new = BenchConfig(controllers={"open_loop": {}}, trials=1)
    res = run_bench(tmp_path / "old", old, **kw)
    assert res["config"]["finger"] == OLD_FINGER
    assert res["trials"][0]["options"]["tactile_style"] == "pins"
    with pytest.raises(DatasetError, match="finger"):
        run_bench(tmp_path / "old", new, **kw)
    assert run_bench(tmp_path / "new", new, **kw)["config"]["finger"] == NEW_FINGER
    # every finger is part of the folder's hash, the old one too
    for cfg in (old, new):
        ident = _config_id(cfg)
        d = {k: v for k, v in ident["config"].items() if k not in ("finger", "controllers")}
        without = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
        assert without != ident["hash"]


def test_noisy_episode_keeps_the_chosen_dots():
    cfg = GeneratorConfig(seed=1, finger=Finger(dots="pins"), noise_std=2.0, randomize_scene=False)
    arrays, attrs = make_episode(cfg, 0)
    assert attrs["finger"] == {**NEW_FINGER, "dots": "pins"}
    assert arrays["tactile"].shape[1:] == (64, 64, 3)
    first = arrays["tactile"][0].astype(float)  # before the contact: the noisy reference
    pins, dense = TactileRenderer(style=TactileStyle.pins()).reference, TactileRenderer().reference
    assert np.abs(first - pins).mean() < 3.0 < np.abs(first - dense).mean()


def test_the_shell_rig_keeps_the_70_markers():
    assert (
        CalibrationRig().n_pins
        == 70
        == CalibrationRig(membrane=MembraneConfig(model="pins")).n_pins
    )


def test_offscreen_renderer_makes_a_clm_set(tmp_path):
    cfg = ClmConfig(
        locations=2,
        spacing_mm=10.0,
        faces_deg=(0.0,),
        penetrations_mm=(2.0,),
        finger=Finger(renderer="offscreen"),
    )
    try:
        s = G.generate(cfg, tmp_path / "gl", progress_bar=False)
    except ConfigError as e:
        if "needs an offscreen OpenGL context" not in str(e):
            raise
        pytest.skip(str(e))
    assert s["samples_total"] == 2
    assert _config(tmp_path / "gl")["renderer"] == "offscreen"
