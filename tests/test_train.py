"""The generic trainer (strawpush.models.train): config, resume, early stopping, checkpoints,
and the CLI plumbing, with the CLM on a tiny synthetic set and a dummy task."""

from __future__ import annotations

import dataclasses
import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from strawpush.cli import main
from strawpush.core.errors import ConfigError, DatasetError

torch = pytest.importorskip("torch")

from strawpush.core.config import parse_set  # noqa: E402
from strawpush.models import train as T  # noqa: E402
from strawpush.models.checkpoints import (  # noqa: E402
    CHECKPOINT_FORMAT,
    export_checkpoint,
    load_model,
)
from strawpush.models.clm_task import CLMTask  # noqa: E402
from strawpush.models.tasks import (  # noqa: E402
    CLMConfig,
    TrainConfig,
    TrainTask,
    get_task,
    run_config,
    trainer_default,
)
from synthetic_data import make_clm  # noqa: E402

TINY = {"hidden": [32, 8], "channels": [4, 8], "batch": 16, "clm_repeat": 1, "noise_grey": 0.0}


def quiet(_msg: str) -> None:
    pass


@pytest.fixture(scope="module")
def clm_dir(tmp_path_factory):
    return make_clm(tmp_path_factory.mktemp("trn") / "clm", shards=(40, 40)).root


def run_train(data, out, **over):
    return T.train(CLMTask(), [data], out, {**TINY, **over}, threads=1, progress=False, log=quiet)


def history(run: Path) -> dict:
    return json.loads((run / "history.json").read_text())


# ------------------------------------------------------------------------------------------------
# config
# ------------------------------------------------------------------------------------------------
def test_run_config_overrides_and_errors(clm_dir):
    cfg = run_config(CLMConfig.from_dict({"lr": 1, "hidden": [16, 4]}), "clm", [clm_dir])
    assert cfg["lr"] == 1.0 and isinstance(cfg["lr"], float)
    assert cfg["hidden"] == [16, 4] and cfg["model"] == "clm"
    assert cfg["data"] == [str(Path(clm_dir).resolve())]
    assert cfg["epochs"] == 14 and TrainConfig().epochs == 10  # the task's own default
    with pytest.raises(ConfigError, match=r"unknown key\(s\) clm.nope; allowed in \[clm\]: epochs"):
        CLMConfig.from_dict({"nope": 1})
    for k in ("model", "data"):  # the task and the data set them, not the config
        with pytest.raises(ConfigError, match=f"unknown key\\(s\\) clm.{k}"):
            CLMConfig.from_dict({k: "x"})
    with pytest.raises(ConfigError, match=r"clm\.epochs must be an integer"):
        CLMConfig(epochs=1.5)
    with pytest.raises(ConfigError, match=r"clm\.lr must be > 0"):
        CLMConfig(lr=-1.0)
    with pytest.raises(ConfigError, match=r"clm\.lr_schedule must be one of constant, cosine"):
        CLMConfig(lr_schedule="step")
    assert parse_set(["a=1", "b=[1, 2]", "c=abc"]) == {"a": 1, "b": [1, 2], "c": "abc"}
    with pytest.raises(ConfigError, match="key=value"):
        parse_set(["novalue"])
    with pytest.raises(ConfigError, match="set: a is given twice"):
        parse_set(["a=1", "a=2"])
    with pytest.raises(ConfigError, match="set: epochs is given twice"):
        parse_set(["epochs=1"], given=["epochs"])


def test_get_task():
    assert get_task("clm").name == "clm"
    with pytest.raises(ConfigError, match="model must be one of"):
        get_task("xyz")


