"""Corrupt data never passes as done (issue 16): checksums, physical ranges, kinds and schemas,
a full disk, bounded and lazily planned work, output paths that cannot hold a dataset.

Each test is the probe of one finding: it reproduces what used to pass and checks the new refusal.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import struct
import time
import tracemalloc
import types
from pathlib import Path

import h5py
import numpy as np
import pytest

from strawpush.cli import main
from strawpush.collect import generate_clm, generate_push
from strawpush.collect.clm_plan import ClmConfig
from strawpush.collect.generate_push import GeneratorConfig
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data.item_checks import check_item
from strawpush.data.itemfile import array_hash
from strawpush.data.schema import HASH_ATTR, KIND_ATTR, PUSH_KEYS
from strawpush.data.store import MAX_ITEMS, Dataset
from strawpush.data.torch_datasets import CLMDataset, TFMDataset
from strawpush.data.validate import validate
from strawpush.data.values import FORCE_MAX_N, location_range_mm
from synthetic_data import make_clm

CFG = GeneratorConfig(seed=3)
SMALL_CLM = ClmConfig(
    locations=2, faces_deg=(0.0,), penetrations_mm=(1.0, 2.0), samples_per_shard=2
)


def _flip(path: Path, offset: int, n: int = 2000) -> None:
    b = bytearray(path.read_bytes())
    b[offset : offset + n] = bytes(x ^ 0xFF for x in b[offset : offset + n])
    path.write_bytes(bytes(b))


def _errors(rep) -> str:
    return "\n".join(str(p) for p in rep.problems)


@pytest.fixture(scope="module")
def push3(tmp_path_factory):
    """Three generated episodes (about a second), copied per test."""
    root = tmp_path_factory.mktemp("gen") / "push"
    generate_push.generate(root, 3, CFG, progress=False)
    return root


@pytest.fixture
def push(tmp_path, push3):
    shutil.copytree(push3, tmp_path / "push")
    return tmp_path / "push"


# --- 1. checksums: a damaged file is never taken for a finished one -------------------------------
def test_every_array_carries_fletcher32_and_a_sha256_and_the_file_its_kind(push):
    for p in Dataset.open(push).item_paths():
        with h5py.File(p, "r") as f:
            assert f.attrs[KIND_ATTR] == "push"
            for name, d in f.items():
                assert d.fletcher32, name
                assert len(d.attrs[HASH_ATTR]) == 64, name
    # the arrays are those make_episode returns, bit for bit (the checksums change no value)
    arrays, _ = Dataset.open(push).read_item(1)
    fresh, _ = generate_push.make_episode(CFG, 1)
    for k, a in fresh.items():
        if not PUSH_KEYS[k].clock:  # the controller's time is measured anew
            np.testing.assert_array_equal(arrays[k], a)


def test_flipped_bytes_fail_quick_and_full_validate_and_resume_redoes_the_file(push, capsys):
    p = Dataset.open(push).item_path(1)
    before, _ = Dataset.open(push).read_item(1)
    _flip(p, p.stat().st_size // 2)
    for quick in (True, False):
        rep = validate(push, quick=quick)
        assert not rep.ok and rep.bad_items == ["episodes/episode_000001.h5"], _errors(rep)
    assert main(["dataset", "validate", str(push), "--quick"]) == 1
    capsys.readouterr()
    s = generate_push.generate(push, 3, CFG, progress=False)
    assert (s["total_done"], s["written"], s["already_done"], s["redone"]) == (3, 1, 2, 1)
    assert s["corrupt_set_aside"] == [str(p) + ".corrupt"]
    assert Path(s["corrupt_set_aside"][0]).exists(), "the damaged file is kept, not deleted"
    after, _ = Dataset.open(push).read_item(1)
    for k in before:
        if not PUSH_KEYS[k].clock:  # the controller's time is measured anew
            np.testing.assert_array_equal(after[k], before[k])
    rep = validate(push)
    assert rep.ok, _errors(rep)
    assert any("set aside by a resumed run" in str(n) for n in rep.notes)
    # a resume with nothing damaged checks and keeps everything
    s = generate_push.generate(push, 3, CFG, progress=False)
    assert (s["written"], s["redone"], s["corrupt_set_aside"]) == (0, 0, [])


@pytest.mark.parametrize("where", ["header", "middle", "end"])
def test_damage_anywhere_with_data_is_caught(push, where):
    p = Dataset.open(push).item_path(0)
    size = p.stat().st_size
    off = {"header": 0, "middle": size // 2, "end": size - 2000}[where]
    _flip(p, off)
    assert check_item(p, "push", values=False).problems  # what a resume runs
    assert not validate(push, quick=True).ok


def test_a_damaged_clm_shard_is_redone(tmp_path):
    out = tmp_path / "clm"
    generate_clm.generate(SMALL_CLM, out, progress_bar=False)
    p = Dataset.open(out).item_path(1)
    _flip(p, p.stat().st_size // 2, 500)
    assert not validate(out, quick=True).ok
    s = generate_clm.generate(SMALL_CLM, out, progress_bar=False)
    assert (s["shards_new"], s["shards_redone"], s["shards_skipped"]) == (1, 1, 1)
    assert validate(out).ok


# --- 2. physical ranges ---------------------------------------------------------------------------
def _rewrite(path: Path, name: str, fn) -> None:
    """Replace key ``name`` by ``fn`` of it, with its checksum: a crafted file that passes them."""
    with h5py.File(path, "r+") as f:
        a = fn(f[name][()])
        del f[name]
        f.create_dataset(name, data=a)
        f[name].attrs[HASH_ATTR] = array_hash(name, a.dtype, a.shape, [a])


def _flip_bit30(a: np.ndarray) -> np.ndarray:
    """41.67 mm -> 1.2e-37 mm: the exponent's top bit of a float32 flipped."""
    a = a.copy()
    (u,) = struct.unpack("<I", struct.pack("<f", float(a[1])))
    a[1] = struct.unpack("<f", struct.pack("<I", u ^ (1 << 30)))[0]
    return a


