"""d-FPC's predictors behind one interface (control.predictors) and the learned location
predictor (models.locpred): training, the weights door, the setting."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from strawpush.control import ControlContext, ControlObservation, run_push
from strawpush.control.base import OpenLoop
from strawpush.control.dfpc import DFPCConfig, DFPCController, dfpc_rate
from strawpush.control.perception import ContactEstimator
from strawpush.control.predictors import CopyLast, LocationPredictor, Predictor, TFMPredictor
from strawpush.control.registry import make_controller
from strawpush.core.errors import ConfigError
from strawpush.models.checkpoints import load_model
from strawpush.models.locpred import LocPredNet, LocPredTask, features, numpy_mlp
from strawpush.models.train import train
from strawpush.task.push import PushTask, TaskOptions
from synthetic_data import make_push


@pytest.fixture(scope="module")
def estimator():
    return ContactEstimator()


@pytest.fixture(scope="module")
def push():
    t = PushTask(TaskOptions(zone=2, duration=1.0, distance=0.03))
    return t, run_push(t.setup, OpenLoop(), keep_images=True)


def _replay(ctrl, t, log):
    ctrl.reset(ControlContext(log.reference_image, t.trajectory))
    out = []
    for k in range(log.n_steps):
        obs = ControlObservation(k, log.tactile[k], log.ee_pose[k], log.planned_pose[k])
        out.append((ctrl.act(obs), ctrl.tracker.estimate, ctrl.last_prediction_mm.copy()))
    return out


def test_copy_last_predicts_the_current_reading():
    p = CopyLast(4)
    p.reset(None, None)  # type: ignore[arg-type]
    p.observe(None, np.zeros(6), float("nan"))  # type: ignore[arg-type]
    assert not p.ready
    for s in (40.0, 41.5):
        p.observe(None, np.zeros(6), s)  # type: ignore[arg-type]
    assert p.ready and p.predict_mm(np.zeros((4, 6))).tolist() == [41.5] * 4


def test_dfpc_with_copy_last_acts_on_the_current_reading(estimator, push):
    """copy_last through d-FPC: every prediction is the frame's own CLM reading, so the rate is
    the d-FPC law on e_i = e_0 (the de_i vanish)."""
    t, log = push
    cfg = DFPCConfig(predictor="copy_last")
    ctrl = make_controller("dfpc", clm=estimator, predictor="copy_last")
    assert isinstance(ctrl.predictor, CopyLast)
    steps = [s for s in _replay(ctrl, t, log) if np.isfinite(s[2]).all()]
    assert len(steps) > 20
    ref = ctrl.tracker.reference_mm
    for a, s0, pred in steps:
        assert pred.tolist() == [s0] * 10
        e0 = (ref - s0) / 50.0
        assert a == dfpc_rate(cfg, np.full(10, e0), e0)
    assert max(abs(a) for a, _, _ in steps) > 0.01


def test_tfm_is_the_default_and_what_dfpc_ran(estimator, push):
    """The default predictor is the TFM + CLM step; a TFMPredictor given by hand acts the same,
    step for step, and its fused graph call reads the frame as the CLM does."""
    t, log = push
    assert DFPCConfig().predictor == "tfm"
    a = make_controller("dfpc", clm=estimator)
    assert isinstance(a.predictor, TFMPredictor) and a.tfm.source == "tfm_default.pt"
    b = DFPCController(DFPCConfig(), clm=estimator, predictor=TFMPredictor(10, None, estimator))
    ra, rb = _replay(a, t, log), _replay(b, t, log)
    assert [x[0] for x in ra] == [x[0] for x in rb]
    assert any(x[0] != 0 for x in ra)
    assert np.isfinite(ra[-1][2][a._read]).all()


def test_bad_predictor_values_name_the_key(estimator):
    with pytest.raises(ConfigError) as e:
        make_controller("dfpc", clm=estimator, predictor="kalman")
    assert str(e.value).startswith(
        "dfpc: unknown dfpc.predictor 'kalman'; available: tfm, copy_last, location, "
        "oracle, oracle_frames, a module:Class path, or an entry point of 'strawpush.predictors'"
    )
    assert e.value.param == "settings"
    with pytest.raises(ConfigError, match="'os:path' is a module, not a Predictor subclass"):
        DFPCConfig(predictor="os:path")
    with pytest.raises(ConfigError, match="'no_such_mod:X' cannot be imported"):
        DFPCConfig(predictor="no_such_mod:X")
    with pytest.raises(ConfigError, match="predicts 4 frames, d-FPC's horizon is 10"):
        DFPCController(DFPCConfig(), clm=estimator, predictor=CopyLast(4))


def test_a_users_predictor_plugs_in(estimator, push):
    class Ahead(Predictor):
        """The reading plus 1 mm at every step."""

        def reset(self, context, estimator):
            self.s = float("nan")

        def observe(self, image, ee_pose, reading_mm):
            self.s = reading_mm

        @property
        def ready(self):
            return bool(np.isfinite(self.s))

        def predict_mm(self, plan):
            return np.full(self.horizon, self.s + 1.0)

    t, log = push
    cfg = DFPCConfig()
    ctrl = DFPCController(cfg, clm=estimator, predictor=Ahead(10))
    steps = [s for s in _replay(ctrl, t, log) if np.isfinite(s[2]).all()]
    ref = ctrl.tracker.reference_mm
    for a, s0, _ in steps:
        e0 = (ref - s0) / 50.0
        assert a == pytest.approx(dfpc_rate(cfg, np.full(10, e0 - 1.0 / 50.0), e0))


@pytest.fixture(scope="module")
def locpred_run(tmp_path_factory):
    """A location predictor trained on the tiny synthetic push set (its history and run)."""
    root = tmp_path_factory.mktemp("locpred")
    ds = make_push(root / "push")
    cfg = {"epochs": 25, "batch": 32, "hidden": [16], "fractions": [0.5, 0.25, 0.25]}
    cfg |= {"patience": 0, "lr": 3e-3, "lr_schedule": "constant"}
    train(LocPredTask(), [ds.root], root / "run", cfg, progress=False, log=lambda s: None)
    return json.loads((root / "run" / "history.json").read_text()), root / "run"


def test_locpred_training_lowers_its_error(locpred_run):
    hist, _ = locpred_run
    ep = hist["epochs"]
    first, last = ep[0]["train"]["loss"], ep[-1]["train"]["loss"]
    assert last < 0.5 * first, (first, last)
    assert last < ep[-1]["train"]["mae_copy_last"]  # it beats holding the newest reading


def test_locpred_loads_through_the_weights_door_and_runs_in_dfpc(locpred_run, estimator, push):
    _, run = locpred_run
    m = load_model("locpred", run)
    assert isinstance(m.net, LocPredNet) and m.trained_on is not None
    g = np.random.default_rng(0)
    x = features(40 + g.normal(size=5), g.normal(size=(5, 6)) * 0.01, g.normal(size=(10, 6)) * 0.01)
    with torch.no_grad():
        want = m.net(torch.tensor(x, dtype=torch.float32)).numpy()
    assert np.allclose(numpy_mlp(m.net)(x), want, atol=1e-4)  # the numpy step is the net
    t, log = push
    ctrl = make_controller("dfpc", clm=estimator, predictor="location", locpred=str(run))
    assert isinstance(ctrl.predictor, LocationPredictor)
    steps = [s for s in _replay(ctrl, t, log) if np.isfinite(s[2]).all()]
    assert len(steps) > 20 and all(np.isfinite(a) for a, _, _ in steps)
    shipped = make_controller("dfpc", clm=estimator, predictor="location").predictor
    assert shipped.source == "locpred_default.pt"  # the shipped weights, through the same door
    assert load_model("locpred", None).trained_on["delay_profile"] == "lab"
    with pytest.raises(ConfigError, match="predicts 10 frames, d-FPC's horizon is 6"):
        make_controller("dfpc", clm=estimator, predictor="location", locpred=str(run),
                        horizon=6, kp=[1.0] * 6, kd=[0.0] * 6)  # fmt: skip