# ------------------------------------------------------------------------------------------------
# resume, refusal, early stopping
# ------------------------------------------------------------------------------------------------
def test_resume_continues_and_matches_an_uninterrupted_run(clm_dir, tmp_path):
    a = tmp_path / "a"
    s1 = run_train(clm_dir, a, epochs=1)
    assert s1["epochs_done"] == 1 and s1["resumed_from"] == 0
    h1 = history(a)
    assert [e["epoch"] for e in h1["epochs"]] == [1]
    for f in ("last.pt", "best.pt", "config.json", "history.json"):
        assert (a / f).is_file()
    s2 = run_train(clm_dir, a, epochs=2)
    assert s2["resumed_from"] == 1 and s2["epochs_done"] == 2
    h2 = history(a)
    assert [e["epoch"] for e in h2["epochs"]] == [1, 2]
    assert h2["epochs"][0] == h1["epochs"][0]  # epoch 1 kept as it was, not redone
    assert h2["epochs"][1]["started_at"] >= h1["epochs"][0]["finished_at"]
    # the same command again does nothing
    s3 = run_train(clm_dir, a, epochs=2)
    assert s3["epochs_done"] == 2 and history(a)["epochs"] == h2["epochs"]
    # 1 + 1 epochs train exactly like 2 epochs in one go
    b = tmp_path / "b"
    run_train(clm_dir, b, epochs=2)
    ka = torch.load(a / "last.pt", weights_only=True)
    kb = torch.load(b / "last.pt", weights_only=True)
    for k, v in ka["state_dict"].items():
        assert torch.equal(v, kb["state_dict"][k]), k
    assert ka["epoch"] == 2 and ka["format"] == CHECKPOINT_FORMAT and ka["model"] == "clm"
    assert set(ka) >= {"optimizer", "rng", "best_val", "best_epoch", "config"}
    assert json.loads((a / "config.json").read_text())["epochs"] == 2


def test_different_config_on_same_run_is_refused(clm_dir, tmp_path):
    run_train(clm_dir, tmp_path / "r", epochs=1)
    with pytest.raises(ConfigError, match=r"different config.*lr: 0.001 -> 0.01"):
        run_train(clm_dir, tmp_path / "r", epochs=1, lr=1e-2)
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "x.txt").write_text("x")
    with pytest.raises(ConfigError, match="not a strawpush run folder"):
        run_train(clm_dir, tmp_path / "foreign", epochs=1)


@dataclasses.dataclass(frozen=True)
class ConstantConfig(TrainConfig):
    batch: int = trainer_default("batch", 4)
    patience: int = trainer_default("patience", 1)


class ConstantTask:
    """A task whose validation loss never improves: early stopping must end it."""

    name = "dummy"
    model_type = torch.nn.Linear
    config_type = ConstantConfig

    def build_model(self, cfg):
        return torch.nn.Linear(2, 1)

    def datasets(self, data, cfg):
        cfg["stat"] = np.array([1.5, 2.0])  # a derived value (like normalisation statistics)
        ds = [{"x": torch.ones(2)} for _ in range(8)]
        return ds, ds

    def loss(self, model, batch, cfg):
        out = model(batch["x"])
        return out.sum() * 0.0 + 1.0, {"dummy": 2.0}

    def evaluate(self, model, data, cfg, out_dir):
        return {}

    def check_data(self, data, cfg):
        pass

    def table(self, figures):
        return ""


def test_early_stopping_and_protocol(tmp_path):
    task = ConstantTask()
    assert isinstance(task, TrainTask)
    s = T.train(task, [tmp_path], tmp_path / "run", threads=1, progress=False, log=quiet)
    assert s["epochs_done"] == 2 and s["best_epoch"] == 1
    assert "early stop" in s["stopped"]
    h = history(tmp_path / "run")
    assert len(h["epochs"]) == 2 and h["epochs"][0]["val"]["dummy"] == pytest.approx(2.0)
    assert "early stop" in h["stopped"]
    ck = torch.load(tmp_path / "run" / "last.pt", weights_only=True)
    assert ck["config"]["stat"] == [1.5, 2.0] and ck["derived_keys"] == ["stat"]
    assert json.loads((tmp_path / "run" / "config.json").read_text())["stat"] == [1.5, 2.0]
    # more patience on the same run continues it (the derived key is not a config change)
    s = T.train(
        task, [tmp_path], tmp_path / "run", {"patience": 2}, threads=1, progress=False, log=quiet
    )
    assert s["epochs_done"] == 3 and s["resumed_from"] == 2


