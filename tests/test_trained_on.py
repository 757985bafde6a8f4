"""Weights remember the loop and finger they were trained under (``trained_on``) and warn once
when a controller runs them under other ones (strawpush.models.trained_on,
strawpush.control.conditions)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from strawpush.core.delays import PROFILES, delay_from
from strawpush.core.errors import DatasetError, TrainingConditionWarning
from strawpush.core.trajectories import linear_push
from strawpush.data import Dataset
from strawpush.data.stats import compute_stats
from strawpush.models.trained_on import training_conditions

torch = pytest.importorskip("torch")

from strawpush.control.base import ControlContext, OpenLoop  # noqa: E402
from strawpush.control.conditions import ConditionWarner, TrainedModel  # noqa: E402
from strawpush.control.dfpc import DFPCConfig, DFPCController  # noqa: E402
from strawpush.control.pd import PDController  # noqa: E402
from strawpush.models import train  # noqa: E402
from strawpush.models.checkpoints import (  # noqa: E402
    export_checkpoint,
    load_model,
    read_trained_on,
)
from strawpush.models.clm_task import CLMTask  # noqa: E402
from strawpush.models.tfm_task import TFMTask  # noqa: E402
from synthetic_data import PUSH_EPISODES, SYNTHETIC_FINGER, make_clm, push_episode  # noqa: E402

TFM_TINY = {
    "enc_channels": (4, 8),
    "hidden": (8,),
    "dec_channels": (8, 4),
    "context": 3,
    "horizon": 5,
    "stride": 8,
    "batch": 4,
    "epochs": 1,
}
CLM_TINY = {"hidden": [32, 8], "channels": [4, 8], "batch": 16, "clm_repeat": 1, "epochs": 1}
SHEAR = {"membrane": "shear", "dots": "dense", "renderer": "analytic"}


def records(ctrl) -> dict[str, dict | None]:
    """What a controller's weights were trained under, by model (None: not recorded)."""
    return {m.role.lower(): m.trained_on for m in ctrl.conditions.models}


def quiet(_msg: str) -> None:
    pass


def push_set(root: Path, **config) -> Path:
    """A small push set whose info.json config holds ``config`` (e.g. delay="lab"; the finger:
    the synthetic sets' unless given)."""
    ds = Dataset.create(root, "push", {"synthetic": True, **SYNTHETIC_FINGER, **config}, fps=60.0)
    for i, (n, fc, z, d) in enumerate(PUSH_EPISODES):
        meta = {"delay": delay_from(config["delay"]).to_dict()} if "delay" in config else {}
        ds.write_item(i, push_episode(n, fc, z, d), {"seed": i, "initial_zone": z, **meta})
    ds.write_stats(compute_stats(ds))
    return ds.root


@pytest.fixture(scope="module")
def sets(tmp_path_factory):
    base = tmp_path_factory.mktemp("conditions")
    return {
        "lab": push_set(base / "lab", delay="lab"),
        "ideal": push_set(base / "ideal"),
        "shear": push_set(base / "shear", **SHEAR),
        "real": push_set(base / "real", recorder="record/v1", robot="franka", sensor="camera"),
        "clm": make_clm(base / "clm", shards=(40, 40)).root,
    }


@pytest.fixture(scope="module")
def lab_tfm(sets, tmp_path_factory):
    """A tiny TFM run trained on the lab set."""
    out = tmp_path_factory.mktemp("runs") / "tfm_lab"
    train.train(TFMTask(), [sets["lab"]], out, TFM_TINY, threads=1, progress=False, log=quiet)
    return out


def dfpc(tfm, **over) -> DFPCController:
    """d-FPC on ``tfm`` (horizon 5: its gain on t+1, so lab's 4 frames of delay still fit) and
    the shipped CLM."""
    kp = (1.0, 0.0, 0.0, 0.0, 0.0)
    cfg = DFPCConfig(horizon=5, kp=kp, kd=(0.0,) * 5, **over)
    return DFPCController(cfg, tfm=tfm)


