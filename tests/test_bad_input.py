"""Bad input to the command line: outputs that point into what a command reads, sizes without
bounds, threads, and the one-line errors (no traceback, exit code 2, nothing finished lost).

Each test is the probe of one finding: it fails on the code before the fix.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import pytest

from strawpush.cli import main
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.core.files import check_out_file, make_dir, read_json, refuse_inside
from synthetic_data import NO_CONDITIONS, make_clm

torch = pytest.importorskip("torch")

from strawpush.models import train as T  # noqa: E402
from strawpush.models.checkpoints import load_model  # noqa: E402
from strawpush.models.clm_task import CLMTask  # noqa: E402
from strawpush.models.tasks import MAX_PARAMETERS, CLMConfig, TFMConfig  # noqa: E402
from strawpush.models.tfm_task import TFMTask  # noqa: E402

TINY = {"hidden": [32, 8], "channels": [4, 8], "batch": 16, "clm_repeat": 1, "noise_grey": 0.0}
QUICK_BENCH = ["bench", "--tables", "I", "--zones", "3", "--controllers", "open_loop"]
QUICK_BENCH += ["--trials", "1", "--no-plots", "--no-progress"]


def _quiet(_msg: str) -> None:
    pass


def _digest(root: Path) -> dict[str, str]:
    """Every file under ``root`` (or ``root`` itself) -> its sha256: nothing may change."""
    files = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file())
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


def _one_line_error(capsys, cmd: str) -> str:
    """The stderr of a failed command: one line ``strawpush CMD: error: ...``, no traceback."""
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"strawpush {cmd}: error: "), err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture(scope="module")
def clm_dir(tmp_path_factory):
    return make_clm(tmp_path_factory.mktemp("bad") / "clm", shards=(40, 40)).root


@pytest.fixture(scope="module")
def clm_run(clm_dir, tmp_path_factory):
    run = tmp_path_factory.mktemp("bad_run") / "run"
    T.train(CLMTask(), [clm_dir], run, {**TINY, "epochs": 1}, threads=1, progress=False, log=_quiet)
    return run


def _tfm_checkpoint(path: Path, **over) -> Path:
    """A slim TFM checkpoint (random weights of a small config) with ``over`` in its config."""
    task = TFMTask()
    cfg = task.config_type().to_dict()
    model = task.build_model(cfg)
    ck = {
        "format": "strawpush-checkpoint",
        "format_version": 1,
        "model": "tfm",
        "config": {**cfg, "trained_on": NO_CONDITIONS, **over},
        "state_dict": model.state_dict(),
    }
    torch.save(ck, path)
    return path


# --- 1. an output may not point inside what the command reads ----------------------------------
def test_refuse_inside_resolves_symlinks(tmp_path):
    data = tmp_path / "data"
    (data / "meta").mkdir(parents=True)
    (tmp_path / "link").symlink_to(data / "meta")
    for out in (data, data / "meta" / "info.json", tmp_path / "link" / "info.json"):
        with pytest.raises(ConfigError, match="points inside") as e:
            refuse_inside(out, data, param="json")
        assert e.value.param == "json"
    refuse_inside(tmp_path / "report.json", data, None, param="json")  # outside: fine
    refuse_inside(None, data, param="json")
    # a file input: only that file itself is refused
    with pytest.raises(ConfigError):
        refuse_inside(data / "meta", data / "meta", param="out")


@pytest.mark.parametrize(
    "argv",
    [
        ["validate", "{ds}", "--json", "{ds}/meta/info.json"],
        ["validate", "{ds}", "--json", "{ds}/report.json"],
        ["info", "{ds}", "--json", "{ds}/episodes/episode_000000.h5"],
        ["info", "{ds}", "--hist", "{ds}/episodes/episode_000000.h5"],
        ["info", "{ds}", "--json", "{link}/info.json"],  # through a symlink into the dataset
    ],
)
def test_dataset_reports_may_not_overwrite_the_dataset(argv, push_ds, tmp_path, capsys):
    ds = push_ds.root
    (tmp_path / "link").symlink_to(ds / "meta")
    before = _digest(ds)
    args = [a.format(ds=ds, link=tmp_path / "link") for a in argv]
    assert main(["dataset", *args]) == 2
    line = _one_line_error(capsys, "dataset")
    assert "points inside" in line and f"({args[2]})" in line
    assert _digest(ds) == before  # nothing written, nothing replaced


def test_evaluate_outputs_may_not_point_into_the_data_or_the_run(clm_run, clm_dir, capsys):
    before = {**_digest(clm_dir), **_digest(clm_run)}
    base = ["evaluate", "clm", str(clm_run), "--data", str(clm_dir), "--device", "cpu"]
    for extra in (
        ["--json", str(clm_dir / "meta" / "info.json")],
        ["--out", str(clm_dir / "plots")],
        ["--json", str(clm_run / "best.pt")],
        ["--json", str(clm_run / "config.json")],
    ):
        assert main([*base, *extra]) == 2
        line = _one_line_error(capsys, "evaluate")
        assert "points inside" in line and f"({extra[0]})" in line
    assert {**_digest(clm_dir), **_digest(clm_run)} == before
    assert not (clm_dir / "plots").exists()


def test_train_out_may_not_be_the_data_folder_or_inside_it(clm_dir, capsys):
    before = _digest(clm_dir)
    for out in (clm_dir, clm_dir / "run"):
        argv = ["train", "clm", "--data", str(clm_dir), "--out", str(out), "--threads", "1"]
        assert main(argv) == 2
        assert "points inside" in _one_line_error(capsys, "train")
    assert _digest(clm_dir) == before and not (clm_dir / "run").exists()


@pytest.mark.parametrize("flag", ["--json", "--csv"])
def test_bench_copies_may_not_point_into_the_bench_folder(flag, tmp_path, capsys, monkeypatch):
    import strawpush.cli.bench as cli_bench

    def no_bench(*a, **k):
        raise AssertionError("the benchmark ran")

    monkeypatch.setattr(cli_bench, "run_bench", no_bench)
    out = tmp_path / "bench"
    for target in (out / "trials" / "I_single_linear_zone3_open_loop_0.json", out / "results.json"):
        assert main([*QUICK_BENCH, "--out", str(out), flag, str(target)]) == 2
        assert "points inside" in _one_line_error(capsys, "bench")
    assert not out.exists()


def test_latency_json_may_not_overwrite_the_weights_it_times(clm_run, capsys):
    before = _digest(clm_run)
    pt = clm_run / "best.pt"
    argv = ["latency", "--clm", str(pt), "--tfm", "random", "--json", str(pt), "--repeats", "1"]
    assert main(argv) == 2
    assert "points inside" in _one_line_error(capsys, "latency")
    assert _digest(clm_run) == before


# --- 2. every size has a stated upper bound, checked before anything is allocated ---------------
def test_sweep_scene_values_are_checked_before_any_trial(tmp_path, capsys, monkeypatch):
    import strawpush.bench.run as runner

    def no_trials(*a, **k):
        raise AssertionError("trials ran")

    monkeypatch.setattr(runner, "run_tasks", no_trials)
    out = tmp_path / "sweep"
    argv = ["sweep", "pd", "--grid", "scene.hold=0.1,1000000", "--out", str(out)]
    assert main(argv) == 2
    line = _one_line_error(capsys, "sweep")
    assert "sweep point 1" in line and "hold" in line and "[0, 5] s" in line
    assert not out.exists()
    # the benchmark's own configuration checks its scene values too
    from strawpush.bench.experiments import BenchConfig

    with pytest.raises(ConfigError, match=r"hold must be in \[0, 5\] s") as e:
        BenchConfig(scene={"hold": 1e6})
    assert e.value.param == "scene"


def test_sweep_size_is_bounded(tmp_path, capsys):
    from strawpush.bench.sweep import MAX_POINTS, sweep_points

    x = str(tmp_path / "x")
    vals = ",".join(str(i) for i in range(1, 201))
    grids = [f"pd.kp={vals}", f"pd.kd={vals}"]  # 40 000 points
    with pytest.raises(ConfigError, match=rf"40000 points; a sweep has at most {MAX_POINTS}"):
        sweep_points(grids)
    assert main(["sweep", "pd", "--grid", grids[0], "--grid", grids[1], "--out", x]) == 2
    assert f"at most {MAX_POINTS}" in _one_line_error(capsys, "sweep")
    argv = ["sweep", "pd", "--random", "100000000", "--range", "pd.kp=1:2", "--out", x]
    assert main(argv) == 2
    assert f"[0, {MAX_POINTS}]" in _one_line_error(capsys, "sweep")
    assert main(["sweep", "pd", "--grid", "pd.kp=1", "--fix", "pd.kd=[1", "--out", x]) == 2
    assert "(--fix)" in _one_line_error(capsys, "sweep")
    assert not Path(x).exists()


def test_bench_and_demo_trials_are_bounded_before_anything_runs(tmp_path, capsys, monkeypatch):
    from strawpush.bench import demo
    from strawpush.bench.experiments import MAX_TRIALS

    monkeypatch.setattr(demo, "record_push", lambda *a, **k: pytest.fail("a push ran"))
    assert main(["demo", "--out", str(tmp_path / "d"), "--trials", "100000000"]) == 2
    assert f"[1, {MAX_TRIALS}]" in _one_line_error(capsys, "demo")
    assert not (tmp_path / "d").exists()
    assert main(["bench", "--trials", str(MAX_TRIALS + 1), "--out", str(tmp_path / "b")]) == 2
    assert f"[1, {MAX_TRIALS}]" in _one_line_error(capsys, "bench")


@pytest.mark.parametrize(
    "over, match",
    [
        ({"hidden": [1e6, 1e6]}, r"clm\.hidden\[0\] must be an integer, got 1000000\.0"),
        ({"hidden": [10**6, 10]}, r"clm\.hidden\[0\] must be in \[1, 4096\], got 1000000"),
        ({"channels": [8, 100000]}, r"clm\.channels\[1\] must be in \[1, 256\]"),
        ({"channels": [8] * 9}, r"clm.channels must be a list of 1 to 4 sizes"),
        ({"image_shape": [4096, 4096, 3]}, r"clm\.image_shape\[0\] must be in \[1, 512\]"),
        ({"hidden": [4096, 4096], "channels": [256]}, f"at most {MAX_PARAMETERS:,}"),
        ({"hidden": "big"}, r"hidden must be a list"),
    ],
)
def test_clm_config_sizes_are_bounded_for_train_and_load(over, match, clm_run, tmp_path):
    with pytest.raises(ConfigError, match=match):
        CLMConfig.from_dict(over)  # train: before any data is read
    ck = torch.load(clm_run / "best.pt", weights_only=True)
    ck["config"].update(over)
    torch.save(ck, tmp_path / "big.pt")
    with pytest.raises(DatasetError, match=match) as e:  # load: before the network is built
        load_model("clm", tmp_path / "big.pt")
    assert str(tmp_path / "big.pt") in str(e.value)


@pytest.mark.parametrize(
    "over, match",
    [
        ({"hidden": [1e6]}, r"tfm\.hidden\[0\] must be an integer, got 1000000\.0"),
        ({"hidden": [1000]}, r"tfm\.hidden\[0\] must be in \[1, 256\], got 1000"),
        ({"context": 1000}, r"tfm\.context must be in \[1, 64\]"),
        ({"horizon": 10**9}, r"tfm\.horizon must be in \[1, 64\]"),
        ({"enc_channels": [8, 4096]}, r"tfm\.enc_channels\[1\] must be in \[1, 256\]"),
        ({"dec_channels": [4096, 8]}, r"tfm\.dec_channels\[0\] must be in \[1, 256\]"),
        ({"kernel": 99}, r"tfm\.kernel must be in \[1, 7\]"),
        ({"kernel": 4}, r"TFM: kernel must be odd"),
        ({"hidden": [256] * 4, "kernel": 7}, f"at most {MAX_PARAMETERS:,}"),
    ],
)
def test_tfm_config_sizes_are_bounded_for_train_and_load(over, match, tmp_path):
    with pytest.raises(ConfigError, match=match):
        TFMConfig.from_dict(over)
    pt = _tfm_checkpoint(tmp_path / "tfm.pt", **over)
    with pytest.raises(DatasetError, match=match):
        load_model("tfm", pt)


def test_train_sizes_and_durations_have_upper_bounds(clm_dir, tmp_path, capsys):
    base = ["train", "clm", "--data", str(clm_dir), "--out", str(tmp_path / "r")]
    for extra, flag, bound in (
        (["--epochs", "10000000"], "--epochs", "[1, 100000]"),
        (["--batch", "10000000"], "--batch", "[1, 65536]"),
        (["--workers", "100000"], "--workers", "[0, 256]"),
        (["--max-minutes", "1e9"], "--max-minutes", "(0, 10080] min"),
        (["--max-minutes", "nan"], "--max-minutes", "(0, 10080] min"),
        (["--set", "hidden=[1000000,1000000]"], "", "[1, 4096]"),
    ):
        assert main([*base, *extra]) == 2
        line = _one_line_error(capsys, "train")
        assert bound in line and flag in line
    assert not (tmp_path / "r").exists()


# --- 3. one threads rule ---------------------------------------------------------------------
@pytest.mark.parametrize("threads", ["0", "-1", "100000"])
def test_train_and_latency_share_one_threads_rule(threads, clm_dir, tmp_path, capsys):
    train = ["train", "clm", "--data", str(clm_dir), "--out", str(tmp_path / "r")]
    assert main([*train, "--threads", threads]) == 2
    a = _one_line_error(capsys, "train")
    assert main(["latency", "--tfm", "random", "--clm", "random", "--threads", threads]) == 2
    b = _one_line_error(capsys, "latency")
    msg = f"threads must be in [1, 256], got {threads} (--threads)"
    assert a.endswith(msg) and b.endswith(msg)


# --- 4. one-line errors where tracebacks were -------------------------------------------------
def test_out_that_is_a_file_is_one_line_and_the_file_is_kept(clm_run, clm_dir, tmp_path, capsys):
    f = tmp_path / "a_file"
    f.write_text("keep me")
    for cmd, argv in (
        ("train", ["train", "clm", "--data", str(clm_dir), "--out", str(f), "--threads", "1"]),
        ("bench", [*QUICK_BENCH, "--out", str(f)]),
        ("demo", ["demo", "--out", str(f), "--no-table"]),
        ("evaluate", ["evaluate", "clm", str(clm_run), "--data", str(clm_dir), "--out", str(f)]),
    ):
        assert main(argv) == 2, cmd
        line = _one_line_error(capsys, cmd)
        assert str(f) in line and "(--out)" in line
        assert f.read_text() == "keep me"


def _read_only(monkeypatch, root: Path) -> None:
    """mkdir of anything under ``root`` fails as under a read-only parent (root ignores chmod)."""
    real = Path.mkdir

    def mkdir(self, *a, **k):
        if self == root or root in self.parents:
            raise PermissionError(13, "Permission denied", str(self))
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "mkdir", mkdir)


def test_out_under_a_read_only_parent_is_one_line(clm_run, clm_dir, tmp_path, capsys, monkeypatch):
    ro = tmp_path / "ro"
    _read_only(monkeypatch, ro)
    assert main([*QUICK_BENCH, "--out", str(ro / "bench")]) == 2
    line = _one_line_error(capsys, "bench")
    assert str(ro / "bench") in line and "Permission denied" in line and "(--out)" in line
    argv = ["evaluate", "clm", str(clm_run), "--data", str(clm_dir), "--out", str(ro / "ev")]
    assert main(argv) == 2
    line = _one_line_error(capsys, "evaluate")
    assert str(ro / "ev") in line and "Permission denied" in line
    with pytest.raises(ConfigError, match="Permission denied"):
        make_dir(ro / "x")


@pytest.mark.parametrize("flag", ["--json", "--hist"])
def test_dataset_report_to_a_folder_is_one_line(flag, push_ds, tmp_path, capsys):
    assert main(["dataset", "info", str(push_ds.root), flag, "/"]) == 2
    assert "(" + flag + ")" in _one_line_error(capsys, "dataset")
    assert main(["dataset", "info", str(push_ds.root), flag, str(tmp_path)]) == 2
    assert "is a folder" in _one_line_error(capsys, "dataset")
    with pytest.raises(ConfigError, match="is a folder"):
        check_out_file(tmp_path, "json")


def test_corrupt_trial_file_on_resume_is_named(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main([*QUICK_BENCH, "--out", str(out)]) == 0
    capsys.readouterr()
    trial = out / "trials" / "I_single_linear_zone3_open_loop_0.json"
    trial.write_text('{"case": "I/sing')  # a truncated file
    assert main([*QUICK_BENCH, "--out", str(out)]) == 2
    line = _one_line_error(capsys, "bench")
    assert str(trial) in line and "delete it" in line
    assert (out / "results.json").exists()  # the finished report is still there
    with pytest.raises(DatasetError, match="not JSON"):
        read_json(trial)


def test_a_trial_file_missing_a_metric_is_refused_on_resume_naming_it(tmp_path, capsys):
    """A finished trial's file without one of its metrics (an older strawpush's) is refused on
    resume, naming the file and the key and saying to delete the folder and rerun; it is not
    aggregated without it. A failed trial needs no metrics."""
    import strawpush.bench.run as runner

    out = tmp_path / "bench"
    assert main([*QUICK_BENCH, "--out", str(out)]) == 0
    capsys.readouterr()
    trial = out / "trials" / "I_single_linear_zone3_open_loop_0.json"
    rec = json.loads(trial.read_text())
    assert rec["status"] == "ok" and set(rec["clm"]) == set(runner.METRIC_KEYS)
    before = _digest(out / "results.json")
    for src, key in (("clm", "slip_instances_authors"), ("gt", "compute_ms_median")):
        bad = {**rec, src: {k: v for k, v in rec[src].items() if k != key}}
        trial.write_text(json.dumps(bad))
        assert main([*QUICK_BENCH, "--out", str(out)]) == 2
        line = _one_line_error(capsys, "bench")
        assert str(trial) in line and f"lacks {src}.{key}" in line
        assert f"the folder {out}" in line and "rerun" in line
    trial.write_text(json.dumps({k: v for k, v in rec.items() if k != "status"}))
    with pytest.raises(DatasetError, match=r"lacks status \("):
        runner.read_trial(trial)
    assert _digest(out / "results.json") == before  # no report from the incomplete trials
    failed = {k: v for k, v in rec.items() if k not in ("gt", "clm")}
    trial.write_text(json.dumps({**failed, "status": "failed", "error": "physics"}))
    assert runner.read_trial(trial)["status"] == "failed"
    trial.write_text(json.dumps({**failed, "status": "done"}))
    with pytest.raises(DatasetError, match="lacks a known status"):
        runner.read_trial(trial)


def test_checkpoint_config_that_does_not_fit_its_weights(clm_run, clm_dir, tmp_path, capsys):
    ck = torch.load(clm_run / "best.pt", weights_only=True)
    ck["config"]["hidden"] = [64, 8]  # the weights are for [32, 8]
    bad = tmp_path / "clm.pt"
    torch.save(ck, bad)
    with pytest.raises(DatasetError) as e:
        load_model("clm", bad)
    msg = str(e.value)
    assert "\n" not in msg and str(bad) in msg
    assert "head.1.weight are (32, 2048) but the config makes (64, 2048)" in msg
    assert "hidden=[64, 8]" in msg
    assert main(["evaluate", "clm", str(bad), "--data", str(clm_dir)]) == 2
    assert "do not fit the config" in _one_line_error(capsys, "evaluate")
    tfm = _tfm_checkpoint(tmp_path / "tfm.pt")
    ck = torch.load(tfm, weights_only=True)
    ck["config"]["hidden"] = [32]  # the weights are for [16]
    torch.save(ck, tfm)
    with pytest.raises(DatasetError, match=r"tfm.pt: the weights do not fit the config: .*hidden="):
        load_model("tfm", tfm)
    assert main(["latency", "--tfm", str(tfm), "--clm", "random", "--repeats", "1"]) == 2
    assert "hidden=[32]" in _one_line_error(capsys, "latency")


def test_write_json_to_a_folder_is_a_dataset_error(tmp_path):
    from strawpush.core.files import write_json_atomic

    with pytest.raises(DatasetError, match="is a folder"):
        write_json_atomic(tmp_path, {"a": 1})
    write_json_atomic(tmp_path / "a" / "b.json", {"x": math.inf})
    assert json.loads((tmp_path / "a" / "b.json").read_text()) == {"x": math.inf}