def test_time_limit_stops_between_epochs(tmp_path, monkeypatch):
    clock = iter(np.arange(0.0, 1e4, 40.0))  # every monotonic() call advances 40 s
    monkeypatch.setattr(T.time, "monotonic", lambda: float(next(clock)))
    s = T.train(
        ConstantTask(),
        [tmp_path],
        tmp_path / "run",
        {"patience": 0},
        max_minutes=3.0,
        threads=1,
        progress=False,
        log=quiet,
    )
    assert "time limit" in s["stopped"] and 1 <= s["epochs_done"] < 10


# ------------------------------------------------------------------------------------------------
# checkpoints
# ------------------------------------------------------------------------------------------------
def test_foreign_missing_and_wrong_model_checkpoints(clm_dir, tmp_path):
    run = tmp_path / "run"
    run_train(clm_dir, run, epochs=1)
    with pytest.raises(DatasetError, match="does not exist"):
        load_model("clm", tmp_path / "nothing")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(np.random.default_rng(0).bytes(1000))
    with pytest.raises(DatasetError, match="not a strawpush checkpoint"):
        load_model("clm", junk)
    plain = tmp_path / "plain.pt"
    torch.save({"state_dict": {}}, plain)
    with pytest.raises(DatasetError, match="no 'strawpush-checkpoint' tag"):
        load_model("clm", plain)
    ck = torch.load(run / "best.pt", weights_only=True)
    ck["model"] = "tfm"
    torch.save(ck, tmp_path / "tfm.pt")
    with pytest.raises(ConfigError, match="holds a 'tfm' model, not a 'clm' one"):
        load_model("clm", tmp_path / "tfm.pt")
    # through the CLI: exit code 2 and the message
    assert main(["evaluate", "clm", str(tmp_path / "tfm.pt"), "--data", str(clm_dir)]) == 2
    assert main(["evaluate", "clm", str(junk), "--data", str(clm_dir)]) == 2
    # weights that do not fit the config
    ck = torch.load(run / "best.pt", weights_only=True)
    ck["config"]["hidden"] = [64, 8]
    torch.save(ck, tmp_path / "bad.pt")
    with pytest.raises(DatasetError, match="do not fit"):
        load_model("clm", tmp_path / "bad.pt")


def test_export_slim_half(clm_dir, tmp_path):
    run = tmp_path / "run"
    run_train(clm_dir, run, epochs=1)
    n = export_checkpoint(run, tmp_path / "slim.pt", "clm", half=True, extra={"note": "x"})
    full = (run / "best.pt").stat().st_size
    assert n < full / 2
    ck = torch.load(tmp_path / "slim.pt", weights_only=True)
    assert "optimizer" not in ck and ck["note"] == "x"
    assert all(v.dtype == torch.float16 for v in ck["state_dict"].values() if v.is_floating_point())
    model, _, _, _cfg = load_model("clm", tmp_path / "slim.pt")
    assert next(model.parameters()).dtype == torch.float32 and not model.training