def context(delay=None, finger=None, loop="sim") -> ControlContext:
    traj = linear_push(np.array([0.5, 0.0, 0.4, 0.0, 0.0, 0.0]), distance=0.02, duration=0.2)
    ref = np.full((64, 64, 3), 100, np.uint8)
    ctx = ControlContext(ref, traj, delay=delay_from(delay), finger=finger)
    ctx.loop = loop
    return ctx


def resets(ctrl, *contexts) -> list[str]:
    """The TrainingConditionWarnings of resetting ``ctrl`` for each context (all shown)."""
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        for ctx in contexts:
            ctrl.reset(ctx)
    return [str(w.message) for w in got if issubclass(w.category, TrainingConditionWarning)]


# --- the record -------------------------------------------------------------------------------
def test_training_records_the_loop_and_finger_in_every_checkpoint(lab_tfm, sets, tmp_path):
    cfg = json.loads((lab_tfm / "config.json").read_text())
    rec = cfg["trained_on"]
    assert rec["delay_profile"] == "lab" and rec["delay"] == PROFILES["lab"].to_dict()
    assert rec["finger"] == SYNTHETIC_FINGER
    assert rec["mixed"] == [] and [f["data"] for f in rec["folders"]] == cfg["data"]
    for name in ("best.pt", "last.pt"):
        assert torch.load(lab_tfm / name, weights_only=True)["config"]["trained_on"] == rec
    export_checkpoint(lab_tfm, tmp_path / "slim.pt", "tfm")
    assert read_trained_on("tfm", tmp_path / "slim.pt") == rec
    assert records(dfpc(tmp_path / "slim.pt"))["tfm"] == rec
    # the shipped weights carry theirs: the lab loop, the default finger
    for model in ("tfm", "clm"):
        shipped = read_trained_on(model, None)
        assert shipped["finger"] == SHEAR
    assert read_trained_on("tfm", None)["delay_profile"] == "lab"


def test_a_recorded_finger_and_a_real_loop(sets):
    shear = training_conditions([sets["shear"]])
    assert shear["finger"] == SHEAR and shear["delay_profile"] == "ideal"
    real = training_conditions([sets["real"]])
    assert real["delay"] is None and real["delay_profile"] == "real" and real["finger"] is None
    # a calibration set has no loop: the push set's loop is the run's, not a mix
    both = training_conditions([sets["clm"], sets["lab"]])
    assert both["delay_profile"] == "lab" and both["mixed"] == []
    assert training_conditions([sets["clm"]])["delay_profile"] is None


def test_folders_that_disagree_are_recorded_as_mixed(sets):
    rec = training_conditions([sets["ideal"], sets["lab"], sets["shear"]])
    assert rec["delay_profile"] == "mixed" and rec["delay"] is None and rec["finger"] is None
    assert rec["mixed"] == ["delay", "finger"]
    assert [f["delay_profile"] for f in rec["folders"]] == ["ideal", "lab", "ideal"]
    assert [f["finger"] for f in rec["folders"]] == [SYNTHETIC_FINGER, SYNTHETIC_FINGER, SHEAR]
    # a controller on such weights warns only where the push matches none of the folders
    w = ConditionWarner([TrainedModel("TFM", "mixed.pt", rec)])
    assert w.check("ideal", SYNTHETIC_FINGER) == [] and w.check("lab", SHEAR) == []
    with pytest.warns(TrainingConditionWarning) as got:
        (msg,) = w.check("lab,compute_frames=4")
    assert len(got) == 1 and str(got[0].message) == msg
    ideal, lab, shear = (str(sets[k]) for k in ("ideal", "lab", "shear"))
    assert f"under several loops ('ideal' (no delays) in {ideal}, {shear}; 'lab' (" in msg
    assert f"in {lab}) but runs under 'custom' (sensing 2, compute 4 frames" in msg


