"""``strawpush dataset export``: LeRobotDataset v3.0 and Minari, read back by their own readers.

The LeRobot test reads the export with ``ledataset`` (``lerobot-dataset`` 0.4.4, a standalone
copy of LeRobot's dataset code; not in the ``[export]`` extra, whose pins it conflicts with) and
the parquet test with pyarrow alone; the Minari tests step ``strawpush/StemPush-v0`` on the same
reset options and compare. Each is skipped when its reader is not installed.
"""

from __future__ import annotations

import importlib
import json

import gymnasium as gym
import h5py
import numpy as np
import pytest

from strawpush import ENV_ID
from strawpush.cli import main
from strawpush.collect.generate_push import GeneratorConfig, RandomResidual, generate
from strawpush.control.base import ControlObservation
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data import export
from strawpush.data.store import Dataset


def _reader(name: str):
    """The module ``name``, or skip (a reader may fail on import for reasons of its own)."""
    try:
        return importlib.import_module(name)
    except Exception as e:  # ImportError, or a reader broken on import (torchvision)
        pytest.skip(f"{name} is not usable here: {type(e).__name__}: {e}")


@pytest.fixture(scope="module")
def push_dir(tmp_path_factory):
    """Four generated episodes (residuals, both directions, lost-stem endings among them)."""
    root = tmp_path_factory.mktemp("push") / "ds"
    generate(root, 4, GeneratorConfig(seed=11), workers=1, progress=False)
    return root


def _episodes(root):
    ds = Dataset.open(root)
    return [ds.read_item(p) for p in ds.item_paths()]


def _applied_rates(meta, n):
    """The residual rates the generator's own controller sent (its act() per step)."""
    ctl = RandomResidual(meta["residual"])
    return np.array([ctl.act(ControlObservation(k, None, None, None)) for k in range(n)])


def test_minari_refuses_a_recording(tmp_path):
    """A ``record`` set is not the env's loop (its sensor's noise and camera are not in the
    episodes): refused, as a set generated with --noise is."""
    _reader("minari")
    rec = tmp_path / "rec"
    assert main(["record", "--out", str(rec), "--duration", "0.3", "--no-progress"]) == 0
    with pytest.raises(DatasetError, match="not made by `strawpush generate push` without"):
        export.export_dataset(rec, tmp_path / "mi", "minari", progress=False)


def test_lerobot_export_parquet_holds_every_frame(push_dir, tmp_path):
    pq = _reader("pyarrow.parquet")
    out = tmp_path / "le"
    summary = export.export_dataset(push_dir, out, "lerobot", progress=False)
    assert not (tmp_path / "le.tmp").exists()
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 60
    table = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    assert info["total_frames"] == summary["frames"] == len(table["index"])
    start = 0
    for e, (arrays, meta) in enumerate(_episodes(push_dir)):
        n = len(arrays["timestamp"])
        rows = slice(start, start + n)
        assert table["episode_index"][rows] == [e] * n
        state = np.array(table["observation.state"][rows], np.float32)
        assert np.array_equal(state[:, :6], arrays["ee_pose"].astype(np.float32))
        action = np.array(table["action"][rows], np.float32)
        assert np.array_equal(action[:-1, :6], arrays["twist"][1:].astype(np.float32))
        assert np.array_equal(action[:-1, 6], _applied_rates(meta, n - 1).astype(np.float32))
        assert not action[-1].any()  # no command after the last frame
        # what each action led to: the next frame's reward and end flag, as the env gives them
        reward = np.array(table["next.reward"][rows], np.float32)
        assert np.array_equal(reward[:-1], arrays["reward"][1:].astype(np.float32))
        done = np.array(table["next.done"][rows], bool)
        assert np.array_equal(done[:-1], arrays["terminated"][1:]) and done[-1]
        start += n
    stats = json.loads((out / "meta" / "stats.json").read_text())
    assert np.array(stats["observation.images.tactile"]["mean"]).shape == (3, 1, 1)
    assert stats["action"]["count"] == [summary["frames"]]