# ------------------------------------------------------------------------------------------------
# CLI
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("model", "epochs", "lr"), [("clm", 14, "0.001"), ("tfm", 20, "0.0001")])
def test_train_flags_show_the_models_defaults_from_its_config(model, epochs, lr, capsys):
    with pytest.raises(SystemExit):
        main(["train", model, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"default: {epochs})" in text and f"(> 0; default: {lr})" in text
    assert "lr_schedule" in text  # --set names the other keys


def test_cli_train_refuses_a_key_given_twice(clm_dir, tmp_path, capsys):
    argv = ["train", "clm", "--data", str(clm_dir), "--out", str(tmp_path / "r"), "--epochs", "2"]
    assert main([*argv, "--set", "epochs=3"]) == 2
    assert "set: epochs is given twice" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_cli_train_and_evaluate(clm_dir, tmp_path, capsys):
    run = tmp_path / "run"
    argv = [
        "train",
        "clm",
        "--data",
        str(clm_dir),
        "--out",
        str(run),
        "--epochs",
        "1",
        "--batch",
        "16",
        "--threads",
        "1",
        "--no-progress",
        "--set",
        "hidden=[32,8]",
        "--set",
        "clm_repeat=1",
    ]
    assert main(argv) == 0
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["epochs"] == 1 and cfg["batch"] == 16 and cfg["hidden"] == [32, 8]
    assert main([*argv[:-4], "--set", "hidden=[16,8]", "--set", "clm_repeat=1"]) == 2
    assert "hidden: [32, 8] -> [16, 8]" in capsys.readouterr().err
    assert (
        main(
            [
                "train",
                "clm",
                "--data",
                str(clm_dir),
                "--out",
                str(tmp_path / "x"),
                "--set",
                "bogus=1",
            ]
        )
        == 2
    )
    js = tmp_path / "eval.json"
    assert main(["evaluate", "clm", str(run), "--data", str(clm_dir), "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert "MAE mm" in out and "zone" in out
    assert json.loads(js.read_text())["model"] == "clm"


# ------------------------------------------------------------------------------------------------
# a crafted checkpoint runs nothing
# ------------------------------------------------------------------------------------------------
class _RunsCode:
    """Unpickling this calls ``os.system`` (or ``exec``): what a crafted .pt would do."""

    def __init__(self, marker: Path, how: str):
        self.marker, self.how = marker, how

    def __reduce__(self):
        if self.how == "system":
            return (os.system, (f"touch {self.marker}",))
        return (exec, (f"open({str(self.marker)!r}, 'w').write('ran')",))


@pytest.mark.parametrize("how", ["system", "exec"])
def test_a_crafted_checkpoint_is_refused_by_every_loader_before_it_runs(clm_dir, tmp_path, how):
    from strawpush.control.dfpc import DFPCController
    from strawpush.control.perception import ContactEstimator
    from strawpush.models.checkpoints import read_checkpoint
    from strawpush.models.clm import export_pruned

    marker = tmp_path / "ran"
    evil = tmp_path / "evil.pt"
    payload = {
        "format": CHECKPOINT_FORMAT,
        "format_version": 1,
        "model": "clm",
        "config": {},
        "state_dict": {},
        "x": _RunsCode(marker, how),
    }
    torch.save(payload, evil)
    raw = tmp_path / "evil_pickle.pt"  # a plain pickle, not torch's zip format
    with open(raw, "wb") as f:
        pickle.dump(_RunsCode(marker, how), f)
    assert not marker.exists()
    for path in (evil, raw):
        loaders = [
            lambda p: read_checkpoint(p),
            lambda p: load_model("clm", p),  # the CLM checkpoint
            lambda p: load_model("tfm", p),  # the TFM checkpoint
            lambda p: export_checkpoint(p, tmp_path / "slim.pt", "clm"),
            lambda p: ContactEstimator(p),
            lambda p: DFPCController(tfm=p),
            lambda p: export_pruned(p, [clm_dir], tmp_path / "pruned.pt"),
            lambda p: T.train(CLMTask(), [clm_dir], tmp_path / "new", TINY, init=p, log=quiet),
        ]
        for load in loaders:
            with pytest.raises(DatasetError, match="not a strawpush checkpoint") as e:
                load(path)
            assert str(path) in str(e.value)
            assert not marker.exists()
        assert not (tmp_path / "new").exists()  # a refused init leaves no run folder behind
        assert "refused" in str(read_or_error(read_checkpoint, path))
        # a run folder whose last.pt was replaced: resuming refuses it
        run = tmp_path / f"run_{path.stem}"
        run.mkdir()
        (run / "last.pt").write_bytes(path.read_bytes())
        with pytest.raises(DatasetError, match="not a strawpush checkpoint"):
            T.train(CLMTask(), [clm_dir], run, TINY, threads=1, progress=False, log=quiet)
        assert main(["evaluate", "clm", str(path), "--data", str(clm_dir)]) == 2
        assert not marker.exists()
    assert not marker.exists()


def read_or_error(fn, *args):
    try:
        return fn(*args)
    except DatasetError as e:
        return e
