"""A read-only or full filesystem: one ``strawpush CMD: error: ...`` line (exit 2), never a
traceback; no temporary file left behind by a failed write; ``generate push`` refuses up front
an episode count its disk cannot hold. Simulated with monkeypatch (``OSError(EROFS|ENOSPC)``)."""

from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path

import pytest

from strawpush.cli import main
from strawpush.collect import generate_push as G
from strawpush.core.errors import DatasetError
from strawpush.core.files import remove_temp

_real_unlink = Path.unlink


def read_only(monkeypatch) -> None:
    """Every rename and every removal fails as on a read-only filesystem."""

    def no_unlink(self, missing_ok=False):
        raise OSError(errno.EROFS, "Read-only file system", str(self))

    def no_replace(src, dst, *a, **k):
        raise OSError(errno.EROFS, "Read-only file system", str(dst))

    monkeypatch.setattr(Path, "unlink", no_unlink)
    monkeypatch.setattr(os, "replace", no_replace)


def one_error_line(capsys, command: str) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"strawpush {command}: error: "), err
    assert "Traceback" not in err[0]
    return err[0]


def test_remove_temp_never_raises(tmp_path, monkeypatch):
    f = tmp_path / "x.tmp"
    f.write_text("x")
    assert remove_temp(f) and not f.exists()
    f.write_text("x")
    read_only(monkeypatch)
    assert remove_temp(f) is False  # left there, no error


PUSH = ["generate", "push", "--episodes", "1", "--seed", "3", "--no-progress"]


def test_resume_generate_push_on_a_read_only_disk(tmp_path, monkeypatch, capsys):
    out = tmp_path / "ds"
    assert main([*PUSH, "--out", str(out)]) == 0
    (out / "meta" / "info.json.tmp").write_text("partial")
    capsys.readouterr()
    read_only(monkeypatch)
    assert main([*PUSH, "--out", str(out)]) == 2
    one_error_line(capsys, "generate")


def test_resume_train_on_a_read_only_disk(tmp_path, monkeypatch, capsys):
    from synthetic_data import make_clm

    data = make_clm(tmp_path / "clm", shards=(40, 40)).root
    run = tmp_path / "run"
    argv = ["train", "clm", "--data", str(data), "--out", str(run), "--batch", "16"]
    argv += ["--threads", "1", "--no-progress", "--set", "hidden=[16,8]", "--set", "clm_repeat=1"]
    assert main([*argv, "--epochs", "1"]) == 0
    (run / "best.pt.tmp").write_bytes(b"partial")
    capsys.readouterr()
    read_only(monkeypatch)
    assert main([*argv, "--epochs", "2"]) == 2
    one_error_line(capsys, "train")


def test_validate_json_on_a_read_only_disk(tmp_path, push_ds, monkeypatch, capsys):
    read_only(monkeypatch)
    rc = main(
        ["dataset", "validate", str(push_ds.root), "--quick", "--json", str(tmp_path / "v.json")]
    )
    assert rc == 2
    assert "v.json" in one_error_line(capsys, "dataset")


def test_info_hist_on_a_read_only_disk(tmp_path, push_ds, monkeypatch, capsys):
    read_only(monkeypatch)
    assert main(["dataset", "info", str(push_ds.root), "--hist", str(tmp_path / "h.png")]) == 2
    assert "h.png" in one_error_line(capsys, "dataset")


@pytest.mark.parametrize(
    "code,words",
    [(errno.EROFS, "read-only"), (errno.ENOSPC, "no space"), (errno.EACCES, "permission")],
)
def test_a_filesystem_error_is_one_line(tmp_path, push_ds, monkeypatch, capsys, code, words):
    def fail(inf, path):
        raise OSError(code, os.strerror(code), str(path))

    monkeypatch.setattr("strawpush.cli.dataset.save_hist", fail)
    assert main(["dataset", "info", str(push_ds.root), "--hist", str(tmp_path / "h.png")]) == 2
    line = one_error_line(capsys, "dataset")
    assert words in line and "h.png" in line


# --- a full disk: no temporary file is left -------------------------------------------------------
def test_checkpoint_save_on_a_full_disk_leaves_no_tmp(tmp_path, monkeypatch):
    pytest.importorskip("torch")
    from strawpush.models.checkpoints import save_atomic

    def full(fd):  # the disk fills while the checkpoint's bytes are flushed
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(DatasetError, match=r"could not write .*best\.pt: No space left on device"):
        save_atomic({"a": 1}, tmp_path / "best.pt")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.filterwarnings("ignore:No artists with labels")
def test_bench_plot_on_a_full_disk_leaves_no_tmp(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    from strawpush.bench.report import plot_case

    def full(fd):  # the disk fills while the PNG's bytes are flushed
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(DatasetError, match=r"could not write .*I\.png: No space left on device"):
        plot_case(tmp_path / "plots" / "I.png", "I", [])
    assert list((tmp_path / "plots").iterdir()) == []


# --- generate push: the disk it needs, up front ---------------------------------------------------
EPISODE_BYTES = G.EST_BYTES_PER_FRAME * G.EST_FRAMES_PER_EPISODE


def fake_free(monkeypatch, free: int) -> None:
    monkeypatch.setattr(shutil, "disk_usage", lambda p: shutil._ntuple_diskusage(free, 0, free))

    def started(*a, **k):
        raise AssertionError("generation started although the disk cannot hold it")

    monkeypatch.setattr(G, "run_tasks", started)


def test_generate_push_refuses_what_the_disk_cannot_hold(tmp_path, monkeypatch, capsys):
    fake_free(monkeypatch, 10**9)
    out = tmp_path / "new" / "ds"
    argv = ["generate", "push", "--out", str(out), "--episodes", "1000000", "--no-progress"]
    assert main(argv) == 2
    line = one_error_line(capsys, "generate")
    assert "1000000 episodes to do need about 155.1 GB" in line and "1.0 GB free" in line
    assert "(--episodes)" in line
    assert not (tmp_path / "new").exists()  # refused before anything was written


def test_generate_push_counts_only_the_episodes_left(tmp_path, monkeypatch, capsys):
    out = tmp_path / "ds"
    assert main([*PUSH, "--out", str(out)]) == 0
    capsys.readouterr()
    fake_free(monkeypatch, int(2.5 * EPISODE_BYTES))
    assert main([*PUSH[:3], "4", *PUSH[4:], "--out", str(out)]) == 2
    line = one_error_line(capsys, "generate")
    assert "3 episodes to do" in line and "at most 3 episodes" in line
