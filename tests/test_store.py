"""Dataset store: atomic writes, refusals, corrupted files, full disk."""

from __future__ import annotations

import errno
import json

import numpy as np
import pytest

from strawpush.core.errors import DatasetError
from strawpush.data.schema import FORMAT_VERSION, PUSH_KEYS
from strawpush.data.store import Dataset
from synthetic_data import learner_arrays


def _episode(n: int = 40, seed: int = 0) -> dict[str, np.ndarray]:
    """Random values within the schema's ranges and rules (zone 3: 32..42 mm)."""
    rng = np.random.default_rng(seed)
    inc = np.arange(n) > 5
    loc = np.where(inc, 33 + np.cumsum(rng.uniform(0, 0.2, n)), np.nan).astype(np.float32)
    return {
        "timestamp": np.arange(n) / 60.0,
        "tactile": rng.integers(0, 255, (n, 64, 64, 3), dtype=np.uint8),
        "ee_pose": rng.uniform(-0.5, 0.5, (n, 6)),
        "planned_pose": rng.uniform(-0.5, 0.5, (n, 6)),
        "twist": rng.uniform(-0.5, 0.5, (n, 6)),
        "stem_location_mm": loc,
        "in_contact": inc,
        "zone": np.where(inc, 3, 0).astype(np.int8),
        "contact_force": np.where(inc, 0.3, 0.0).astype(np.float32),
        **learner_arrays(inc, loc),
    }


def test_round_trip_is_lossless(tmp_path):
    ds = Dataset.create(tmp_path / "d", "push", {"a": 1}, fps=60)
    ep = _episode()
    ds.write_item(0, ep, {"seed": 9})
    back, meta = ds.read_item(0)
    for k in PUSH_KEYS:
        np.testing.assert_array_equal(back[k], ep[k])
    assert meta == {"seed": 9}
    info = json.loads((tmp_path / "d" / "meta" / "info.json").read_text())
    assert info["keys"]["tactile"] == {**PUSH_KEYS["tactile"].to_json()}
    assert info["fps"] == 60


def test_never_overwrites_and_checks_the_schema(tmp_path):
    ds = Dataset.create(tmp_path / "d", "push", {})
    ds.write_item(0, _episode(), {})
    with pytest.raises(DatasetError, match="never overwritten"):
        ds.write_item(0, _episode(seed=1), {})
    bad = _episode()
    bad["ee_pose"] = bad["ee_pose"][:, :5]
    with pytest.raises(DatasetError, match="ee_pose"):
        ds.write_item(1, bad, {})
    bad = _episode()
    del bad["twist"]
    with pytest.raises(DatasetError, match="missing keys"):
        ds.write_item(1, bad, {})
    assert ds.done() == {0}


def test_kind_and_version_mismatch_are_refused(tmp_path):
    Dataset.create(tmp_path / "d", "push", {})
    with pytest.raises(DatasetError, match="holds a 'push' dataset"):
        Dataset.create(tmp_path / "d", "clm", {})
    info = tmp_path / "d" / "meta" / "info.json"
    j = json.loads(info.read_text())
    for old in (99, FORMAT_VERSION - 1):  # an older one lacks the learner's keys
        j["format_version"] = old
        info.write_text(json.dumps(j))
        with pytest.raises(DatasetError, match=f"format_version is {old}.*regenerate it with"):
            Dataset.open(tmp_path / "d")
    with pytest.raises(DatasetError, match="missing"):
        Dataset.open(tmp_path / "nothing")


def test_truncated_file_is_reported_by_name(tmp_path):
    ds = Dataset.create(tmp_path / "d", "push", {})
    ds.write_item(0, _episode(), {})
    p = ds.item_path(0)
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match=r"episode_000000\.h5.*corrupted or truncated"):
        ds.read_item(0)


def test_full_disk_loses_nothing(tmp_path, monkeypatch):
    ds = Dataset.create(tmp_path / "d", "push", {})
    ds.write_item(0, _episode(), {})
    before = ds.item_path(0).read_bytes()
    import h5py

    real_file = h5py.File

    class FullDisk:
        def __init__(self, path, mode="r", *a, **k):
            if mode == "w":
                # leave a partial temporary file behind, as a real ENOSPC would
                open(path, "wb").write(b"\x89HDF partial")
                raise OSError(errno.ENOSPC, "No space left on device")
            self._f = real_file(path, mode, *a, **k)

        def __getattr__(self, name):
            return getattr(self._f, name)

    monkeypatch.setattr(h5py, "File", FullDisk)
    with pytest.raises(DatasetError, match=r"disk full.*intact"):
        ds.write_item(1, _episode(seed=1), {})
    monkeypatch.undo()
    assert ds.done() == {0}
    assert ds.item_path(0).read_bytes() == before
    assert not list(ds.item_dir.glob("*.tmp")), "no partial file is left"


def test_leftover_tmp_is_cleaned_on_resume(tmp_path):
    ds = Dataset.create(tmp_path / "d", "push", {"x": 1})
    (ds.item_dir / "episode_000003.h5.tmp").write_bytes(b"partial")
    ds2 = Dataset.create(tmp_path / "d", "push", {"x": 1})
    assert not list(ds2.item_dir.glob("*.tmp"))