@pytest.mark.parametrize(
    "key, fn, value",
    [
        ("location_mm", _flip_bit30, "e-37 mm at sample 1"),
        (
            "location_mm",
            lambda a: np.where(np.arange(len(a)) == 2, 1e30, a),
            "1e+30 mm at sample 2",
        ),
        ("force", lambda a: np.where(np.arange(len(a)) == 0, -5e6, a), "-5e+06 N at sample 0"),
        ("penetration_mm", lambda a: a + 100, "mm at sample 0"),
    ],
)
def test_out_of_range_clm_labels_fail_validate_and_loading(tmp_path, key, fn, value):
    ds = make_clm(tmp_path / "clm")
    p = ds.item_path(1)
    _rewrite(p, key, lambda a: fn(a).astype(np.float32))
    rep = validate(ds.root)
    assert not rep.ok
    msg = str(rep.first_bad_item)
    assert msg.startswith(f"shards/shard_000001.h5: key '{key}' is ") and value in msg, msg
    assert "outside the physical range" in msg
    if key == "location_mm":
        lo, hi = location_range_mm()
        assert f"{lo:.4g}..{hi:.4g} mm" in msg
        with pytest.raises(DatasetError, match=r"shard_000001\.h5: key 'location_mm' is .*"):
            CLMDataset(ds.root, split="all")
    if key == "force":
        assert f"0..{FORCE_MAX_N:.4g} N" in msg


@pytest.mark.parametrize(
    "key, fn, needle",
    [
        ("stem_location_mm", lambda a: np.where(np.isfinite(a), 1e30, a), "1e+30 mm at frame"),
        ("contact_force", lambda a: a - 5e6, "-5e+06 N at frame 0"),
        ("timestamp", lambda a: a + 1e9, "outside the physical range 0..3600 s"),
        ("ee_pose", lambda a: a * 100, "(position distance from the base)"),
        ("twist", lambda a: a * 1e4, "(linear speed)"),
    ],
)
def test_out_of_range_push_values_fail_validate(push, key, fn, needle):
    p = Dataset.open(push).item_path(2)
    _rewrite(p, key, lambda a: fn(a).astype(a.dtype))
    rep = validate(push)
    assert rep.bad_items == ["episodes/episode_000002.h5"]
    assert needle in _errors(rep), _errors(rep)
    if key == "stem_location_mm":
        with pytest.raises(DatasetError, match=r"episode_000002\.h5: key 'stem_location_mm'"):
            CLMDataset(push, split="all", source="push")


# --- 3. kinds and schemas -------------------------------------------------------------------------
def test_a_clm_shard_in_a_push_dataset_is_refused(tmp_path, push):
    clm = make_clm(tmp_path / "clm")
    dest = Dataset.open(push).item_path(3)
    shutil.copy(clm.item_path(0), dest)
    for quick in (True, False):
        rep = validate(push, quick=quick)
        assert "episodes/episode_000003.h5: holds a" in _errors(rep)
        assert "'clm' item" in _errors(rep) and "this is a 'push' dataset" in _errors(rep)
    with pytest.raises(DatasetError, match=r"episode_000003\.h5: holds a.*'clm' item"):
        TFMDataset(push, split="all", context=2, horizon=2)
    with pytest.raises(DatasetError, match=r"episode_000003\.h5: holds a.*'clm' item"):
        CLMDataset(push, split="all")