def test_weights_made_before_the_record_are_refused_saying_how_to_remake_them(sets, tmp_path):
    out = tmp_path / "clm"
    run = {**CLM_TINY, "noise_grey": 0.0}
    train.train(CLMTask(), [sets["clm"]], out, run, threads=1, progress=False, log=quiet)
    for name in ("last.pt", "best.pt"):  # as an older strawpush wrote them
        ck = torch.load(out / name, weights_only=True)
        del ck["config"]["trained_on"]
        torch.save(ck, out / name)
    why = r"do not record what they were trained under .* train them again \(strawpush train clm"
    with pytest.raises(DatasetError, match=why):  # resuming
        again = {**run, "epochs": 2}
        train.train(CLMTask(), [sets["clm"]], out, again, threads=1, progress=False, log=quiet)
    for load in (lambda: read_trained_on("clm", out), lambda: PDController(clm=out)):
        with pytest.raises(DatasetError, match=why):
            load()


# --- the warning ------------------------------------------------------------------------------
def test_dfpc_warns_once_under_another_loop_naming_both(lab_tfm):
    ctrl = dfpc(lab_tfm)
    got = resets(ctrl, context("ideal"), context("ideal"), context("lab"))
    assert len(got) == 1, got
    (msg,) = got
    assert msg.startswith(
        f"the TFM in {lab_tfm / 'best.pt'} was trained on data recorded under the 'lab' "
    )
    assert "sensing 2, compute 2 frames, jitter up to 1 frame" in msg
    assert "runs under 'ideal' (no delays)" in msg and "training loop's lag" in msg
    # another delay is another condition: warned of once too
    assert len(resets(ctrl, context("sensing_frames=1"), context("sensing_frames=1"))) == 1


def test_no_warning_under_the_training_loop_or_without_a_record(lab_tfm, tmp_path):
    assert resets(dfpc(lab_tfm), context("lab"), context("lab,seed=5")) == []
    # the real robot's loop (its own delays, not modelled) is not compared
    assert resets(dfpc(lab_tfm), context("ideal", loop="real")) == []
    old = dfpc(load_model("tfm", lab_tfm).net)  # a model object: no record to compare
    assert records(old)["tfm"] is None  # (the shipped CLM beside it has its record)
    assert resets(old, context("ideal", finger=SHEAR), context("lab", finger=SHEAR)) == []
    shipped = dfpc(None)  # the shipped TFM and CLM: made under the lab loop, the new finger
    assert resets(shipped, context("lab", finger=SHEAR)) == []
    (msg,) = resets(dfpc(None), context("ideal", finger=SHEAR))
    assert "tfm_default.pt" in msg and "'lab'" in msg and "'ideal'" in msg


def test_a_finger_mismatch_warns_the_tfm_and_the_clm_reader(lab_tfm, sets, tmp_path):
    # (the shipped CLM, trained on the new finger, warns here too: only the TFM's is asked)
    tfm_msgs = [m for m in resets(dfpc(lab_tfm), context("lab", finger=SYNTHETIC_FINGER))]
    assert [m for m in tfm_msgs if m.startswith("the TFM")] == []
    (msg,) = resets(dfpc(lab_tfm), context("lab", finger=SHEAR), context("lab", finger=SHEAR))
    assert "membrane pins, dots pins" in msg and "membrane shear, dots dense" in msg
    out = tmp_path / "clm"
    run = {**CLM_TINY, "noise_grey": 0.0}
    train.train(CLMTask(), [sets["clm"]], out, run, threads=1, progress=False, log=quiet)
    pd = PDController(clm=out)
    assert records(pd)["clm"]["finger"] == SYNTHETIC_FINGER
    # the CLM reads each frame on its own: its training loop is not compared, its finger is
    assert resets(pd, context("lab"), context("ideal", finger=SYNTHETIC_FINGER)) == []
    (msg,) = resets(pd, context("ideal", finger=SHEAR), context("lab", finger=SHEAR))
    assert msg.startswith(f"the CLM in {out / 'best.pt'} was trained on images of the finger")


