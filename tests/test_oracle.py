"""The oracle predictors (privileged, sim only) and d-FPC's delay-aware reading of its horizon."""

import json

import numpy as np
import pytest

from strawpush.bench.experiments import BenchConfig, check_controllers
from strawpush.cli import main
from strawpush.control import ControlContext, ControlObservation, run_push
from strawpush.control.base import OpenLoop
from strawpush.control.dfpc import DFPCConfig, DFPCController
from strawpush.control.oracle import OracleLocations, SimHandle
from strawpush.control.registry import PRIVILEGED, is_privileged, make_controller
from strawpush.core.delays import DelayConfig
from strawpush.core.errors import ConfigError
from strawpush.task.push import PushTask, TaskOptions
from synthetic_data import copy_last_tfm

OPTS = {"zone": 3, "duration": 1.2, "distance": 0.04}


def _loc(task):
    c = task.physics.contact_state()
    return c.location_mm if c.in_contact else np.nan


def _oracle_at(task, k, delay=None, **cfg):
    """The ``oracle`` predictor as d-FPC prepares it, reset on ``task`` whose next step is
    ``k`` (``delay``: the loop's)."""
    c = DFPCConfig(**cfg)
    ctx = ControlContext(task.sensor.reference(), task.trajectory)
    if delay is not None:
        ctx.delay = delay  # type: ignore[attr-defined]
    o = OracleLocations(c.horizon)
    o.attach(SimHandle.from_task(task))
    d = ctx.delay.total_frames
    o.prepare(c.read_frames(d, bounded=False), d)
    o.reset(ctx, None)  # type: ignore[arg-type]
    o._rates = [0.0] * k
    return o


def test_a_rollout_is_restored_bit_identically_and_predicts_the_zero_residual_future():
    a, b = PushTask(TaskOptions(**OPTS)), PushTask(TaskOptions(**OPTS))
    for _ in range(30):
        a.step(0.0)
        b.step(0.0)
    o = _oracle_at(a, 30, kp=(0.0,) * 9 + (1.0,), kd=(0.0,) * 10)  # reads t+10: 10 steps
    pred = o.rollout(lambda j: _loc(a))
    assert len(pred) == 11 and np.isfinite(pred).all()  # the stem is on the membrane
    # the copy is back: the state, the derived quantities and the IK's joint command
    for f in ("qpos", "qvel", "ctrl", "qacc_warmstart", "site_xpos", "efc_force"):
        assert np.array_equal(getattr(a.physics.data, f), getattr(b.physics.data, f)), f
    assert np.array_equal(a.robot._q_cmd, b.robot._q_cmd)
    assert _loc(a) == pred[0]
    # following the plan with zero residual reaches exactly the predicted locations, and the
    # simulation goes on bit-identically to one that never rolled out
    seen = [a.step(0.0).contact.location_mm for _ in range(10)]
    other = [b.step(0.0).contact.location_mm for _ in range(10)]
    assert np.array_equal(seen, pred[1:])
    assert np.array_equal(seen, other)
    for _ in range(20):
        a.step(0.3)
        b.step(0.3)
    assert np.array_equal(a.physics.data.qpos, b.physics.data.qpos)


def test_the_oracle_refuses_to_run_without_the_simulator():
    t = PushTask(TaskOptions(**OPTS))
    ctx = ControlContext(t.sensor.reference(), t.trajectory)
    for name in PRIVILEGED:
        assert is_privileged(name)
        with pytest.raises(ConfigError, match=r"privileged.*real robot") as e:
            make_controller(name).reset(ctx)
        assert e.value.param == "controller"

    class NotSim:
        physics = None

    o = make_controller("oracle_dfpc")
    o.attach(SimHandle(NotSim(), np.zeros(3)))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="cannot run on NotSim"):
        o.reset(ctx)
    assert not is_privileged("dfpc") and not is_privileged("pd")


def test_the_oracle_holds_the_stem_and_times_its_rollout():
    def run(ctrl):
        t = PushTask(TaskOptions(**OPTS))
        if hasattr(ctrl, "attach"):
            ctrl.attach(SimHandle.from_task(t))
        log = run_push(t.setup, ctrl)
        s = np.array([c.location_mm if c.in_contact else np.nan for c in log.truth])
        return np.nanmax(s) - np.nanmin(s), log

    d_ol, _ = run(OpenLoop())
    oracle = make_controller("oracle_dfpc")
    d_or, log = run(oracle)
    assert d_or < 0.5 * d_ol, (d_or, d_ol)
    ms = oracle.mean_rollout_ms()
    print(f"oracle_dfpc: {d_or:.2f} mm (open loop {d_ol:.2f}); rollout {ms:.2f} ms/step")
    assert 0 < ms < 200  # a loose bound on a shared machine; the benchmark reports the figure
    rollout_s = oracle.predictor.rollout_s
    assert np.nanmedian(log.compute_s) * 1000 >= 0.5 * np.median(rollout_s) * 1000