@pytest.mark.parametrize("attr", [KIND_ATTR, "index", "meta", "meta_sha256", "format_version"])
def test_an_item_without_an_attribute_this_strawpush_writes_is_refused(push, attr):
    """As an older strawpush or another tool wrote it: refused, saying how to regenerate."""
    p = Dataset.open(push).item_path(1)
    with h5py.File(p, "r+") as f:
        del f.attrs[attr]
    for quick in (True, False):
        rep = validate(push, quick=quick)
        assert rep.bad_items == ["episodes/episode_000001.h5"], _errors(rep)
        assert "regenerate it with this strawpush (`strawpush generate push" in _errors(rep)
    assert check_item(p, "push", values=False).problems  # a resume redoes it
    with pytest.raises(DatasetError, match=r"episode_000001\.h5: .*regenerate it"):
        Dataset.open(push).read_item(1)
    with pytest.raises(DatasetError, match=r"episode_000001\.h5: .*regenerate it"):
        TFMDataset(push, split="all", context=2, horizon=2)


def test_an_array_without_its_checksum_is_refused(push):
    p = Dataset.open(push).item_path(2)
    with h5py.File(p, "r+") as f:
        del f["twist"].attrs[HASH_ATTR]
    rep = validate(push, quick=True)
    assert "key 'twist' carries no content checksum ('sha256'): regenerate it" in _errors(rep)
    with pytest.raises(DatasetError, match=r"episode_000002\.h5: key 'twist' carries no content"):
        CLMDataset(push, split="all")


def test_an_edited_schema_is_refused_on_resume_naming_the_key_and_both_shapes(push):
    info = push / "meta" / "info.json"
    j = json.loads(info.read_text())
    j["keys"]["tactile"]["shape"] = [32, 32, 3]
    info.write_text(json.dumps(j))
    with pytest.raises(DatasetError) as e:
        generate_push.generate(push, 4, CFG, progress=False)
    msg = str(e.value)
    assert "schema does not match what this generator writes" in msg
    assert "'tactile'" in msg and "[32, 32, 3]" in msg and "[64, 64, 3]" in msg
    assert len(Dataset(push, {"kind": "push"}).item_paths()) == 3, "nothing was written"
    with pytest.raises(DatasetError, match=r"key 'tactile' is declared as shape \[32, 32, 3\]"):
        Dataset.open(push)


# --- 4. a full disk -------------------------------------------------------------------------------
def _full_disk_h5py(monkeypatch):
    """h5py raising what it raises on ENOSPC (a RuntimeError, not an OSError)."""
    real = h5py.File

    def file(name, mode="r", *a, **k):
        if mode == "w":
            raise RuntimeError(
                "Can't write data (file write failed: errno = 28, error message = 'No space "
                "left on device')"
            )
        return real(name, mode, *a, **k)

    monkeypatch.setattr(h5py, "File", file)


