"""`strawpush dataset validate|info` on small synthetic datasets written item by item.

The datasets come from tests/synthetic_data.py, the ``push_ds`` fixture from conftest.py.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from strawpush.cli import main
from strawpush.data.info import dataset_info
from strawpush.data.itemfile import array_hash, text_hash
from strawpush.data.schema import HASH_ATTR
from synthetic_data import PUSH_EPISODES, clm_shard, make_clm, make_push


def _rewrite_key(path: Path, name: str, value: np.ndarray | None) -> None:
    """Replace (or, with None, delete) one key of an item file with h5py directly, with its
    checksum (a crafted file that passes them)."""
    with h5py.File(path, "r+") as f:
        del f[name]
        if value is not None:
            f.create_dataset(name, data=value)
            f[name].attrs[HASH_ATTR] = array_hash(name, value.dtype, value.shape, [value])


def _validate(root: Path, capsys, *extra: str) -> tuple[int, str]:
    rc = main(["dataset", "validate", str(root), *extra])
    return rc, capsys.readouterr().out


# --- validate -----------------------------------------------------------------------------------
def test_valid_push_and_clm_sets_validate(tmp_path, capsys, push_ds):
    make_clm(tmp_path / "clm")
    rc, out = _validate(tmp_path / "push", capsys)
    assert rc == 0, out
    assert f"VALID: 6 episodes, {sum(e[0] for e in PUSH_EPISODES)} frames" in out
    assert "first bad item" not in out
    rc, out = _validate(tmp_path / "clm", capsys)
    assert rc == 0, out
    assert "VALID: 3 shards, 50 samples" in out
    rc, out = _validate(tmp_path / "push", capsys, "--quick")
    assert rc == 0 and "quick" in out


def test_missing_folder_is_a_usage_error(tmp_path, capsys):
    assert main(["dataset", "validate", str(tmp_path / "nope")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["dataset", "validate", str(tmp_path)]) == 2  # empty folder: not a dataset
    assert "not a strawpush dataset" in capsys.readouterr().err
    assert main(["dataset", "info", str(tmp_path / "nope")]) == 2


def _truncate(p: Path) -> None:
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])


def _garbage(p: Path) -> None:
    p.write_bytes(np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes())


def _corrupt_image_chunk(p: Path) -> None:
    """Overwrite bytes inside the compressed tactile data (the header stays valid)."""
    with h5py.File(p, "r") as f:
        off = f["tactile"].id.get_chunk_info(1).byte_offset
    with open(p, "r+b") as fh:
        fh.seek(off + 8)
        fh.write(b"\xff" * 64)


def _k(name, value_fn):
    return lambda p: _rewrite_key(p, name, value_fn(p))


def _read(p: Path, name: str) -> np.ndarray:
    with h5py.File(p, "r") as f:
        return f[name][()]


def _nan_ee(p):
    a = _read(p, "ee_pose")
    a[12, 3] = np.nan
    return a


def _nan_loc_in_contact(p):
    a = _read(p, "stem_location_mm")
    a[30] = np.nan  # episode 3's contact starts at frame 30
    return a


def _loc_without_contact(p):
    a = _read(p, "stem_location_mm")
    a[2] = 20.0
    return a


def _backwards_t(p):
    a = _read(p, "timestamp")
    a[40] = a[38]
    return a


def _zone_bad(p):
    a = _read(p, "zone")
    a[50] = 5
    return a


def _zone_zero_in_contact(p):
    a = _read(p, "zone")
    a[50] = 0
    return a


def _inf_force(p):
    a = _read(p, "contact_force")
    a[7] = np.inf
    return a


def _set(key, frame, value):
    """Rewrite ``key`` with ``value`` at ``frame``."""

    def change(p):
        a = _read(p, key)
        a[frame] = value
        return a

    return _k(key, change)


@pytest.mark.parametrize(
    "corrupt, expected",
    [
        (_truncate, "cannot be opened as HDF5"),
        (_garbage, "cannot be opened as HDF5"),
        (_corrupt_image_chunk, "key 'tactile' cannot be read"),
        (_k("ee_pose", lambda p: None), "missing key 'ee_pose'"),
        (_k("ee_pose", _nan_ee), "key 'ee_pose' has NaN at frame 12"),
        (
            _k("stem_location_mm", _nan_loc_in_contact),
            "key 'stem_location_mm' is NaN at frame 30 while in_contact is True",
        ),
        (
            _k("stem_location_mm", _loc_without_contact),
            "key 'stem_location_mm' is finite at frame 2 while in_contact is False",
        ),
        (
            _k("timestamp", _backwards_t),
            "timestamps not strictly increasing at frame 40 (t[39]=0.65 s",
        ),
        (
            _k("ee_pose", lambda p: _read(p, "ee_pose").astype(np.float32)),
            "key 'ee_pose' has per-frame shape (6,) dtype float32, schema says (6,) float64",
        ),
        (
            _k("tactile", lambda p: _read(p, "tactile")[:, :32]),
            "key 'tactile' has per-frame shape (32, 64, 3) dtype uint8",
        ),
        (_k("twist", lambda p: _read(p, "twist")[:-1]), "keys have different lengths"),
        (_k("zone", _zone_bad), "key 'zone' is 5 at frame 50"),
        (_k("zone", _zone_zero_in_contact), "key 'zone' is 0 at frame 50 while in contact"),
        (_k("contact_force", _inf_force), "key 'contact_force' has inf at frame 7"),
        # the learner's keys: present, of the schema's dtype, finite, the env's reward and ends
        (_k("reward", lambda p: None), "missing key 'reward'"),
        (
            _k("action_residual_rate", lambda p: _read(p, "action_residual_rate").astype("f4")),
            "key 'action_residual_rate' has per-frame shape () dtype float32, schema says ()",
        ),
        (_set("action_residual_rate", 4, np.nan), "key 'action_residual_rate' has NaN at frame 4"),
        (_set("compute_ms", 3, -1.0), "key 'compute_ms' is -1 ms at frame 3, outside the physical"),
        (
            _set("controller_estimate_mm", 5, np.inf),
            "key 'controller_estimate_mm' has inf at frame 5",
        ),
        (_set("reward", 50, -0.1), "key 'reward' is -0.1 at frame 50, but the env's is 0.0"),
        (
            _set("terminated", 60, True),
            "key 'terminated' is True at frame 60, but the env's is False",
        ),
        (_set("terminated", -1, False), "key 'terminated' is False at frame 119, but the env's is"),
        (_set("truncated", 7, True), "key 'truncated' is True at frame 7, but the env's is False"),
    ],
)
def test_each_corruption_is_caught_and_names_the_file(tmp_path, capsys, push_ds, corrupt, expected):
    ds = push_ds
    corrupt(ds.item_path(3))
    rc, out = _validate(tmp_path / "push", capsys)
    assert rc == 1, out
    line = f"first bad item: episodes/episode_000003.h5: {expected}"
    assert line in out, out
    assert f"episodes/episode_000003.h5: {expected}" in out.splitlines()[1]
    assert "1 of 6 episodes bad" in out
    assert "episode_000002" not in out and "episode_000004" not in out


def test_first_bad_item_is_the_first_by_name_and_every_problem_is_listed(tmp_path, capsys, push_ds):
    ds = push_ds
    _truncate(ds.item_path(4))
    _rewrite_key(ds.item_path(1), "ee_pose", _nan_ee(ds.item_path(1)))
    _rewrite_key(ds.item_path(1), "timestamp", _backwards_t(ds.item_path(1)))
    js = tmp_path / "report.json"
    rc, out = _validate(tmp_path / "push", capsys, "--json", str(js))
    assert rc == 1
    assert "first bad item: episodes/episode_000001.h5: key 'ee_pose' has NaN at frame 12" in out
    problems = [ln for ln in out.splitlines() if ln.startswith("episodes/")]
    assert len(problems) == 3
    assert "INVALID: 3 problem(s); 2 of 6 episodes bad" in out
    rep = json.loads(js.read_text())
    assert rep["valid"] is False
    assert rep["bad_items"] == ["episodes/episode_000001.h5", "episodes/episode_000004.h5"]


def test_quick_checks_shapes_but_not_values(tmp_path, capsys, push_ds):
    ds = push_ds
    _rewrite_key(ds.item_path(0), "ee_pose", _nan_ee(ds.item_path(0)))
    assert _validate(tmp_path / "push", capsys, "--quick")[0] == 0
    _rewrite_key(ds.item_path(2), "zone", _read(ds.item_path(2), "zone").astype(np.int32))
    rc, out = _validate(tmp_path / "push", capsys, "--quick")
    assert rc == 1 and "first bad item: episodes/episode_000002.h5: key 'zone'" in out


def test_leftovers_and_failures_are_noted_without_failing(tmp_path, capsys, push_ds):
    ds = push_ds
    (ds.item_dir / "episode_000006.h5.tmp").write_bytes(b"partial")
    ds.record_failure(7, "unstable", {"zone": 2})
    rc, out = _validate(tmp_path / "push", capsys)
    assert rc == 0, out
    assert "note: episodes/episode_000006.h5.tmp: leftover temporary file" in out
    assert "note: meta/failed.jsonl: 1 item(s) dropped by the generator (unstable x1)" in out
    assert "VALID" in out


def test_metadata_problems(tmp_path, capsys):
    ds = make_push(tmp_path / "push", stats=False)
    info_path = ds.root / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    info["format_version"] = 99
    info["keys"]["ee_pose"]["dtype"] = "float32"
    info_path.write_text(json.dumps(info))
    rc, out = _validate(ds.root, capsys)
    assert rc == 1
    assert "meta/info.json: format_version is 99" in out
    assert "meta/info.json: key 'ee_pose' is declared as shape [6] float32" in out
    assert "note: meta/stats.json: missing" in out
    assert "first bad item" not in out  # the items themselves are fine
    info_path.write_text("{ not json")
    rc, out = _validate(ds.root, capsys)
    assert rc == 1 and "meta/info.json: cannot be read as JSON" in out
    info_path.unlink()
    rc, out = _validate(ds.root, capsys)
    assert rc == 1 and "meta/info.json: missing" in out and "as kind 'push'" in out


# --- info ---------------------------------------------------------------------------------------
def test_info_push_counts(tmp_path, capsys):
    eps = [*PUSH_EPISODES, (70, 69, 1, 0.0)]  # one more, contact only in its last frame
    ds = make_push(tmp_path / "push", episodes=eps, stats=False)
    # the last episode has no zone attribute: its zone comes from its first contact frame
    with h5py.File(ds.item_path(6), "r+") as f:
        f.attrs["meta"] = meta = json.dumps({"seed": 6})
        f.attrs["meta_sha256"] = text_hash(meta)
    inf = dataset_info(ds.root)
    n = sum(e[0] for e in eps)
    n_contact = sum(e[0] - e[1] for e in eps)
    assert inf["items"] == 7 and inf["frames"] == n
    assert inf["bytes_items"] == sum(p.stat().st_size for p in ds.item_paths())
    assert inf["bytes_per_frame"] == pytest.approx(inf["bytes_items"] / n)
    assert inf["contact_fraction"] == pytest.approx(n_contact / n)
    assert inf["episodes_per_zone"] == {"0": 0, "1": 3, "2": 2, "3": 2}
    assert inf["zone_source"] == {"attrs": 6, "first contact frame": 1}
    assert sum(inf["frames_per_zone"].values()) == n
    assert inf["frames_per_zone"]["0"] == n - n_contact
    disp = inf["max_displacement_mm"]
    want = sorted(e[3] for e in eps)
    assert disp["min"] == pytest.approx(0.0)
    assert disp["max"] == pytest.approx(10.0, abs=1e-4)
    assert disp["median"] == pytest.approx(np.median(want), abs=1e-4)
    assert inf["fps"] == 60 and inf["fps_timestamps"] == pytest.approx(60.0)

    png, js = tmp_path / "fig" / "hist.png", tmp_path / "info.json"
    assert main(["dataset", "info", str(ds.root), "--hist", str(png), "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert f"frames             {n}" in out
    assert "episodes per zone  none: 0  z1: 3  z2: 2  z3: 2" in out
    assert f"contact fraction   {n_contact / n:.3f}" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(png.parent.glob("*.tmp"))
    assert json.loads(js.read_text())["frames"] == n


def test_info_clm_counts_and_unreadable_items(tmp_path, capsys):
    ds = make_clm(tmp_path / "clm", shards=(20, 20, 10, 5))
    _truncate(ds.item_path(3))
    inf = dataset_info(ds.root)
    assert inf["samples"] == 50 and inf["items"] == 4
    assert inf["unreadable"] == ["shards/shard_000003.h5"]
    arrays = [clm_shard(n, i) for i, n in enumerate((20, 20, 10))]
    loc = np.concatenate([a["location_mm"] for a in arrays])
    face = np.concatenate([a["face_deg"] for a in arrays])
    assert inf["location_mm_range"] == pytest.approx([loc.min(), loc.max()])
    assert inf["samples_per_face_deg"] == {
        f"{v:g}": int((face == v).sum()) for v in (-40.0, 0.0, 40.0) if (face == v).any()
    }
    assert sum(inf["samples_per_zone"].values()) == 50
    assert inf["friction_range"] is None  # shards that do not record their friction
    png = tmp_path / "clm.png"
    assert main(["dataset", "info", str(ds.root), "--hist", str(png)]) == 0
    out = capsys.readouterr().out
    assert "samples            50" in out and "UNREADABLE" in out
    assert png.stat().st_size > 1000