def test_oracle_frames_reads_rendered_true_frames_with_the_clm():
    t = PushTask(TaskOptions(**OPTS))
    ctrl = make_controller("oracle_frames")
    ctrl.attach(SimHandle.from_task(t))
    log = run_push(t.setup, ctrl)
    assert np.abs(log.rate).max() > 0.05
    assert np.isfinite(ctrl.last_prediction_mm[:5]).all()  # the default gains' t+1 .. t+5


def test_the_oracle_under_a_compute_delay_reads_further_and_replays_pending_residuals():
    t = PushTask(TaskOptions(**OPTS))
    for _ in range(30):
        t.step(0.0)
    o = _oracle_at(t, 30, DelayConfig(compute_frames=3))
    assert o.compute == 3 and o.frames == [3, 4, 5, 6, 7, 8]  # e_0 .. e_5, 3 frames on
    o._rates = [0.0] * 28 + [0.5, 0.5]  # decided at steps 28 and 29, applied at 31 and 32
    assert [o._pending(30, j) for j in range(4)] == [0.0, 0.5, 0.5, 0.0]


# --- d-FPC reads its horizon where its action takes effect ----------------------------------


def test_dfpc_with_a_delay_shifts_what_it_asks_the_tfm_and_ideal_changes_nothing():
    t = PushTask(TaskOptions(zone=2, duration=1.0, distance=0.03))
    log = run_push(t.setup, OpenLoop(), keep_images=True)
    cfg = DFPCConfig(kp=[1.0] * 4 + [0.0] * 6, kd=[0.5] * 4 + [0.0] * 6)
    d = DFPCController(cfg, tfm=copy_last_tfm())

    def rates(delay):
        ctx = ControlContext(log.reference_image, t.trajectory)
        if delay is not None:
            ctx.delay = delay  # type: ignore[attr-defined]
        d.reset(ctx)
        out = []
        for k in range(log.n_steps):
            obs = ControlObservation(k, log.tactile[k], log.ee_pose[k], log.planned_pose[k])
            out.append(d.act(obs))
        return np.array(out), d

    a0, d0 = rates(None)
    assert np.abs(a0).max() > 0.01 and d0.predictor._step.read == [0, 1, 2, 3]
    a1, d1 = rates(DelayConfig(name="ideal"))
    assert np.array_equal(a0, a1) and d0.shift == d1.shift == 0
    a3, d3 = rates(DelayConfig(sensing_frames=2, compute_frames=1))
    assert d3.shift == 3 and d3.predictor._step.read == [2, 3, 4, 5, 6]
    # copy-last predictions: every e_i is the current error, the de_i vanish, so a shift
    # changes nothing but which frames are asked for (e_0 included: kd_1 reads frame t+3)
    assert np.allclose(a3, a0, atol=1e-6)
    a0_again, _ = rates(None)  # back to no delay: the step graph of shift 0 again
    assert np.array_equal(a0_again, a0)
    bad = DFPCController(DFPCConfig(), tfm=copy_last_tfm())
    ctx = ControlContext(log.reference_image, t.trajectory)
    ctx.delay = DelayConfig(sensing_frames=6)  # type: ignore[attr-defined]
    with pytest.raises(ConfigError, match="a delay longer than d-FPC's horizon"):
        bad.reset(ctx)


def test_oracle_frames_sees_the_future_through_the_sensors_camera():
    """Under a non-ideal camera the true future frames go through the same optics and codec as
    the delivered ones (else the CLM reads pristine frames against a camera's reference)."""
    t = PushTask(TaskOptions(**OPTS), camera="real,shot_noise=0,read_noise=0,repeat_prob=0")
    render = SimHandle.from_task(t).render
    travel = t.physics.pin_travel()
    clean = t.sensor.renderer.render(travel, rng=None)
    seen = render(travel)
    assert not np.array_equal(seen, clean)  # the camera's optics are applied
    # with its noise and drops off, the camera delivers exactly what the oracle renders
    assert np.array_equal(seen, t.sensor.camera.capture(clean))
    noisy = PushTask(TaskOptions(**OPTS), camera="real")
    assert np.array_equal(
        SimHandle.from_task(noisy).render(travel), noisy.sensor.camera.expected(clean)
    )