def _full_disk_fsync(monkeypatch):
    def fsync(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", fsync)


@pytest.mark.parametrize("fake", [_full_disk_h5py, _full_disk_fsync])
def test_full_disk_with_one_worker_is_one_clear_line(tmp_path, monkeypatch, capsys, fake):
    out = tmp_path / "push"
    Dataset.create(out, "push", CFG.to_json(), fps=60.0)  # info.json written before the disk fills
    fake(monkeypatch)
    rc = main(
        ["generate", "push", "--out", str(out), "--episodes", "2", "--seed", "3", "--no-progress"]
    )
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "disk full while writing" in err and "re-run" in err, err
    assert not list((out / "episodes").iterdir()), "no partial file is left"


def test_full_disk_with_two_workers_says_the_same(tmp_path, monkeypatch, capsys):
    site = tmp_path / "site"
    site.mkdir()
    # the workers are spawned interpreters: a sitecustomize fills their disk at the first fsync
    (site / "sitecustomize.py").write_text(
        "import errno, os\n"
        "def _fsync(fd):\n"
        "    raise OSError(errno.ENOSPC, 'No space left on device')\n"
        "os.fsync = _fsync\n"
    )
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    out = tmp_path / "push"
    argv = [
        "generate",
        "push",
        "--out",
        str(out),
        "--episodes",
        "2",
        "--workers",
        "2",
        "--no-progress",
    ]
    rc = main([*argv, "--seed", "3"])
    err = capsys.readouterr().err
    assert rc == 2 and "disk full while writing" in err and "re-run" in err, err
    assert not list((out / "episodes").iterdir())


# --- 5. bounded, lazily planned work; the workers reported are the workers used -------------------
def test_episode_count_is_bounded_and_named(tmp_path, capsys):
    with pytest.raises(ConfigError, match=f"episodes must be in \\[1, {MAX_ITEMS}\\]") as e:
        generate_push.generate(tmp_path / "p", 10**20, CFG, progress=False)
    assert e.value.param == "episodes"
    assert not (tmp_path / "p").exists()
    rc = main(["generate", "push", "--out", str(tmp_path / "p"), "--episodes", str(10**20)])
    assert rc == 2 and "--episodes" in capsys.readouterr().err


class _Stop(Exception):
    pass


def test_a_large_valid_count_starts_at_once_in_bounded_memory(tmp_path, monkeypatch):
    started = []

    def first_episode(index):
        started.append(time.perf_counter())
        raise _Stop

    monkeypatch.setattr(generate_push, "_run_one", first_episode)
    # a disk that holds them all (a smaller one is refused up front: tests/test_fs_errors.py)
    plenty = types.SimpleNamespace(total=10**16, used=0, free=10**15)
    monkeypatch.setattr(generate_push.shutil, "disk_usage", lambda p: plenty)
    ds = Dataset.create(tmp_path / "x", "push", {})
    todo = ds.pending(MAX_ITEMS)
    assert len(todo) == MAX_ITEMS and next(iter(todo)) == 0
    tracemalloc.start()
    t0 = time.perf_counter()
    with pytest.raises(_Stop):
        generate_push.generate(tmp_path / "p", MAX_ITEMS, CFG, progress=False)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert started and started[0] - t0 < 5.0
    assert peak < 100e6, f"planning {MAX_ITEMS} episodes took {peak / 1e6:.0f} MB"


def test_the_workers_reported_are_the_workers_that_ran(tmp_path):
    s = generate_push.generate(tmp_path / "p", 2, CFG, workers=1_000_000, progress=False)
    assert s["workers"] == 2
    s = generate_push.generate(tmp_path / "p", 2, CFG, workers=1_000_000, progress=False)
    assert s["workers"] == 0 and s["written"] == 0  # nothing left to run
    s = generate_clm.generate(SMALL_CLM, tmp_path / "c", workers=256, progress_bar=False)
    assert s["workers"] == 2  # two shards: a pool of two
    s = generate_clm.generate(SMALL_CLM, tmp_path / "c", workers=256, progress_bar=False)
    assert s["workers"] == 0


# --- 6. output paths that cannot hold a dataset ---------------------------------------------------
def _generators(out: Path):
    return [
        ["generate", "push", "--out", str(out), "--episodes", "1", "--no-progress"],
        ["generate", "clm", "--out", str(out), "--locations", "1", "--faces", "0", "--no-progress"],
        ["record", "--out", str(out), "--episodes", "1", "--no-progress"],
    ]


def test_out_that_is_a_file_is_refused_naming_it(tmp_path, capsys):
    f = tmp_path / "notes.txt"
    f.write_text("keep me")
    for argv in _generators(f):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert f"{f} exists and is a file, not a dataset folder" in err, err
    assert f.read_text() == "keep me"


def test_out_under_a_read_only_parent_is_refused_naming_it(tmp_path, monkeypatch, capsys):
    real = Path.mkdir

    def mkdir(self, *a, **k):
        if self.is_relative_to(tmp_path / "ro"):
            raise PermissionError(errno.EACCES, "Permission denied", str(self))
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "mkdir", mkdir)  # chmod does not stop root
    out = tmp_path / "ro" / "ds"
    with pytest.raises(DatasetError, match=f"cannot create the dataset folder {out}: Permission"):
        Dataset.create(out, "push", {})
    for argv in _generators(out):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") <= 2 and "Permission denied" in err and str(out) in err, err


def test_a_symlink_loop_is_refused_naming_it(tmp_path, capsys):
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    for argv in _generators(loop):
        assert main(argv) == 2, argv
        assert f"{loop} is a symbolic link that leads nowhere" in capsys.readouterr().err
    assert main(["dataset", "validate", str(loop)]) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert loop.is_symlink(), "nothing was touched"


def test_the_run_summary_names_redone_files(capsys, tmp_path):
    """The CLI's summary line says how many damaged files a resume redid, and lists them."""
    from strawpush.cli.generate import _print_push_summary

    s = {
        "total_done": 3,
        "requested": 3,
        "written": 1,
        "already_done": 2,
        "failed": [],
        "untouched": 0,
        "workers": 1,
        "episodes_per_s": 1.0,
        "frames_per_s": 60.0,
        "wall_s": 1.0,
        "bytes_per_frame": 900.0,
        "startup_s": 0.0,
        "steady_episodes_per_s": 1.0,
        "overhead_ms": 0.0,
        "redone": 1,
        "corrupt_set_aside": [str(tmp_path / "episode_000001.h5.corrupt")],
    }
    _print_push_summary(s, tmp_path, "local")
    out = capsys.readouterr().out
    assert "3/3 episodes done (1 now, 2 before)" in out and "1 corrupt file(s) redone" in out
    assert "episode_000001.h5.corrupt" in out
    s["redone"], s["corrupt_set_aside"] = 0, []
    _print_push_summary(s, tmp_path, "local")
    assert "redone" not in capsys.readouterr().out