def test_lerobot_writer_streams_and_its_stats_are_every_frames(push_dir, tmp_path):
    """The writer holds no episode's rows between adds and its memory does not grow with the
    episodes (numpy's allocations, traced, and pyarrow's pool: the old writer kept every frame,
    ~12 kB each, until close); each add reaches the data file on disk. Its stats.json is
    feature_stats of every frame at once, exactly, and for the images the min and max of every
    pixel and the exact mean and std to 1e-14 (from integer sums; summing every pixel in
    float64, the old writer's way, is off by up to 1e-10, 10^6 pixels along a column)."""
    import itertools
    import tracemalloc
    from fractions import Fraction

    pa, pq = _reader("pyarrow"), _reader("pyarrow.parquet")
    from strawpush.data.lerobot import LeRobotWriter, feature_stats

    episodes = [export.lerobot_columns(a, m) for a, m in _episodes(push_dir)]
    writer = LeRobotWriter(tmp_path / "le", 60, pa, pq)
    data = tmp_path / "le" / "data" / "chunk-000" / "file-000.parquet"
    sizes, held = [], []
    tracemalloc.start()
    try:
        for i in range(12):  # the four episodes three times, each add a fresh copy
            writer.add({k: v.copy() for k, v in episodes[i % 4].items()}, "push", f"e{i}")
            assert writer.buffered_rows == 0
            sizes.append(data.stat().st_size)
            held.append(tracemalloc.get_traced_memory()[0] + pa.total_allocated_bytes())
    finally:
        tracemalloc.stop()
    frames = [len(c["timestamp"]) for c in episodes]
    assert writer.frames == 3 * sum(frames)
    assert all(b - a > 30 * min(frames) for a, b in itertools.pairwise(sizes))  # PNGs on disk
    # after the first round, 8 more episodes (> 8 * 30 frames * 12 kB ~ 3 MB held before)
    assert held[-1] - held[3] < 2 * 64 * 64 * 3 * min(frames), (held, frames)
    writer.close()
    stats = json.loads((tmp_path / "le" / "meta" / "stats.json").read_text())
    for name, ft in writer.features.items():
        if name in ("frame_index", "episode_index", "index", "task_index"):
            continue
        rows = np.concatenate([c[name] for c in episodes * 3])
        if ft["dtype"] != "image":
            assert stats[name] == json.loads(json.dumps(feature_stats(rows))), name
            continue
        # every pixel at once, as the writer computed it before it streamed
        ch = rows.reshape(-1, 3).astype(np.float64) / 255.0
        per = {"min": ch.min(0), "max": ch.max(0), "mean": ch.mean(0), "std": ch.std(0)}
        want = {k: v.reshape(3, 1, 1).tolist() for k, v in per.items()} | {"count": [len(rows)]}
        assert stats[name]["count"] == want["count"] == [writer.frames]
        assert stats[name]["min"] == want["min"] and stats[name]["max"] == want["max"]
        px = rows.reshape(-1, 3).astype(np.int64)
        for c in range(3):
            n, s1, s2 = len(px), int(px[:, c].sum()), int((px[:, c] ** 2).sum())
            mean, var = Fraction(s1, 255 * n), Fraction(s2, 255**2 * n) - Fraction(s1, 255 * n) ** 2
            got = (stats[name]["mean"][c][0][0], stats[name]["std"][c][0][0])
            np.testing.assert_allclose(got, (float(mean), float(var) ** 0.5), rtol=1e-14)
            np.testing.assert_allclose(
                got, (want["mean"][c][0][0], want["std"][c][0][0]), rtol=1e-9
            )


def test_lerobot_export_reads_back_with_lerobots_reader(push_dir, tmp_path, monkeypatch):
    """Every frame and array, through LeRobot's own reader: exact (the images are PNG, lossless;
    the poses, twists and rates are the HDF5 float64 values rounded to float32, compared with
    that rounding, and ``timestamp`` likewise; LeRobot's reader gives images as float32 CHW in
    [0, 1], so ``round(x * 255)`` is the stored byte)."""
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))
    lerobot = _reader("ledataset.datasets.lerobot_dataset")
    out = tmp_path / "le"
    export.export_dataset(push_dir, out, "lerobot", progress=False)
    ds = lerobot.LeRobotDataset("strawpush/export", root=out)
    episodes = _episodes(push_dir)
    assert ds.num_episodes == len(episodes)
    assert ds.num_frames == sum(len(a["timestamp"]) for a, _ in episodes)
    i = 0
    for e, (arrays, meta) in enumerate(episodes):
        n = len(arrays["timestamp"])
        rates = _applied_rates(meta, n - 1)
        for k in range(n):
            item = ds[i]
            i += 1
            assert int(item["episode_index"]) == e and int(item["frame_index"]) == k
            img = np.rint(item["observation.images.tactile"].numpy() * 255).astype(np.uint8)
            assert np.array_equal(img.transpose(1, 2, 0), arrays["tactile"][k][..., ::-1])
            state = np.concatenate([arrays["ee_pose"][k], arrays["planned_pose"][k]])
            assert np.array_equal(item["observation.state"].numpy(), state.astype(np.float32))
            if k < n - 1:
                act = np.append(arrays["twist"][k + 1], rates[k]).astype(np.float32)
            else:
                act = np.zeros(7, np.float32)
            assert np.array_equal(item["action"].numpy(), act)
            last = k == n - 1
            reward = 0.0 if last else np.float32(arrays["reward"][k + 1])
            assert float(item["next.reward"]) == reward
            assert bool(item["next.done"]) == (last or bool(arrays["terminated"][k + 1]))
            loc = float(item["ground_truth.stem_location_mm"])
            assert loc == arrays["stem_location_mm"][k] or (
                np.isnan(loc) and np.isnan(arrays["stem_location_mm"][k])
            )
            assert bool(item["ground_truth.in_contact"]) == arrays["in_contact"][k]
            assert int(item["ground_truth.zone"]) == arrays["zone"][k]
            assert float(item["ground_truth.contact_force"]) == arrays["contact_force"][k]
            assert float(item["timestamp"]) == np.float32(arrays["timestamp"][k])
            assert meta["trajectory"] in item["task"]
    assert ds.meta.stats["observation.state"]["mean"].shape == (12,)


