"""The ONNX Runtime d-FPC step: the same numbers as the PyTorch path, and clear refusals."""

import numpy as np
import pytest
import torch

from strawpush.control import ControlContext, ControlObservation, run_push
from strawpush.control.dfpc import DFPCConfig, DFPCController
from strawpush.control.open_loop import OpenLoop
from strawpush.control.perception import ContactEstimator
from strawpush.core.errors import ConfigError
from strawpush.models.clm import CLMNet
from strawpush.models.fast_step import OnnxDFPCStep
from strawpush.models.tfm import TFM
from strawpush.models.tfm_predictor import TFMPredictor
from strawpush.task.push import PushTask, TaskOptions

TINY = {"enc_channels": (4, 8), "hidden": (8,), "dec_channels": (8, 4)}


def _tiny(context=4, horizon=5, hidden=(8,)):
    torch.manual_seed(0)
    m = TFM(context=context, horizon=horizon, **{**TINY, "hidden": hidden})
    with torch.no_grad():  # make the zero-initialised output paths count
        m.out.weight.normal_(0, 0.2)
        m.gain.weight.normal_(0, 0.2)
        m.feedback.bias.normal_(0, 0.3)
    m.set_stats(np.zeros(6), np.ones(6), np.full(6, 0.01))
    return m.eval()


def _clm():
    torch.manual_seed(1)
    return CLMNet(hidden=(32, 8)).eval()


def _frames(n, seed=0):
    g = np.random.default_rng(seed)
    ref = g.integers(0, 256, (64, 64, 3), dtype=np.uint8)
    walk = np.cumsum(g.integers(-3, 4, (n, 64, 64, 3)), axis=0)
    frames = np.clip(ref.astype(int) + walk, 0, 255).astype(np.uint8)
    poses = np.cumsum(g.normal(0, 0.01, (n + 20, 6)), axis=0)
    return ref, frames, poses


def test_onnx_step_equals_the_torch_predictor_and_estimator():
    m, clm = _tiny(), _clm()
    ref, frames, poses = _frames(14)
    read = [1, 3, 4]
    torch_pred, onnx_pred = TFMPredictor(m), TFMPredictor(m)
    est = ContactEstimator(clm)
    est.set_reference(ref)
    step = OnnxDFPCStep(onnx_pred, clm, read)
    with pytest.raises(ConfigError, match="set_reference"):
        step.step(frames[0], poses[0], poses[1:6])
    step.set_reference(ref)
    for k in range(3):
        torch_pred.observe(frames[k], poses[k])
        onnx_pred.observe(frames[k], poses[k])
    worst, spread = 0.0, []
    for k in range(3, 14):
        plan = poses[k + 1 : k + 6]
        torch_pred.observe(frames[k], poses[k])
        with torch.inference_mode():
            want = est.locate_frames_mm(
                torch.cat([torch_pred._x[-1], torch_pred.predict(plan, steps=read)])
            ).numpy()
        got = step.step(frames[k], poses[k], plan)
        assert got.shape == (1 + len(read),)
        worst = max(worst, float(np.abs(got - want).max()))
        spread.append(got)
    assert worst < 1e-3, worst
    assert np.ptp(np.array(spread)) > 1e-3  # the readings change with the frames
    # the ONNX step kept the predictor's cache as observe() would: both predict the same
    plan = poses[15:20]
    torch.testing.assert_close(onnx_pred.predict(plan), torch_pred.predict(plan), atol=1e-5, rtol=0)


def test_onnx_step_refusals():
    clm = _clm()
    with pytest.raises(ConfigError, match="more than one ConvLSTM cell"):
        OnnxDFPCStep(TFMPredictor(_tiny(hidden=(8, 8))), clm, [0])
    with pytest.raises(ConfigError, match="context"):
        OnnxDFPCStep(TFMPredictor(_tiny(context=2)), clm, [0])
    with pytest.raises(ConfigError, match="read"):
        OnnxDFPCStep(TFMPredictor(_tiny()), clm, [5])
    with pytest.raises(ConfigError, match="backend must be one of"):
        DFPCConfig(backend="tensorrt")
    with pytest.raises(ConfigError, match="cannot run: the TFM has more than one"):
        DFPCController(
            DFPCConfig(horizon=5, kp_sum=1.0, kd_sum=0.1, backend="onnxruntime"),
            tfm=_tiny(hidden=(8, 8)),
        )
    step = OnnxDFPCStep(TFMPredictor(_tiny()), clm, [0])
    step.set_reference(np.zeros((64, 64, 3), np.uint8))
    with pytest.raises(ConfigError, match="frames observed"):
        step.step(np.zeros((64, 64, 3), np.uint8), np.zeros(6), np.zeros((5, 6)))


def test_dfpc_acts_the_same_on_both_backends():
    """The shipped models on a recorded push: the same wrist rates from torch and ONNX Runtime."""
    t = PushTask(TaskOptions(zone=3, duration=1.0, distance=0.03))
    log = run_push(t.setup, OpenLoop(), keep_images=True)
    ctrls = {b: DFPCController(DFPCConfig(backend=b)) for b in ("torch", "onnxruntime")}
    for b, c in ctrls.items():
        assert c.backend == b and c.estimator.backend == b
    ctx = ControlContext(log.reference_image, t.trajectory)
    acts = {}
    for b, c in ctrls.items():
        c.reset(ctx)
        acts[b] = np.array(
            [
                c.act(ControlObservation(k, log.tactile[k], log.ee_pose[k], log.planned_pose[k]))
                for k in range(log.n_steps)
            ]
        )
    assert np.abs(acts["torch"]).max() > 0.01  # it acted
    np.testing.assert_allclose(acts["onnxruntime"], acts["torch"], atol=1e-4, rtol=0)


def test_auto_backend_falls_back_to_torch_without_onnxruntime(monkeypatch):
    from strawpush.models import fast_step

    monkeypatch.setattr(fast_step, "onnxruntime_available", lambda: False)
    clm = _clm()
    d = DFPCController(DFPCConfig(horizon=5, kp_sum=1.0, kd_sum=0.1), tfm=_tiny(), clm=clm)
    assert d.backend == "torch" and d.estimator.backend == "torch"
    with pytest.raises(ConfigError, match="onnxruntime"):
        DFPCController(
            DFPCConfig(horizon=5, kp_sum=1.0, kd_sum=0.1, backend="onnxruntime"), tfm=_tiny()
        )
    with pytest.raises(ConfigError, match="onnxruntime"):
        ContactEstimator(clm, backend="onnxruntime")


def test_a_failed_export_falls_back_with_a_warning(monkeypatch):
    from strawpush.models import fast_step

    def broken(*a, **k):
        raise RuntimeError("exporter exploded")

    monkeypatch.setattr(fast_step, "onnx_session", broken)
    cfg = {"horizon": 5, "kp_sum": 1.0, "kd_sum": 0.1}
    with pytest.warns(RuntimeWarning, match="exporter exploded"):
        d = DFPCController(DFPCConfig(**cfg), tfm=_tiny(), clm=_clm())
    assert d.backend == "torch" and d.estimator.backend == "torch"
    with pytest.raises(ConfigError, match="exporter exploded"):
        DFPCController(DFPCConfig(**cfg, backend="onnxruntime"), tfm=_tiny(), clm=_clm())
