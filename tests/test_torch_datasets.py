"""Train/val/test splits and the CLM / TFM torch datasets on small synthetic datasets."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import h5py
import numpy as np
import pytest

from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data import Dataset
from strawpush.data.splits import split_items
from strawpush.data.stats import normalization
from strawpush.data.torch_datasets import CLMDataset, TFMDataset

torch = pytest.importorskip("torch")

from synthetic_data import (  # noqa: E402  (tests/ is on sys.path under pytest)
    GEOM,
    PUSH_EPISODES,
    clm_shard,
    make_clm,
    make_push,
    push_episode,
)


@pytest.fixture(scope="module")
def push_root(tmp_path_factory):
    return make_push(tmp_path_factory.mktemp("tds") / "push").root


@pytest.fixture(scope="module")
def clm_root(tmp_path_factory):
    return make_clm(tmp_path_factory.mktemp("tds") / "clm").root


def test_importing_the_data_package_does_not_import_torch():
    code = (
        "import sys, strawpush.data, strawpush.data.torch_datasets, strawpush.data.validate, "
        "strawpush.data.info, strawpush.data.splits, strawpush.data.stats, strawpush.cli.dataset; "
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# --- splits -------------------------------------------------------------------------------------
def test_splits_are_deterministic_disjoint_and_complete(tmp_path):
    paths = [tmp_path / f"episodes/episode_{i:06d}.h5" for i in range(103)]
    s = split_items(paths, seed=3)
    assert [len(s[k]) for k in ("train", "val", "test")] == [83, 10, 10]
    assert sum(len(v) for v in s.values()) == 103
    every = [p for v in s.values() for p in v]
    assert sorted(every) == sorted(paths) and len(set(every)) == 103
    assert split_items(list(reversed(paths)), seed=3) == s  # order of the input does not matter
    assert split_items(paths, seed=4) != s
    # only the names count: the same items in another folder split the same way
    moved = split_items([tmp_path / "elsewhere" / p.name for p in paths], seed=3)
    assert {k: [p.name for p in v] for k, v in moved.items()} == {
        k: [p.name for p in v] for k, v in s.items()
    }
    # stable across processes (no reliance on Python's salted hash)
    code = (
        "from pathlib import Path; from strawpush.data.splits import split_items; "
        "s = split_items([Path('episode_%06d.h5' % i) for i in range(103)], seed=3); "
        "print(','.join(p.name for p in s['val']))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ",".join(p.name for p in s["val"])


def test_split_counts_and_errors(push_root):
    s = split_items(push_root)  # 6 episodes at 0.8/0.1/0.1: every split gets one
    assert [len(s[k]) for k in ("train", "val", "test")] == [4, 1, 1]
    assert split_items(Dataset.open(push_root)) == s
    assert [len(v) for v in split_items([f"e{i}.h5" for i in range(10)]).values()] == [8, 1, 1]
    assert [len(v) for v in split_items(["a.h5", "b.h5"]).values()] == [2, 0, 0]
    with pytest.raises(ConfigError, match="summing to 1"):
        split_items(push_root, fractions=(0.5, 0.1, 0.1))
    with pytest.raises(ConfigError, match="split must be"):
        TFMDataset(push_root, split="training")


# --- TFM ----------------------------------------------------------------------------------------
def test_tfm_window_count_and_values(push_root):
    ds = TFMDataset(push_root, split="all", context=5, horizon=10)
    assert len(ds) == sum(n - 15 + 1 for n, *_ in PUSH_EPISODES)
    # window 40 of episode 1 (80 frames, contact from frame 20)
    first_of_ep1 = PUSH_EPISODES[0][0] - 15 + 1
    path, start = ds.window(first_of_ep1 + 12)
    assert path.name == "episode_000001.h5" and start == 12
    item = ds[first_of_ep1 + 12]
    want = push_episode(*PUSH_EPISODES[1])
    sl = slice(12, 27)
    assert item["images"].shape == (15, 3, 64, 64) and item["images"].dtype == torch.float32
    assert torch.allclose(item["images"][:, 0, 0, 0], torch.arange(12, 27) / 255.0)
    assert torch.allclose(item["images"][:, 2, 5, 7], (torch.arange(12, 27) + 6) / 255.0)
    assert float(item["images"].max()) <= 1.0 and float(item["images"].min()) >= 0.0
    poses = np.concatenate([want["ee_pose"][12:17], want["planned_pose"][17:27]])
    assert item["poses"].shape == (15, 6) and item["poses"].dtype == torch.float32
    np.testing.assert_allclose(item["poses"].numpy(), poses, rtol=1e-6)
    np.testing.assert_allclose(item["planned_pose"].numpy(), want["planned_pose"][sl], rtol=1e-6)
    contact = want["in_contact"][sl]
    assert contact[:8].sum() == 0 and contact[8:].all()  # contact starts at frame 20
    assert item["in_contact"].dtype == torch.bool
    assert item["in_contact"].numpy().tolist() == contact.tolist()
    assert item["stem_mask"].numpy().tolist() == contact.tolist()
    loc = item["stem_location_mm"].numpy()
    assert (loc[:8] == 0).all()
    np.testing.assert_allclose(loc[8:], want["stem_location_mm"][20:27])
    np.testing.assert_allclose(item["timestamp"].numpy(), np.arange(12, 27) / 60.0)
    assert int(item["episode"]) == 1 and int(item["start"]) == 12


def test_tfm_stride_split_and_short_episodes(push_root):
    ds = TFMDataset(push_root, split="all", context=3, horizon=4, stride=5)
    assert len(ds) == sum((n - 7) // 5 + 1 for n, *_ in PUSH_EPISODES)
    assert ds[1]["images"].shape == (7, 3, 64, 64) and ds.window(1)[1] == 5
    parts = [TFMDataset(push_root, split=s, context=3, horizon=4) for s in ("train", "val", "test")]
    assert sum(len(p) for p in parts) == len(
        TFMDataset(push_root, split="all", context=3, horizon=4)
    )
    assert not set(parts[0].files) & set(parts[1].files)
    with pytest.warns(UserWarning, match="skipped 2 episode"):
        ds = TFMDataset(push_root, split="all", context=40, horizon=50)  # T = 90
    assert len(ds.skipped_short) == 2 and len(ds) == sum(
        n - 89 for n, *_ in PUSH_EPISODES if n >= 90
    )
    with pytest.raises(DatasetError, match="shorter than a window"):
        TFMDataset(push_root, split="all", context=100, horizon=100)
    for bad in ({"context": 0}, {"horizon": 0}, {"stride": 0}, {"context": 2.5}):
        with pytest.raises(ConfigError):
            TFMDataset(push_root, **bad)


def test_tfm_dataloader_with_and_without_workers(push_root):
    from torch.utils.data import DataLoader

    ds = TFMDataset(push_root, split="train", context=2, horizon=3, stride=7)
    ds[0]  # open a file in the parent first: the workers must not share its handle
    for workers in (0, 2):
        seen = 0
        for batch in DataLoader(ds, batch_size=8, shuffle=True, num_workers=workers):
            assert batch["images"].shape[1:] == (5, 3, 64, 64)
            assert batch["poses"].shape[1:] == (5, 6) and batch["in_contact"].dtype == torch.bool
            # the frame index is encoded in the image: consecutive frames within a window
            f0 = (batch["images"][:, :, 0, 0, 0] * 255).round()
            assert torch.equal(f0 - f0[:, :1], torch.arange(5).expand_as(f0).float())
            assert torch.equal(f0[:, 0], batch["start"].float())
            seen += len(batch["images"])
        assert seen == len(ds)


def test_tfm_errors_name_the_file(tmp_path, clm_root):
    with pytest.raises(DatasetError, match="TFMDataset needs a 'push' dataset"):
        TFMDataset(clm_root)
    ds = make_push(tmp_path / "push", episodes=PUSH_EPISODES[:2], stats=False)
    with h5py.File(ds.item_path(1), "r+") as f:
        img = f["tactile"][()]
        del f["tactile"]
        f.create_dataset("tactile", data=img[:, :32, :32])
    with pytest.raises(
        DatasetError, match=r"episode_000001\.h5: key 'tactile' has per-frame shape \(32, 32, 3\)"
    ):
        TFMDataset(ds.root, split="all")
    with pytest.raises(DatasetError, match=r"episode_000001\.h5: key 'tactile' has per-frame"):
        CLMDataset(ds.root, split="all")
    data = ds.item_path(0).read_bytes()
    ds.item_path(0).write_bytes(data[: len(data) // 2])  # truncated
    with pytest.raises(DatasetError, match=r"episode_000000\.h5: cannot be opened"):
        TFMDataset(ds.root, split="all")


def test_normalization_from_stats_and_computed(tmp_path, push_root):
    n = normalization(push_root)
    assert n["source"] == "meta/stats.json"
    ee = np.concatenate([push_episode(*e)["ee_pose"] for e in PUSH_EPISODES])
    np.testing.assert_allclose(n["pose_mean"], ee.mean(axis=0), rtol=1e-9, atol=1e-12)
    std = ee.std(axis=0, ddof=1)
    std[std < 1e-6] = 1.0  # roll and pitch are constant in the synthetic set
    np.testing.assert_allclose(n["pose_std"], std, rtol=1e-9)
    assert set(n["keys"]) >= {"ee_pose", "planned_pose", "stem_location_mm"}
    ds = make_push(tmp_path / "push", stats=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = normalization(ds)
    assert m["source"] == "computed"
    np.testing.assert_allclose(m["pose_mean"], n["pose_mean"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(
        m["keys"]["stem_location_mm"]["mean"], n["keys"]["stem_location_mm"]["mean"], rtol=1e-6
    )
    # stale stats (computed over fewer items) are recomputed, with a warning
    (ds.root / "meta" / "stats.json").write_text(
        json.dumps({"kind": "push", "items": 2, "keys": {}})
    )
    with pytest.warns(UserWarning, match="covers 2 items"):
        assert normalization(ds)["source"] == "computed"
    t = TFMDataset(push_root, split="all", normalize_poses=True)
    raw = TFMDataset(push_root, split="all")
    np.testing.assert_allclose(
        t[3]["poses"].numpy(),
        (raw[3]["poses"].numpy() - n["pose_mean"]) / n["pose_std"],
        rtol=1e-5,
        atol=1e-5,
    )


# --- CLM ----------------------------------------------------------------------------------------
def test_clm_from_a_clm_set(clm_root):
    ds = CLMDataset(clm_root, split="all")
    assert len(ds) == 50
    shards = [clm_shard(n, i) for i, n in enumerate((20, 20, 10))]
    item = ds[23]  # shard 1, sample 3
    want = shards[1]
    assert item["image"].shape == (3, 64, 64) and item["image"].dtype == torch.float32
    diff = (want["tactile"][3].astype(np.float32) - want["reference"][3]) / 255.0
    np.testing.assert_allclose(item["image"].numpy(), diff.transpose(2, 0, 1))
    assert float(item["image"].min()) >= -1.0 and float(item["image"].max()) <= 1.0
    loc = float(want["location_mm"][3])
    assert float(item["location_mm"]) == pytest.approx(loc)
    base, tip = GEOM.x_base * 1000, GEOM.x_tip * 1000
    assert float(item["label"]) == pytest.approx((loc - base) / (tip - base), rel=1e-5)
    labels = torch.stack([ds[i]["label"] for i in range(len(ds))])
    assert float(labels.min()) >= 0.0 and float(labels.max()) <= 1.0
    # calibration samples are split per sample: disjoint, complete, deterministic, ~80/10/10
    split = [CLMDataset(clm_root, split=s) for s in ("train", "val", "test")]
    assert sum(len(s) for s in split) == 50
    locs = [sorted(s.location_mm.tolist()) for s in split]
    assert sorted(x for loc in locs for x in loc) == sorted(ds.location_mm.tolist())
    assert len(split[0]) > 30 and len(split[1]) >= 1 and len(split[2]) >= 1
    again = CLMDataset(clm_root, split="train")
    np.testing.assert_array_equal(again.location_mm, split[0].location_mm)
    with pytest.raises(DatasetError, match="needs a 'push' dataset"):
        CLMDataset(clm_root, source="push")


def test_clm_from_a_push_set_and_both(tmp_path, push_root, clm_root):
    ds = CLMDataset(push_root, split="all", source="push")
    assert len(ds) == sum(n - fc for n, fc, *_ in PUSH_EPISODES)  # every in-contact frame
    want = push_episode(*PUSH_EPISODES[0])
    item = ds[5]  # episode 0, contact from frame 10: frame 15, reference frame 0
    diff = (want["tactile"][15].astype(np.float32) - want["tactile"][0]) / 255.0
    np.testing.assert_allclose(item["image"].numpy(), diff.transpose(2, 0, 1))
    assert float(item["location_mm"]) == pytest.approx(float(want["stem_location_mm"][15]))
    both = CLMDataset([push_root, clm_root], split="all")
    assert len(both) == len(ds) + 50
    with pytest.raises(DatasetError, match="needs a 'clm' dataset"):
        CLMDataset([push_root, clm_root], source="clm")
    from torch.utils.data import DataLoader

    batch = next(iter(DataLoader(both, batch_size=16, shuffle=True, num_workers=0)))
    assert batch["image"].shape == (16, 3, 64, 64) and batch["label"].shape == (16,)

    # an episode already in contact at frame 0 has no reference frame: skipped, with a warning
    pd = make_push(tmp_path / "p2", episodes=[(60, 0, 1, 3.0), (60, 10, 2, 3.0)], stats=False)
    with pytest.warns(UserWarning, match="skipped 1 push episode"):
        c = CLMDataset(pd.root, split="all")
    assert c.skipped_contact_at_start == [pd.item_path(0)] and len(c) == 50


def test_preload_stride_and_repeat(push_root, clm_root):
    """``preload`` gives the lazy datasets' samples bit for bit; ``push_stride`` keeps every
    n-th in-contact frame of an episode, ``clm_repeat`` repeats a shard's samples in a row."""
    lazy = CLMDataset([push_root, clm_root], split="all")
    held = CLMDataset([push_root, clm_root], split="all", preload=True)
    assert len(lazy) == len(held) and held._held and not lazy._held
    for i in range(len(lazy)):
        a, b = lazy[i], held[i]
        assert all(torch.equal(a[k], b[k]) for k in a)
    assert {int(lazy[i]["source"]) for i in range(len(lazy))} == {0, 1}
    push = CLMDataset(push_root, split="all", push_stride=3)
    first = CLMDataset(push_root, split="all")
    n0 = PUSH_EPISODES[0][0] - PUSH_EPISODES[0][1]  # in-contact frames of episode 0
    np.testing.assert_array_equal(push.location_mm[: -(-n0 // 3)], first.location_mm[:n0:3])
    rep = CLMDataset(clm_root, split="all", clm_repeat=2)
    one = CLMDataset(clm_root, split="all")
    np.testing.assert_array_equal(rep.location_mm[:40], np.tile(one.location_mm[:20], 2))
    assert len(rep) == 2 * len(one)
    t_lazy, t_held = (
        TFMDataset(push_root, split="all"),
        TFMDataset(push_root, split="all", preload=True),
    )
    for i in (0, len(t_lazy) - 1):
        a, b = t_lazy[i], t_held[i]
        assert all(torch.equal(a[k], b[k]) for k in a)
    path, _ = t_lazy.window(0)
    with h5py.File(path) as f:
        ref = f["tactile"][0].transpose(2, 0, 1).astype(np.float32) / 255.0
    np.testing.assert_array_equal(t_lazy[0]["reference"].numpy(), ref)
