"""Controllers: the residual twist, planned poses, the push loop, PD and d-FPC behaviour."""

import re

import numpy as np
import pytest
import torch

from strawpush.control import ControlContext, ControlObservation, run_push
from strawpush.control.base import OpenLoop
from strawpush.control.dfpc import DFPCConfig, DFPCController
from strawpush.control.pd import PDConfig, PDController
from strawpush.control.perception import ContactEstimator
from strawpush.control.registry import make_controller
from strawpush.core.errors import ConfigError, StrawpushError
from strawpush.core.spatial import euler_to_mat, integrate_pose, residual_twist
from strawpush.core.trajectories import linear_push, planned_poses
from strawpush.models.tfm import TFM
from strawpush.task.push import PushTask, TaskOptions
from synthetic_data import copy_last_tfm


def _gt(log):
    return np.array([c.location_mm if c.in_contact else np.nan for c in log.truth])


def _run(ctrl, **opts):
    t = PushTask(TaskOptions(**opts))
    log = run_push(t.setup, ctrl)
    return t, log


@pytest.fixture(scope="module")
def estimator():
    return ContactEstimator()


def test_residual_twist_is_a_rotation_about_the_contact_line():
    pose = np.array([0.4, 0.1, 0.5, 0.3, -0.2, 1.0])
    pivot = np.array([0.03, 0.01, 0.0])
    for facing in (1, -1):
        tw = residual_twist(0.5, pose, pivot, facing)
        R = euler_to_mat(pose[3:])
        assert np.allclose(tw[3:], 0.5 * facing * R[:, 2])
        # the velocity of the pivot point itself is zero: v_p = v + w x (p - o)
        p_rel = R @ pivot
        assert np.allclose(tw[:3] + np.cross(tw[3:], p_rel), 0.0, atol=1e-12)
    assert np.all(residual_twist(0.0, pose, pivot) == 0)
    # a rate that is not finite is refused where it enters the loop: PushTask.step
    # (test_physics.test_nan_residual_is_rejected) and a controller's act (a ControllerError,
    # test_run_push_takes_only_a_real_finite_rate_from_a_controller)


def test_planned_poses_follow_the_reference_and_hold_after_it():
    traj = linear_push(np.array([0.5, 0.0, 0.4, 0.0, 0.0, 0.0]), distance=0.06, duration=0.5)
    plan = planned_poses(traj, 0, traj.pose[0], 10)
    assert plan.shape == (10, 6)
    expect = traj.pose[0].copy()
    for i in range(10):
        expect = integrate_pose(expect, traj.twist[i], 1 / traj.fps)
        assert np.allclose(plan[i], expect)
    tail = planned_poses(traj, traj.n_steps - 2, traj.pose[-1], 5)
    assert np.allclose(tail[2:], tail[1])  # past the end: the push holds still
    with pytest.raises(ConfigError, match="horizon"):  # the horizon is checked by its config
        DFPCConfig(horizon=0)


def test_run_push_open_loop_equals_the_task_loop():
    t, log = _run(OpenLoop(), zone=3)
    ref = PushTask(TaskOptions(zone=3))
    s = [ref.observe().contact.location_mm]
    while ref.k < ref.trajectory.n_steps:
        s.append(ref.step(0.0).contact.location_mm)
    assert np.allclose(np.nan_to_num(_gt(log)), np.nan_to_num(np.array(s)), atol=1e-9)
    assert log.n_steps == t.trajectory.n_steps and np.all(log.rate == 0)
    assert np.allclose(log.planned_pose[-1], t.trajectory.pose[-1], atol=1e-6)


def test_pd_rotates_the_stem_back_and_cuts_the_slide(estimator):
    _, ol = _run(OpenLoop(), zone=3, duration=1.5, distance=0.045)
    _, pd = _run(PDController(clm=estimator), zone=3, duration=1.5, distance=0.045)
    d_ol = np.nanmax(_gt(ol)) - np.nanmin(_gt(ol))
    d_pd = np.nanmax(_gt(pd)) - np.nanmin(_gt(pd))
    assert d_ol > 10.0
    assert d_pd < 0.6 * d_ol
    # the stem slides toward the tip (s grows): PD answers with a positive rate
    assert pd.rate.max() > 0.2 and np.mean(pd.rate[pd.rate != 0] > 0) > 0.5
    # the controller never saw the truth, but its estimate tracks it
    est = pd.estimate_mm
    ok = np.isfinite(est)
    assert np.nanmedian(np.abs(est[ok] - _gt(pd)[:-1][ok])) < 1.5


def test_dfpc_with_copy_last_predictions_is_pd_with_summed_gains(estimator):
    """With predictions equal to the current frame, every e_i is the current error and the
    de_i vanish, so a_res = -(sum kp_i) e: PD with kp = sum kp_i (and kd = 0), step by step on
    the frames of a recorded push."""
    t = PushTask(TaskOptions(zone=2, duration=1.0, distance=0.03))
    log = run_push(t.setup, OpenLoop(), keep_images=True)
    d = DFPCController(DFPCConfig(kp=[1.0] * 10, kd=[0.5] * 10), tfm=copy_last_tfm(), clm=estimator)
    p = PDController(PDConfig(kp=10.0, kd=0.0), clm=estimator)
    ctx = ControlContext(log.reference_image, t.trajectory)
    d.reset(ctx)
    p.reset(ctx)
    a_d, a_p = [], []
    for k in range(log.n_steps):
        obs = ControlObservation(k, log.tactile[k], log.ee_pose[k], log.planned_pose[k])
        a_d.append(d.act(obs))
        a_p.append(p.act(obs))
    a_d, a_p = np.array(a_d), np.array(a_p)
    assert np.abs(a_p).max() > 0.05  # the push is felt
    assert np.allclose(a_d, a_p, atol=1e-4)
    assert np.all(np.isfinite(d.last_prediction_mm))


