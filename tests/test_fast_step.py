"""The ONNX Runtime d-FPC step: the models' numbers, and clear refusals."""

import numpy as np
import pytest
import torch

from strawpush.control import ControlContext, ControlObservation, run_push
from strawpush.control.base import OpenLoop
from strawpush.control.dfpc import DFPCConfig, DFPCController
from strawpush.core.errors import ConfigError
from strawpush.models.clm import CLMNet, predict_mm
from strawpush.models.fast_step import OnnxDFPCStep
from strawpush.models.tfm import TFM
from strawpush.models.tfm_eval import rollout
from strawpush.task.push import PushTask, TaskOptions

TINY = {"enc_channels": (4, 8), "hidden": (8,), "dec_channels": (8, 4)}


def _tiny(context=4, horizon=5, hidden=(8,)):
    torch.manual_seed(0)
    stats = dict(pose_mean=np.zeros(6), pose_std=np.ones(6), delta_std=np.full(6, 0.01))
    m = TFM(context=context, horizon=horizon, **{**TINY, "hidden": hidden}, **stats)
    with torch.no_grad():  # make the zero-initialised output paths count
        m.out.weight.normal_(0, 0.2)
        m.gain.weight.normal_(0, 0.2)
        m.feedback.bias.normal_(0, 0.3)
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


def test_onnx_step_gives_the_models_torch_forward():
    """The step graph (cached gate parts, folded kernel, sub-pixel decoder) reads what the TFM's
    own rollout over the window and the CLM's forward give."""
    m, clm = _tiny(), _clm()
    ref, frames, poses = _frames(14)
    read = [1, 3, 4]
    step = OnnxDFPCStep(m, clm, read)
    with pytest.raises(ConfigError, match="set_reference"):
        step.step(frames[0], poses[0], poses[1:6])
    step.set_reference(ref)
    for k in range(3):
        step.observe(frames[k], poses[k])
    x = torch.from_numpy(frames.transpose(0, 3, 1, 2).astype(np.float32) / 255.0)
    p = torch.from_numpy(poses.astype(np.float32))
    r = torch.from_numpy(ref.transpose(2, 0, 1).astype(np.float32) / 255.0)
    worst, spread = 0.0, []
    for k in range(3, 14):
        plan = poses[k + 1 : k + 6]
        got = step.step(frames[k], poses[k], plan)
        win = slice(k - 3, k + 1)  # the context of 4 frames, the new one last
        pred = rollout(m, x[None, win], p[None, win], p[None, k + 1 : k + 6])[0, read]
        want = predict_mm(clm, torch.cat([x[k : k + 1], pred]) - r).numpy()
        assert got.shape == (1 + len(read),)
        worst = max(worst, float(np.abs(got - want).max()))
        spread.append(got)
    assert worst < 1e-3, worst
    assert np.ptp(np.array(spread)) > 1e-3  # the readings change with the frames
    step.reset()
    assert not step.can_step
    # frames observed without a step (their encoding: the graph's gx_new, by its encoding part
    # alone) and the prediction from the window: what the steps on those frames read, to the bit
    assert [i.name for i in step.encoder.get_inputs()] == ["x_new", "x_prev"]
    assert [o.name for o in step.encoder.get_outputs()] == ["gx_new"]
    with pytest.raises(ConfigError, match="frames observed"):
        step.predict_mm(poses[1:6])
    for k in range(10):
        step.observe(frames[k], poses[k])
        if k >= 3:
            got = step.predict_mm(poses[k + 1 : k + 6])
            assert got.shape == (len(read),)
            np.testing.assert_array_equal(got, spread[k - 3][1:])


def test_onnx_step_refusals():
    clm = _clm()
    with pytest.raises(ConfigError, match="2 ConvLSTM cells"):
        OnnxDFPCStep(_tiny(hidden=(8, 8)), clm, [0])
    with pytest.raises(ConfigError, match="context"):
        OnnxDFPCStep(_tiny(context=2), clm, [0])
    with pytest.raises(ConfigError, match="read"):
        OnnxDFPCStep(_tiny(), clm, [5])
    with pytest.raises(ConfigError, match=r"the given TFM cannot: the TFM has 2 ConvLSTM cells"):
        DFPCController(DFPCConfig(horizon=5, kp_sum=1.0, kd_sum=0.1), tfm=_tiny(hidden=(8, 8)))
    with pytest.raises(ConfigError, match=r"unknown key.*dfpc\.backend"):
        DFPCConfig.from_dict({"backend": "torch"})  # one runtime: nothing to choose
    step = OnnxDFPCStep(_tiny(), clm, [0])
    step.set_reference(np.zeros((64, 64, 3), np.uint8))
    with pytest.raises(ConfigError, match="frames observed"):
        step.step(np.zeros((64, 64, 3), np.uint8), np.zeros(6), np.zeros((5, 6)))
    with pytest.raises(ConfigError, match="uint8"):
        step.observe(np.zeros((64, 64, 3)), np.zeros(6))
    with pytest.raises(ConfigError, match="6 finite numbers"):
        step.observe(np.zeros((64, 64, 3), np.uint8), [0.0] * 5 + [np.nan])


def test_dfpc_runs_the_onnx_step_on_a_recorded_push():
    """The shipped models on a recorded push: d-FPC acts once in contact, reading predictions."""
    t = PushTask(TaskOptions(zone=3, duration=1.0, distance=0.03))
    log = run_push(t.setup, OpenLoop(), keep_images=True)
    c = DFPCController()
    assert c.backend == "onnxruntime" and c.tfm.source == "tfm_default.pt"
    c.reset(ControlContext(log.reference_image, t.trajectory))
    acts = np.array(
        [
            c.act(ControlObservation(k, log.tactile[k], log.ee_pose[k], log.planned_pose[k]))
            for k in range(log.n_steps)
        ]
    )
    assert np.abs(acts).max() > 0.01  # it acted
    assert np.isfinite(c.last_prediction_mm[c.config.read_frames()]).all()
