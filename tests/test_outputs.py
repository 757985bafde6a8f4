"""Outputs and contradictions: an output may not land in another dataset or run, overlong names,
negative seeds, unbounded threads and contradictory options are one-line errors (exit code 2)
before anything runs.

Each test is the probe of one finding (items 8-10 of the review): it fails on the code before the
fix.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from strawpush.cli import main
from strawpush.core.delays import delay_from
from strawpush.core.errors import ConfigError
from strawpush.core.files import check_out_file, make_dir
from test_bad_input import QUICK_BENCH, _digest, _one_line_error

LONG = "n" * 300  # longer than the 255 bytes a file name may have


def _fail(what: str):
    def fail(*a, **k):
        raise AssertionError(f"{what} ran")

    return fail


@pytest.fixture
def others(tmp_path):
    """A dataset (B), a training run and a benchmark folder that the commands do not read."""
    b = tmp_path / "B"
    (b / "meta").mkdir(parents=True)
    (b / "meta" / "info.json").write_text(json.dumps({"format": "strawpush-dataset"}))
    (b / "episodes").mkdir()
    (b / "episodes" / "episode_000000.h5").write_bytes(b"episode 0")
    run = tmp_path / "run"
    run.mkdir()
    (run / "best.pt").write_bytes(b"weights")
    (run / "config.json").write_text("{}")
    bench = tmp_path / "bench"
    bench.mkdir()
    (bench / "bench_config.json").write_text("{}")
    return b, run, bench


# --- 8. an output may not land inside another dataset or run -------------------------------------
def test_out_file_may_not_point_into_any_dataset_or_run(others, tmp_path):
    b, run, bench = others
    for out, folder in (
        (b / "meta" / "info.json", b),
        (b / "report.json", b),
        (run / "config.json", run),
        (run / "sub" / "x.json", run),
        (bench / "results.json", bench),
    ):
        with pytest.raises(ConfigError, match="inside") as e:
            check_out_file(out, "json")
        assert e.value.param == "json" and str(folder) in str(e.value)
    with pytest.raises(ConfigError, match="inside"):
        make_dir(b / "plots", "out")
    assert not (b / "plots").exists()
    check_out_file(tmp_path / "report.json", "json")  # beside them: fine
    make_dir(run, "out")  # the run folder itself (resumed): fine


def test_commands_may_not_overwrite_another_dataset_or_run(others, push_ds, capsys):
    b, run, _ = others
    before = {**_digest(b), **_digest(run)}
    for cmd, argv in (
        ("build-assets", ["build-assets", "--out", str(b / "meta" / "info.json")]),
        ("perf", ["perf", "--json", str(b / "meta" / "info.json")]),
        ("latency", ["latency", "--tfm", "random", "--clm", "random", "--json", str(run / "x")]),
        ("dataset", ["dataset", "validate", str(push_ds.root), "--json", str(b / "episodes")]),
        (
            "dataset",
            ["dataset", "validate", str(push_ds.root), "--json", f"{b}/episodes/episode_000000.h5"],
        ),
    ):
        assert main(argv) == 2, argv
        line = _one_line_error(capsys, cmd)
        assert "inside" in line, line
    assert {**_digest(b), **_digest(run)} == before


# --- 9. clear errors ----------------------------------------------------------------------------
def test_negative_seed_is_refused_before_anything_runs(tmp_path, capsys, monkeypatch):
    import strawpush.cli.bench as cli_bench
    import strawpush.cli.sweep as cli_sweep

    monkeypatch.setattr(cli_bench, "run_bench", _fail("the benchmark"))
    monkeypatch.setattr(cli_sweep, "run_sweep", _fail("the sweep"))
    out = str(tmp_path / "o")
    for cmd, argv in (
        ("bench", [*QUICK_BENCH, "--seed", "-1", "--out", out]),
        ("sweep", ["sweep", "pd", "--grid", "pd.kp=1", "--seed", "-1", "--out", out]),
        ("bench", [*QUICK_BENCH, "--seed", str(2**32), "--out", out]),
        ("sweep", ["sweep", "pd", "--grid", "pd.kp=1", "--seed", str(2**32), "--out", out]),
    ):
        assert main(argv) == 2
        line = _one_line_error(capsys, cmd)
        assert "seed must be" in line and "(--seed)" in line
    assert not Path(out).exists()


def test_overlong_file_names_are_one_line(push_ds, tmp_path, capsys, monkeypatch):
    from synthetic_data import make_clm

    data = make_clm(tmp_path / "clm", shards=(10,)).root
    long = str(tmp_path / LONG)
    for cmd, argv in (
        ("generate", ["generate", "push", "--out", long, "--episodes", "1"]),
        ("dataset", ["dataset", "validate", str(push_ds.root), "--json", long]),
        ("train", ["train", "clm", "--data", str(data), "--out", long, "--threads", "1"]),
        ("bench", [*QUICK_BENCH, "--out", long]),
    ):
        assert main(argv) == 2, argv
        assert "too long" in _one_line_error(capsys, cmd)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clm", "push"]  # nothing left behind


def test_snapshot_out_must_be_an_image_before_any_work(tmp_path, capsys, monkeypatch):
    import strawpush.cli.scene as cli_snapshot

    monkeypatch.setattr(cli_snapshot, "require_offscreen_gl", _fail("the renderer"))
    monkeypatch.setattr(cli_snapshot, "PushTask", _fail("the scene"))
    assert main(["snapshot", "--out", str(tmp_path / "x.txt")]) == 2
    line = _one_line_error(capsys, "snapshot")
    assert ".png" in line and "(--out)" in line
    assert not (tmp_path / "x.txt").exists()


def test_record_threads_are_capped_like_train(tmp_path, capsys, monkeypatch):
    import strawpush.cli.record as cli_record

    monkeypatch.setattr(cli_record, "record", _fail("the recording"))
    assert main(["record", "--out", str(tmp_path / "r"), "--threads", "100000"]) == 2
    assert _one_line_error(capsys, "record").endswith(
        "threads must be in [1, 256], got 100000 (--threads)"
    )


# --- 10. contradictions are refused, not silently resolved --------------------------------------
def test_a_repeated_delay_key_is_refused(capsys, tmp_path, monkeypatch):
    with pytest.raises(ConfigError, match="compute_frames is given twice") as e:
        delay_from("lab,compute_frames=2,compute_frames=4")
    assert e.value.param == "delay"
    with pytest.raises(ConfigError, match="profile is given twice"):
        delay_from("lab,profile=ideal")
    import strawpush.cli.bench as cli_bench

    monkeypatch.setattr(cli_bench, "run_bench", _fail("the benchmark"))
    argv = [*QUICK_BENCH, "--delay", "lab,compute_frames=2,compute_frames=4"]
    assert main([*argv, "--out", str(tmp_path / "b")]) == 2
    assert "given twice" in _one_line_error(capsys, "bench")


@pytest.mark.parametrize(
    "extra, flag",
    [
        (["--robot", "franka", "--distance", "0.1"], "--distance"),
        (["--robot", "franka", "--zones", "1"], "--zones"),
        (["--robot", "franka", "--trajectory", "linear"], "--trajectory"),
        (["--robot", "sim", "--replay", "{tmp}"], "--replay"),
        (["--robot", "replay", "--calibration"], "--calibration"),
    ],
)
def test_record_options_of_another_robot_are_refused(extra, flag, tmp_path, capsys, monkeypatch):
    import strawpush.cli.record as cli_record

    monkeypatch.setattr(cli_record, "record", _fail("the recording"))
    monkeypatch.setattr(cli_record, "HardwareRig", _fail("the robot"))
    monkeypatch.setattr(cli_record, "record_calibration", _fail("the calibration"))
    argv = ["record", "--out", str(tmp_path / "r"), *[a.format(tmp=tmp_path) for a in extra]]
    assert main(argv) == 2
    line = _one_line_error(capsys, "record")
    assert f"{flag} " in line and "--robot" in line
    assert not (tmp_path / "r").exists()


def test_sweep_objective_is_checked_before_any_trial(tmp_path, capsys, monkeypatch):
    import strawpush.bench.run as runner

    monkeypatch.setattr(runner, "run_tasks", _fail("trials"))
    argv = ["sweep", "pd", "--grid", "pd.kp=1", "--objective", "bogus"]
    assert main([*argv, "--out", str(tmp_path / "s")]) == 2
    line = _one_line_error(capsys, "sweep")
    assert "bogus" in line and "max_displacement_mm" in line and "(--objective)" in line
    assert not (tmp_path / "s").exists()


def test_train_data_folder_given_twice_is_refused(tmp_path, capsys, monkeypatch):
    import strawpush.models.train as T

    monkeypatch.setattr(T, "train", _fail("training"))
    d = tmp_path / "d"
    d.mkdir()
    argv = [
        "train",
        "clm",
        "--data",
        str(d),
        str(tmp_path / "." / "d"),
        "--out",
        str(tmp_path / "r"),
    ]
    assert main(argv) == 2
    line = _one_line_error(capsys, "train")
    assert "twice" in line and "(--data)" in line