# --- one line per run: the loop, the benchmark (worker processes), record -----------------------
class _Seen(OpenLoop):
    """Open loop that keeps the context it was reset with."""

    def reset(self, context):
        super().reset(context)
        self.seen = context


def test_run_push_tells_the_controller_its_loop_and_finger():
    from strawpush.control.base import run_push
    from strawpush.task.push import PushTask, TaskOptions

    o = TaskOptions(duration=0.2, finger={"membrane": "pins", "dots": "pins"})
    ctrl = _Seen()
    run_push(PushTask(o).setup, ctrl, delay="lab")
    assert ctrl.seen.loop == "sim" and ctrl.seen.finger == SYNTHETIC_FINGER
    assert ctrl.seen.delay.name == "lab"


@pytest.fixture(scope="module")
def legacy_clm(sets, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "clm"
    run = {**CLM_TINY, "noise_grey": 0.0}
    train.train(CLMTask(), [sets["clm"]], out, run, threads=1, progress=False, log=quiet)
    return out


def _warning_lines(err: str, command: str) -> list[str]:
    assert "TrainingConditionWarning" not in err, err  # printed by the CLI, not by Python
    return [ln for ln in err.splitlines() if ln.startswith(f"strawpush {command}: warning: ")]


def test_bench_warns_once_per_run_not_per_trial_or_worker(lab_tfm, legacy_clm, tmp_path, capfd):
    from strawpush.cli import main

    dfpc_set = ["horizon=5", "kp=[1,0,0,0,0]", "kd=[0,0,0,0,0]"]
    argv = ["bench", "--out", str(tmp_path / "b"), "--tables", "I", "--zones", "1"]
    argv += ["--trials", "1", "--controllers", "pd,dfpc", "--workers", "2"]
    argv += ["--tfm", str(lab_tfm), "--clm", str(legacy_clm), "--no-plots", "--no-progress"]
    argv += [f"--set=dfpc.{s}" for s in dfpc_set]
    argv += ['--set=scene.finger={"membrane": "shear", "dots": "dense"}']
    assert main(argv) == 0
    lines = _warning_lines(capfd.readouterr().err, "bench")
    # the TFM's loop and finger, the CLM's finger (read by PD and d-FPC: one line)
    assert len(lines) == 3, lines
    assert sum("the TFM in" in ln and "'lab'" in ln and "'ideal'" in ln for ln in lines) == 1
    assert sum(f"the CLM in {legacy_clm / 'best.pt'} " in ln for ln in lines) == 1


def test_record_warns_once(lab_tfm, tmp_path, capfd):
    from strawpush.cli import main

    argv = ["record", "--out", str(tmp_path / "r"), "--episodes", "2", "--controller", "dfpc"]
    assert main([*argv, "--tfm", str(lab_tfm), "--duration", "0.5", "--no-progress"]) == 0
    # the sim rig's setup names its finger, so the finger is checked as well as the loop
    loop, finger = _warning_lines(capfd.readouterr().err, "record")
    assert "'lab'" in loop and "runs under 'ideal'" in loop
    assert "membrane pins" in finger and "runs on the finger (membrane shear" in finger


def test_a_held_out_finger_unit_is_named_in_the_warning():
    pd = PDController()  # the shipped CLM: trained on the nominal unit of the new finger
    (msg,) = resets(pd, context("lab", finger={**SHEAR, "unit": "pseudo_real"}))
    assert "dots dense, renderer analytic, unit pseudo_real)" in msg
    assert "trained on images of the finger (membrane shear, dots dense, renderer analytic)" in msg


def test_the_location_predictor_is_named_as_itself_in_its_warning():
    from strawpush.control.registry import make_controller

    ctrl = make_controller("dfpc", predictor="location")  # shipped: trained under the lab loop
    assert set(records(ctrl)) == {"location predictor", "clm"}
    (msg,) = resets(ctrl, context("ideal", finger=SHEAR))
    assert msg.startswith("the location predictor in locpred_default.pt was trained on data")
    assert "its predictions assume the training loop's lag" in msg
