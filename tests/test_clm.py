"""The contact localisation model: shapes, learning, round trips, evaluation, bad input and the
shipped default weights."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from strawpush.cli import main
from strawpush.core.errors import ConfigError, DatasetError

torch = pytest.importorskip("torch")

from strawpush.control.perception import ContactEstimator  # noqa: E402
from strawpush.models import train as T  # noqa: E402
from strawpush.models.checkpoints import load_model  # noqa: E402
from strawpush.models.clm import CLMNet, predict_mm  # noqa: E402
from strawpush.models.clm_task import TARGET_MAE_MM, CLMTask  # noqa: E402
from strawpush.models.evaluate import evaluate_run  # noqa: E402
from strawpush.models.tasks import CLMConfig  # noqa: E402
from strawpush.models.weights import DEFAULT_CLM_WEIGHTS  # noqa: E402
from synthetic_data import make_clm, make_push  # noqa: E402

TINY = {"hidden": [64, 16], "batch": 16, "clm_repeat": 1, "noise_grey": 0.5, "patience": 0}


def quiet(_msg: str) -> None:
    pass


@pytest.fixture(scope="module")
def clm_dir(tmp_path_factory):
    # 128 synthetic samples: a bright row whose position is set by the location
    return make_clm(tmp_path_factory.mktemp("clm") / "clm", shards=(64, 64)).root


@pytest.fixture(scope="module")
def push_dir(tmp_path_factory):
    return make_push(tmp_path_factory.mktemp("clm") / "push").root


@pytest.fixture(scope="module")
def run(clm_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("clmrun") / "run"
    T.train(CLMTask(), [clm_dir], out, {**TINY, "epochs": 4}, threads=1, progress=False, log=quiet)
    return out


def test_shapes_and_defaults():
    m = CLMNet()
    assert sum(p.numel() for p in m.parameters()) == 2_115_505  # authors' sizes
    assert [type(x).__name__ for x in m.features] == ["Conv2d", "ReLU", "MaxPool2d"] * 2
    assert m.head[1].in_features == 4096
    x = torch.zeros(5, 3, 64, 64)
    assert m(x).shape == (5,)
    mm = predict_mm(m, x)
    assert mm.shape == (5,) and predict_mm(m, x[0]).shape == ()
    with pytest.raises(ConfigError, match=r"\(N, 3, 64, 64\)"):
        predict_mm(m, torch.zeros(2, 3, 32, 32))
    # label -> mm over the membrane 12..62 mm
    assert float(m.to_mm(torch.tensor(0.0))) == pytest.approx(12.0)
    assert float(m.to_mm(torch.tensor(1.0))) == pytest.approx(62.0)
    cfg = CLMConfig().to_dict()
    assert cfg["x_base_mm"] == pytest.approx(12.0) and cfg["x_tip_mm"] == pytest.approx(62.0)


def test_clm_learns(run, clm_dir):
    task = CLMTask()
    cfg = json.loads((run / "config.json").read_text())
    torch.manual_seed(cfg["seed"])
    fresh = task.build_model(cfg).eval()
    _, val = task.datasets([clm_dir], cfg)
    with torch.no_grad():
        b = torch.utils.data.default_collate([val[i] for i in range(len(val))])
        initial = float(task.loss(fresh, b, cfg)[0])
    h = json.loads((run / "history.json").read_text())["epochs"]
    assert len(h) == 4
    assert h[-1]["val_loss"] < 0.5 * initial
    assert min(e["val_loss"] for e in h) < h[0]["val_loss"]


def test_checkpoint_round_trip(run, clm_dir):
    model, _, _, cfg = load_model("clm", run)
    assert not model.training and cfg["hidden"] == [64, 16]
    ck = torch.load(run / "best.pt", weights_only=True)
    again = CLMTask().build_model(ck["config"])
    again.load_state_dict(ck["state_dict"])
    again.eval()
    x = torch.randn(4, 3, 64, 64) * 0.1
    assert torch.equal(predict_mm(model, x), predict_mm(again, x))
    # the one runtime outside training (ONNX Runtime): the same numbers from uint8 images
    est = ContactEstimator(run)
    rng = np.random.default_rng(0)
    ref = rng.integers(0, 200, (64, 64, 3), dtype=np.uint8)
    img = ref.copy()
    img[20] = 255
    d = torch.from_numpy(((img.astype(np.float32) - ref) / 255.0).transpose(2, 0, 1).copy())
    v = est.locate_mm(img, ref)
    assert v.shape == (1,)
    assert v[0] == pytest.approx(float(predict_mm(model, d)), abs=1e-4)
    many = est.locate_mm(np.stack([img, ref]), ref)
    assert many.shape == (2,) and many[0] == pytest.approx(v[0], abs=1e-5)
    est.set_reference(ref)  # the reference a controller sets once
    assert est.locate_mm(img)[0] == pytest.approx(v[0], abs=1e-6)


def test_predictor_rejects_bad_input(run):
    est = ContactEstimator(run)
    ref = np.zeros((64, 64, 3), np.uint8)
    bad = np.zeros((64, 64, 3), np.float32)
    bad[3, 3, 1] = np.nan
    with pytest.raises(ConfigError, match="tactile images must be uint8"):
        est.locate_mm(bad, ref)
    with pytest.raises(ConfigError, match="reference images must be uint8"):
        est.locate_mm(ref, bad)
    with pytest.raises(ConfigError, match="3 reference images for 2 images"):
        est.locate_mm(np.stack([ref, ref]), np.stack([ref] * 3))
    with pytest.raises(ConfigError, match=r"must be uint8 \(64, 64, 3\)"):
        est.locate_mm(np.zeros((32, 32, 3), np.uint8), np.zeros((32, 32, 3), np.uint8))


def test_evaluate_writes_json_and_png(run, clm_dir, push_dir, tmp_path):
    js, plots = tmp_path / "e.json", tmp_path / "plots"
    rc = main(
        [
            "evaluate",
            "clm",
            str(run),
            "--data",
            str(clm_dir),
            str(push_dir),
            "--json",
            str(js),
            "--out",
            str(plots),
        ]
    )
    assert rc == 0
    f = json.loads(js.read_text())
    assert set(f["overall"]["zones"]) == {"1", "2", "3"}
    for d in (clm_dir, push_dir):
        block = f["datasets"][str(d)]
        assert block["n"] > 0
        assert sum(z["n"] for z in block["zones"].values()) == block["n"]
    z = [v for v in f["overall"]["zones"].values() if v["n"]]
    assert z and all({"mae_mm", "max_mm", "baseline_mae_mm"} <= set(v) for v in z)
    assert f["overall"]["max_mm"] >= f["overall"]["mae_mm"] > 0
    assert isinstance(f["overall"]["meets_target"], bool)
    assert f["meets_target"] == all(
        f["datasets"][str(d)]["meets_target"] for d in (clm_dir, push_dir)
    )
    png = plots / "clm_scatter.png"
    assert png.is_file() and png.read_bytes()[:4] == b"\x89PNG"


def test_evaluate_refuses_mismatched_data(run, clm_dir, tmp_path):
    bad = tmp_path / "small"
    shutil.copytree(clm_dir, bad)
    info = json.loads((bad / "meta" / "info.json").read_text())
    info["keys"]["tactile"]["shape"] = [32, 32, 3]
    (bad / "meta" / "info.json").write_text(json.dumps(info))
    # refused when the dataset is opened: its schema does not match what strawpush writes
    with pytest.raises(DatasetError, match=r"key 'tactile' is declared as shape \[32, 32, 3\]"):
        evaluate_run("clm", run, [bad])
    with pytest.raises(DatasetError, match="not a strawpush dataset"):
        evaluate_run("clm", run, [tmp_path])
    # a CLM configured for other images than the data's
    with pytest.raises(DatasetError, match=r"images are \(64, 64, 3\), the CLM takes \(32, 32"):
        CLMTask().check_data([clm_dir], {"image_shape": [32, 32, 3]})


def test_figures_per_zone():
    true = np.array([20.0, 25.0, 37.0, 50.0, 55.0])
    pred = true + np.array([1.0, -1.0, 0.5, 3.0, 0.0])
    f = CLMTask.figures(pred, true, baseline_mm=37.0)
    assert f["mae_mm"] == pytest.approx(1.1) and f["max_mm"] == pytest.approx(3.0)
    assert f["zones"]["2"]["n"] == 2 and f["zones"]["2"]["mae_mm"] == pytest.approx(1.0)
    assert f["zones"]["3"]["mae_mm"] == pytest.approx(0.5)
    assert f["zones"]["1"]["mae_mm"] == pytest.approx(1.5)
    assert f["meets_target"] is False


@pytest.mark.parametrize(("worst_mm", "met"), [(0.45, True), (0.5, True), (0.55, False)])
def test_the_target_is_half_a_millimetre_in_every_zone(worst_mm, met):
    assert TARGET_MAE_MM == 0.5
    true = np.array([20.0, 25.0, 37.0, 50.0, 55.0])  # zones 2, 2, 3, 1, 1
    pred = true + np.array([0.3, -0.3, worst_mm, 0.4, -0.4])  # the centre zone's error varies
    f = CLMTask.figures(pred, true, baseline_mm=37.0)
    assert f["zones"]["3"]["mae_mm"] == pytest.approx(worst_mm)
    assert f["meets_target"] is met


# ------------------------------------------------------------------------------------------------
# the shipped default
# ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fresh_calibration(tmp_path_factory):
    """A freshly simulated calibration set at locations the default set does not have
    (19, 28, 37, 46, 55 mm; the training set has 14.5 .. 59.5 mm every 5 mm)."""
    out = tmp_path_factory.mktemp("fresh") / "clm"
    rc = main(
        [
            "generate",
            "clm",
            "--out",
            str(out),
            "--locations",
            "5",
            "--spacing",
            "9",
            "--faces",
            "0",
            "30",
            "--penetrations",
            "1.5",
            "2.5",
            "--seed",
            "11",
            "--no-progress",
        ]
    )
    assert rc == 0
    return out


def test_shipped_weights_beat_the_constant_baseline(fresh_calibration):
    path = DEFAULT_CLM_WEIGHTS
    assert path.is_file() and path.stat().st_size < 5_000_000
    meta = json.loads(path.with_suffix(".json").read_text())
    assert "command" in meta and "metrics" in meta
    est = ContactEstimator()
    assert est.source == DEFAULT_CLM_WEIGHTS.name or est.source.endswith(DEFAULT_CLM_WEIGHTS.name)
    from strawpush.data import Dataset

    ds = Dataset.open(fresh_calibration)
    img, ref, loc = [], [], []
    for _, a, _ in ds.iter_items():
        img.append(a["tactile"])
        ref.append(a["reference"])
        loc.append(a["location_mm"])
    img, ref, loc = np.concatenate(img), np.concatenate(ref), np.concatenate(loc)
    assert len(loc) >= 15
    mm = est.locate_mm(img, ref)
    mae = float(np.mean(np.abs(mm - loc)))
    baseline = float(np.mean(np.abs(meta["baseline_mm"] - loc)))
    assert mae < 0.25 * baseline, (mae, baseline)
    assert mae < 2.5
