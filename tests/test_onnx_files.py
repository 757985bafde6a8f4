"""``strawpush models export``: the ONNX files run in plain ONNX Runtime with their documented
inputs and outputs, give the torch models' numbers, and the controllers run from them."""

import json

import numpy as np
import onnxruntime as ort
import pytest
import torch
import torch.nn.functional as F

from strawpush.cli import main
from strawpush.control import ControlContext, ControlObservation, run_push
from strawpush.control.base import OpenLoop
from strawpush.control.dfpc import DFPCController
from strawpush.control.pd import PDController
from strawpush.control.predictors import LocationPredictor
from strawpush.core.delays import delay_from
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.models.checkpoints import load_model, read_trained_on
from strawpush.models.clm import predict_mm
from strawpush.models.locpred import LocPredStep
from strawpush.models.tfm_eval import rollout
from strawpush.models.weights import sha256_file, weights_path
from strawpush.task.push import PushTask, TaskOptions

#: the documented inputs and outputs (docs/models.md, "ONNX files") of the shipped models'
#: files for the default d-FPC (context 5, horizon 10, 5 frames read with no loop delay)
CLM_IO = ([("x", ["n", 3, 64, 64])], [("mm", ["n"])])
STEP_IO = (
    [
        ("gx0", [1, 64, 16, 16]),
        ("gxm", [3, 64, 16, 16]),
        ("x_new", [1, 3, 64, 64]),
        ("x_prev", [1, 3, 64, 64]),
        ("x_base", [1, 3, 64, 64]),
        ("poses", [15, 6]),
        ("ref", [1, 3, 64, 64]),
    ],
    [("mm", [6]), ("gx_new", [2, 64, 16, 16])],
)
LOCPRED_IO = (
    [("loc", ["n", 5]), ("past", ["n", 5, 6]), ("plan", ["n", 10, 6])],
    [("mm", ["n", 10])],
)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("onnx")
    assert main(["models", "export", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def push():
    t = PushTask(TaskOptions(zone=3, duration=1.0, distance=0.03))
    return t, run_push(t.setup, OpenLoop(), keep_images=True)


def _io(sess):
    return (
        [(v.name, v.shape) for v in sess.get_inputs()],
        [(v.name, v.shape) for v in sess.get_outputs()],
    )


def test_files_run_in_plain_onnxruntime_and_give_the_torch_models_numbers(exported, push):
    """Plain onnxruntime (no strawpush code) on the files: the documented names and shapes;
    on real frames the CLM within 1e-3 mm of CLMNet's forward and the step within 1e-3 mm of
    the TFM's rollout read by the CLM (float32 kernels of two runtimes)."""
    manifest = json.loads((exported / "models.json").read_text())
    assert not list(exported.glob("*.tmp"))
    sessions = {}
    for name, io in (
        ("clm.onnx", CLM_IO),
        ("dfpc_step.onnx", STEP_IO),
        ("locpred.onnx", LOCPRED_IO),
    ):
        entry = manifest["files"][name]
        assert entry["sha256"] == sha256_file(exported / name)
        assert entry["opset"] >= 17 and manifest["strawpush_version"]
        sess = sessions[name] = ort.InferenceSession(str(exported / name))
        assert _io(sess) == tuple(map(list, io))
        doc = (
            [(v["name"], v["shape"]) for v in entry["inputs"]],
            [(v["name"], v["shape"]) for v in entry["outputs"]],
        )
        assert doc == _io(sess)
        assert all(v["dtype"] == "float32" and v["meaning"] for v in entry["inputs"])
    w = manifest["files"]["dfpc_step.onnx"]["weights"]
    assert w["tfm"]["sha256"] == sha256_file(weights_path("tfm", None))
    _, log = push
    clm, tfm = load_model("clm").net.float(), load_model("tfm").net
    x = torch.from_numpy(log.tactile.transpose(0, 3, 1, 2).astype(np.float32) / 255.0)
    r = torch.from_numpy(log.reference_image.transpose(2, 0, 1).astype(np.float32) / 255.0)
    got = sessions["clm.onnx"].run(None, {"x": (x - r).numpy()})[0]
    assert np.abs(got - predict_mm(clm, x - r).numpy()).max() < 1e-3
    assert np.ptp(got) > 1.0  # the frames touch: the locations move
    # the step at frame k: the window k-c+1..k, the horizon planned from k + 1
    cell = tfm.cells[0]
    e2 = tfm.feedback.out_channels
    wx, b, pad = cell.conv.weight[:, :e2], cell.conv.bias, cell.conv.padding
    p = torch.from_numpy(log.ee_pose.astype(np.float32))
    plan = torch.from_numpy(log.planned_pose.astype(np.float32))
    worst, c = 0.0, tfm.context
    with torch.inference_mode():
        for k in range(40, len(x) - 11, 7):
            gx = [
                F.conv2d(tfm.encode(x[j : j + 1], x[j - 1 : j]), wx, b, padding=pad)
                for j in range(k - c + 1, k)
            ]
            gx0 = F.conv2d(
                tfm.encode(x[k - c + 1 : k - c + 2], x[k - c + 1 : k - c + 2]), wx, b, padding=pad
            )
            base = k - c + 1 + tfm.skip_base(c)[0]
            feeds = {
                "gx0": gx0.numpy(),
                "gxm": torch.cat(gx[1:]).numpy(),
                "x_new": x[k : k + 1].numpy(),
                "x_prev": x[k - 1 : k].numpy(),
                "x_base": x[base : base + 1].numpy(),
                "poses": torch.cat([p[k - c + 1 : k + 1], plan[k + 1 : k + 11]]).numpy(),
                "ref": r[None].numpy(),
            }
            mm = sessions["dfpc_step.onnx"].run(["mm"], feeds)[0]
            win = slice(k - c + 1, k + 1)
            pred = rollout(tfm, x[None, win], p[None, win], plan[None, k + 1 : k + 11])[0]
            want = predict_mm(clm, torch.cat([x[k : k + 1], pred[:5]]) - r).numpy()
            worst = max(worst, float(np.abs(mm - want).max()))
    assert worst < 1e-3, worst


def test_locpred_file_gives_what_dfpc_predicts_with_it(exported, push):
    """Plain onnxruntime on locpred.onnx (the shipped location predictor and its features in one
    graph), batched over the windows of a real push with the CLM's readings: within 1e-3 mm of
    LocationPredictor.predict_mm (numpy, float64: what d-FPC runs) and of LocPredStep in
    PyTorch on the same inputs; its weights record is the shipped file's."""
    entry = json.loads((exported / "models.json").read_text())["files"]["locpred.onnx"]
    assert entry["weights"]["locpred"]["sha256"] == sha256_file(weights_path("locpred", None))
    assert entry["metadata"] == {"context": 5, "horizon": 10}
    _, log = push
    clm = load_model("clm").net.float()
    x = torch.from_numpy(log.tactile.transpose(0, 3, 1, 2).astype(np.float32) / 255.0)
    r = torch.from_numpy(log.reference_image.transpose(2, 0, 1).astype(np.float32) / 255.0)
    with torch.no_grad():
        loc = predict_mm(clm, x - r).double().numpy()
    pred, c, h = LocationPredictor(10), 5, 10
    ks = range(c - 1, len(loc) - h - 1, 3)
    feeds = {
        "loc": np.stack([loc[k - c + 1 : k + 1] for k in ks]),
        "past": np.stack([log.ee_pose[k - c + 1 : k + 1] for k in ks]),
        "plan": np.stack([log.planned_pose[k + 1 : k + 1 + h] for k in ks]),
    }
    pred.reset(None, None)  # type: ignore[arg-type]  # it keeps readings and poses only
    want = []
    for i in range(len(ks)):  # what d-FPC computes, window by window (the last c observed)
        for j in range(c):
            pred.observe(log.tactile[0], feeds["past"][i, j], feeds["loc"][i, j])
        assert pred.ready
        want.append(pred.predict_mm(feeds["plan"][i]))
    f32 = {k: v.astype(np.float32) for k, v in feeds.items()}
    got = ort.InferenceSession(str(exported / "locpred.onnx")).run(None, f32)[0]
    with torch.no_grad():
        net = load_model("locpred").net.float()
        ref = LocPredStep(net)(*(torch.from_numpy(f32[k]) for k in ("loc", "past", "plan")))
    assert got.shape == (len(ks), h)
    assert np.abs(got - np.array(want)).max() < 1e-3
    assert np.abs(got - ref.numpy()).max() < 1e-3
    assert np.ptp(got) > 1.0 and np.abs(got - feeds["loc"][:, -1:]).max() > 0.1  # it moves


def _actions(ctrl, task, log, delay=None):
    ctx = ControlContext(log.reference_image, task.trajectory, delay=delay_from(delay))
    ctrl.reset(ctx)
    obs = (
        ControlObservation(k, log.tactile[k], log.ee_pose[k], log.planned_pose[k])
        for k in range(log.n_steps)
    )
    return np.array([ctrl.act(o) for o in obs])


@pytest.mark.filterwarnings("ignore::strawpush.core.errors.TrainingConditionWarning")
def test_controllers_run_from_the_files_with_the_weights_actions(exported, push):
    """On a recorded open-loop push PD and d-FPC from the exported folder act as from the .pt
    weights: PD's rates to 1e-5 rad/s, d-FPC's identical (the CLM's and the step's graphs are
    the same bytes, and the step runs every frame through its graph either way)."""
    task, log = push
    pd_w, pd_f = PDController(), PDController(clm=str(exported))
    assert pd_f.estimator.net is None and pd_f.estimator.file == exported / "clm.onnx"
    np.testing.assert_allclose(_actions(pd_f, task, log), _actions(pd_w, task, log), atol=1e-5)
    d_w, d_f = DFPCController(), DFPCController(tfm=str(exported), clm=str(exported))
    assert d_f.tfm.net is None
    records = [{m.role: m.trained_on for m in d.conditions.models} for d in (d_f, d_w)]
    assert records[0] == records[1]  # the files carry the weights' training records
    a_w, a_f = _actions(d_w, task, log), _actions(d_f, task, log)
    assert np.abs(a_w).max() > 0.01  # it acted
    np.testing.assert_array_equal(a_f, a_w)
    assert read_trained_on("tfm", exported) == read_trained_on("tfm", None)


def test_exported_files_refusals(exported, push, tmp_path):
    task, log = push
    with pytest.raises(ConfigError, match="give clm the same folder") as e:
        DFPCController(tfm=str(exported))
    assert e.value.param == "clm"
    with pytest.raises(ConfigError, match="delay of 4 frames") as e:
        _actions(DFPCController(tfm=str(exported), clm=str(exported)), task, log, "lab")
    assert e.value.param == "delay"
    # a file changed after the export is refused, naming it
    bad = tmp_path / "bad"
    bad.mkdir()
    for f in exported.iterdir():
        (bad / f.name).write_bytes(f.read_bytes())
    with open(bad / "clm.onnx", "r+b") as f:
        f.seek(100)
        f.write(b"\0\0\0\0")
    with pytest.raises(DatasetError, match=r"clm\.onnx: its sha256"):
        PDController(clm=str(bad))
    # a run folder is not overwritten into an export (its spec would change meaning)
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "best.pt").write_bytes(b"")
    assert main(["models", "export", "--out", str(tmp_path / "run")]) == 2
    assert not (tmp_path / "run" / "models.json").exists()