# --- the oracles are d-FPC predictors -------------------------------------------------------


def test_dfpc_with_the_oracle_predictor_is_oracle_dfpc_and_its_reference_is_the_truth():
    """``dfpc.predictor=oracle`` builds what ``oracle_dfpc`` is, privileged: the same rates
    step for step, and the reference the mean true location ``settle`` frames after the true
    first contact (not the CLM's reading of it)."""

    def run(ctrl):
        t = PushTask(TaskOptions(**OPTS))
        truth = []
        ctrl.attach(SimHandle.from_task(t))
        log = run_push(t.setup, ctrl, on_step=lambda k: truth.append(_loc(t)))
        return log, np.array([np.nan, *truth[:-1]])  # what the step-k act read: before it

    a, b = make_controller("oracle_dfpc"), make_controller("dfpc", predictor="oracle")
    assert a.privileged and b.privileged and a.backend == b.backend == "simulator"
    assert type(a.predictor) is type(b.predictor) is OracleLocations
    (la, gt), (lb, _) = run(a), run(b)
    assert np.abs(la.rate).max() > 0.05 and np.array_equal(la.rate, lb.rate)
    first = int(np.flatnonzero(np.isfinite(gt))[0])
    assert b.tracker.reference_mm == np.mean(gt[first + 2 : first + 6])  # settle 2, 4 frames
    assert not make_controller("dfpc", predictor="copy_last").privileged


def test_the_oracle_reads_past_dfpcs_horizon_under_a_long_delay():
    """A delay that moves the gains' frames past d-FPC's horizon is refused for a model (above)
    but not for the oracle: it rolls the simulator out as far as the frames d-FPC reads."""
    t = PushTask(TaskOptions(**OPTS))
    d_ol = np.ptp(_truths(run_push(PushTask(TaskOptions(**OPTS)).setup, OpenLoop())))
    o = make_controller("oracle_dfpc")
    o.attach(SimHandle.from_task(t))
    log = run_push(t.setup, o, delay=DelayConfig(sensing_frames=6))
    # e_0 .. e_5 are frames t+6 .. t+11: the present (sensing 6 frames after t) and 5 more
    assert o.predictor.frames == [0, 1, 2, 3, 4, 5]
    assert len(o.last_prediction_mm) == 11 and np.isfinite(o.last_prediction_mm[5:10]).all()
    assert np.ptp(_truths(log)) < 0.5 * d_ol  # it reads the true present: the delay costs it little


def _truths(log):
    s = np.array([c.location_mm if c.in_contact else np.nan for c in log.truth])
    return s[np.isfinite(s)]


def test_bench_runs_dfpc_with_an_oracle_predictor_as_the_oracle_privileged(tmp_path):
    out = tmp_path / "b"
    argv = ["bench", "--controllers", "oracle_frames,dfpc", "--set", "dfpc.predictor=oracle_frames"]
    argv += ["--tables", "I", "--zones", "3", "--trials", "1", "--out", str(out), "--no-progress"]
    assert main([*argv, "--no-plots"]) == 0
    a = json.loads((out / "trials" / "I_single_linear_zone3_oracle_frames_0.json").read_text())
    b = json.loads((out / "trials" / "I_single_linear_zone3_dfpc_0.json").read_text())
    assert b["privileged"] is True and b["backend"] == "simulator" and b["rollout_ms_mean"] > 0
    assert a["series"]["rate"] == b["series"]["rate"]
    assert a["gt"]["max_displacement_mm"] == b["gt"]["max_displacement_mm"]
    md = (out / "table.md").read_text()  # the report marks the dfpc row too
    assert "| I | single | linear | 3 | dfpc - privileged (sim only) | 1/1 |" in md
    with pytest.raises(ConfigError, match="this oracle is d-FPC with predictor=oracle"):
        make_controller("oracle_dfpc", predictor="copy_last")


def test_the_bench_checks_the_horizon_before_the_first_trial_but_not_the_oracles():
    long = DelayConfig(sensing_frames=6)
    with pytest.raises(ConfigError, match="a delay longer than d-FPC's horizon"):
        check_controllers(BenchConfig(controllers={"dfpc": {}}, delay=long))
    for ctrls in ({"dfpc": {"predictor": "oracle"}}, {"oracle_dfpc": {}, "oracle_frames": {}}):
        check_controllers(BenchConfig(controllers=ctrls, delay=long))  # no horizon to pass