def _reset_options(meta):
    """What the env is reset with to replay an episode: every TaskOptions field it ran with."""
    import dataclasses

    from strawpush.task.push import TaskOptions

    return dataclasses.asdict(TaskOptions.from_record(meta["options"]))


def test_minari_export_equals_the_env(push_dir, tmp_path, monkeypatch):
    """load_dataset reads it; stepping the env from each episode's reset options with its
    actions gives its observations, rewards, terminations and truncations (all exact: the
    episode stores them as the env defines them), and ends where it ends."""
    minari = _reader("minari")
    export.export_dataset(push_dir, tmp_path / "mi", "minari", progress=False)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "mi"))
    data = minari.load_dataset(export.MINARI_ID)
    episodes = _episodes(push_dir)
    assert data.total_episodes == len(episodes)
    env = gym.make(ENV_ID)
    lost_ending = False
    for (arrays, meta), ep in zip(episodes, data.iterate_episodes(), strict=True):
        obs, _ = env.reset(options=_reset_options(meta))
        assert np.array_equal(ep.observations["tactile"][0], obs["tactile"])
        assert np.array_equal(ep.observations["ee_pose"][0], obs["ee_pose"])
        for k, action in enumerate(ep.actions):
            obs, reward, term, trunc, _ = env.step(action)
            assert np.array_equal(ep.observations["tactile"][k + 1], obs["tactile"]), k
            assert np.array_equal(ep.observations["ee_pose"][k + 1], obs["ee_pose"]), k
            assert ep.rewards[k] == reward, k
            assert (ep.terminations[k], ep.truncations[k]) == (term, trunc), k
            assert (term or trunc) == (k == len(ep.actions) - 1), k
        lost_ending |= len(ep.actions) < len(arrays["timestamp"]) - 1
        assert np.array_equal(ep.actions[:, 0], arrays["action_residual_rate"][: len(ep.actions)])
    assert lost_ending  # the fixture has an episode the env ends early (the stem lost)


@pytest.mark.filterwarnings("ignore:`.*` is set to None:UserWarning")
def test_minari_data_collector_records_the_env(tmp_path, monkeypatch):
    """Minari's own DataCollector wraps strawpush/StemPush-v0 and writes a dataset
    load_dataset reads back as it was stepped."""
    minari = _reader("minari")
    _reader("jax")  # the DataCollector's buffers need it (minari[create])
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    env = minari.DataCollector(gym.make(ENV_ID), jpeg_encoding=False)
    obs, _ = env.reset(seed=3, options={"duration": 0.5})
    seen, rewards, done = [obs], [], False
    while not done:
        obs, reward, term, trunc, _ = env.step(np.array([0.2], np.float32))
        seen.append(obs)
        rewards.append(reward)
        done = term or trunc
    env.create_dataset("strawpush/collected-v0", algorithm_name="constant", author="test")
    ep = next(minari.load_dataset("strawpush/collected-v0").iterate_episodes())
    assert len(ep.actions) == len(rewards) > 0
    assert np.array_equal(ep.rewards, rewards)
    assert np.array_equal(ep.observations["tactile"], np.stack([o["tactile"] for o in seen]))
    assert np.array_equal(ep.observations["ee_pose"], np.stack([o["ee_pose"] for o in seen]))


def test_export_refuses_an_existing_folder_and_names_the_missing_extra(
    push_dir, tmp_path, monkeypatch, capsys
):
    full = tmp_path / "full"
    full.mkdir()
    (full / "x").write_text("mine")
    with pytest.raises(ConfigError, match="already exists and is not an empty folder"):
        export.export_dataset(push_dir, full, "lerobot")
    assert (full / "x").read_text() == "mine"
    with pytest.raises(ConfigError, match="points inside"):
        export.export_dataset(push_dir, push_dir / "le", "lerobot")
    real = importlib.import_module

    def missing(name, *args):
        if name.split(".")[0] in ("pyarrow", "minari"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return real(name, *args)

    monkeypatch.setattr(export.importlib, "import_module", missing)
    args = ["dataset", "export", str(push_dir), "--out", str(tmp_path / "o"), "--no-progress"]
    for fmt in export.FORMATS:
        assert main([*args, "--format", fmt]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and 'pip install "strawpush[export]"' in err
        assert not (tmp_path / "o").exists() and not (tmp_path / "o.tmp").exists()


def test_cli_export_writes_a_lerobot_folder(push_dir, tmp_path, capsys):
    _reader("pyarrow")
    out = tmp_path / "cli"
    args = ["dataset", "export", str(push_dir), "--format", "lerobot", "--out", str(out)]
    assert main([*args, "--no-progress"]) == 0
    assert "4 episodes" in capsys.readouterr().out
    with h5py.File(Dataset.open(push_dir).item_paths()[0], "r") as f:
        n = f["timestamp"].shape[0]
    episodes = _reader("pyarrow.parquet").read_table(
        out / "meta/episodes/chunk-000/file-000.parquet"
    )
    assert episodes.column("length")[0].as_py() == n