def test_dfpc_gain_profiles():
    early = DFPCConfig(kp_sum=15.0, kd_sum=1.875, profile="early")
    assert early.kp == pytest.approx(DFPCConfig().kp)  # the tuned default
    assert early.kd == pytest.approx(DFPCConfig().kd)
    late = DFPCConfig(kp_sum=10.0, kd_sum=1.25, profile="late")
    assert sum(late.kp) == pytest.approx(10.0) and late.kp[:5] == (0.0,) * 5
    ramp = DFPCConfig(kp_sum=5.5, profile="ramp")
    assert ramp.kp == pytest.approx(tuple(0.1 * i for i in range(1, 11)))
    assert DFPCConfig(kp_sum=3.0, profile="last").kp == (0.0,) * 9 + (3.0,)
    with pytest.raises(ConfigError, match=r"dfpc\.profile must be one of uniform, ramp"):
        DFPCConfig(kp_sum=1.0, profile="steep")


def test_controller_configuration_errors():
    with pytest.raises(ConfigError, match="one gain per horizon step"):
        DFPCConfig(kp=[1.0] * 9)
    with pytest.raises(ConfigError, match=">= 0"):
        DFPCConfig(kd=[-1.0] * 10)
    with pytest.raises(ConfigError, match="unknown controller 'mpc'"):
        make_controller("mpc")
    with pytest.raises(ConfigError, match=r"pd: unknown key\(s\) pd\.gain; allowed in \[pd\]: kp"):
        make_controller("pd", gain=3)
    with pytest.raises(ConfigError, match="kp"):
        PDConfig(kp=float("nan"))
    with pytest.raises(ConfigError, match="takes no settings"):
        make_controller("open_loop", kp=1)
    with pytest.raises(StrawpushError, match="nonexistent"):
        make_controller("pd", clm="/nonexistent/clm.pt")


def test_dfpc_with_the_shipped_models_cuts_the_slide(estimator):
    opts = {"zone": 3, "duration": 1.5, "distance": 0.045}
    _, ol = _run(OpenLoop(), **opts)
    ctrl = make_controller("dfpc", clm=estimator)
    _, lg = _run(ctrl, **opts)
    d_ol = np.nanmax(_gt(ol)) - np.nanmin(_gt(ol))
    d = np.nanmax(_gt(lg)) - np.nanmin(_gt(lg))
    assert d < 0.6 * d_ol, (d, d_ol)
    # it acted on predictions: the horizon locations it read are finite and near the stem
    read = ctrl._read  # the frames its gains use (the default: t+1 .. t+5 in the ideal loop)
    assert np.all(np.isfinite(ctrl.last_prediction_mm[read]))
    assert np.abs(ctrl.last_prediction_mm[read] - _gt(lg)[-1]).max() < 5.0


def test_contact_estimator_onnx_graph_equals_the_clm_forward(estimator):
    """The ONNX Runtime graph the estimator runs: the same numbers as CLMNet's forward."""

    from strawpush.models.clm import predict_mm

    g = np.random.default_rng(3)
    ref = g.integers(0, 256, (64, 64, 3), dtype=np.uint8)
    imgs = np.clip(ref.astype(int) + g.integers(-60, 60, (7, 64, 64, 3)), 0, 255).astype(np.uint8)
    est = ContactEstimator(estimator.net)  # its own reference
    assert est.backend == "onnxruntime"
    est.set_reference(ref)
    fast = est.locate_mm(imgs)
    with torch.no_grad():
        slow = predict_mm(est.net, torch.from_numpy(est.diff(imgs))).numpy()
    np.testing.assert_allclose(fast, slow, atol=1e-4, rtol=0)
    assert np.ptp(fast) > 0.1  # the images differ, so must their readings
    assert est.locate_mm(imgs[0]).shape == (1,)  # any batch size
    with pytest.raises(ConfigError, match="must be a CLMNet, got TFM"):
        ContactEstimator(TFM())


@pytest.mark.parametrize(
    ("out", "why"),
    [("0.1", "returned '0.1' (str)"), (None, "returned None"), (True, "returned True (bool)"),
     (float("nan"), "returned nan"), (ZeroDivisionError("x"), "raised ZeroDivisionError: x")],
)  # fmt: skip
def test_run_push_takes_only_a_real_finite_rate_from_a_controller(out, why):
    """Where a controller's output enters every loop (bench, demo, record, sweep): a number
    passes (numpy scalars and ints too), anything else is a ControllerError naming it and the
    step, before a command is computed from it."""
    from strawpush.control.base import Controller
    from strawpush.core.errors import ControllerError

    class At3(Controller):
        def act(self, obs):
            if obs.k < 3:
                return (np.float32(0.1), 0, 0.2)[obs.k]
            if isinstance(out, Exception):
                raise out
            return out

    task = PushTask(TaskOptions(duration=0.5))
    with pytest.raises(ControllerError, match=f"controller 'At3' at step 3 {re.escape(why)}"):
        run_push(task.setup, At3())
    assert task.physics.time == pytest.approx(3 * 3 / 180)  # 3 frames were sent, no 4th
