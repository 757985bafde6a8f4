"""`strawpush generate push`: content, determinism, resume after a kill, config mismatch."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from strawpush.collect.generate_push import GeneratorConfig, RandomResidual, generate, make_episode
from strawpush.control.base import ControlObservation
from strawpush.core.errors import ConfigError, DatasetError
from strawpush.data.schema import PUSH_KEYS
from strawpush.data.store import Dataset

# short pushes keep the tests fast
FAST = GeneratorConfig(seed=3, randomize_scene=True)


def test_episode_content_follows_the_schema_and_the_physics():
    arrays, attrs = make_episode(FAST, 0)
    n = len(arrays["timestamp"])
    for name, key in PUSH_KEYS.items():
        assert arrays[name].shape == (n, *key.shape), name
        assert arrays[name].dtype == np.dtype(key.dtype), name
    assert np.all(np.diff(arrays["timestamp"]) > 0)
    np.testing.assert_allclose(np.diff(arrays["timestamp"]), 1 / 60, atol=1e-6)
    inc = arrays["in_contact"]
    assert inc.any() and not inc[0], "the first frame is untouched (reference), then contact"
    loc = arrays["stem_location_mm"]
    assert np.all(np.isnan(loc[~inc])) and np.all(np.isfinite(loc[inc]))
    assert np.all((arrays["zone"] == 0) == ~inc)
    # the first frame is the untouched membrane
    # the planned pose leads the measured pose by at most the tracking error
    err = np.abs(arrays["planned_pose"][:, :3] - arrays["ee_pose"][:, :3]).max()
    assert err < 2e-3
    assert attrs["index"] == 0 and attrs["touched"]
    # the learner's arrays: the residual the generator's controller sent, its time, no estimate
    ctl = RandomResidual(attrs["residual"])
    sent = [ctl.act(ControlObservation(k, None, None, None)) for k in range(n - 1)]
    assert attrs["residual"]["amplitudes"] and arrays["action_residual_rate"].tolist() == [*sent, 0]
    assert (arrays["compute_ms"][:-1] > 0).all() and np.isnan(
        arrays["controller_estimate_mm"]
    ).all()


def test_episode_depends_only_on_seed_and_index():
    a, _ = make_episode(FAST, 5)
    b, _ = make_episode(FAST, 5)
    for k in a:  # but the controller's time, which a clock measures
        if not PUSH_KEYS[k].clock:
            np.testing.assert_array_equal(a[k], b[k])
    c, _ = make_episode(FAST, 6)
    assert a["tactile"].shape != c["tactile"].shape or not np.array_equal(
        a["tactile"], c["tactile"]
    )


def test_mix_covers_both_directions_scenes_zones_and_kinds():
    from strawpush.collect.generate_push import _draw_options

    seen = {"trajectory": set(), "direction": set(), "scene": set(), "zone": set()}
    for i in range(60):
        rng = np.random.default_rng(np.random.SeedSequence([0, i]))
        o, _ = _draw_options(GeneratorConfig(), i, rng)
        for k in seen:
            seen[k].add(getattr(o, k))
    assert seen["trajectory"] == {"linear", "circular", "planner"}
    assert seen["direction"] == {1, -1}
    assert seen["scene"] == {"single", "cluster"}
    assert seen["zone"] == {1, 2, 3}


def test_generate_resume_and_config_mismatch(tmp_path):
    out = tmp_path / "ds"
    s1 = generate(out, 3, FAST, workers=1, progress=False)
    assert s1["written"] == 3 and s1["total_done"] == 3
    ds = Dataset.open(out)
    mtimes = {p.name: p.stat().st_mtime_ns for p in ds.item_paths()}
    (ds.item_path(1)).unlink()
    s2 = generate(out, 4, FAST, workers=1, progress=False)
    assert s2["written"] == 2 and s2["already_done"] == 2  # 1 was lost, 3 is new
    for p in ds.item_paths():
        if p.name in mtimes and p.name != ds.item_path(1).name:
            assert p.stat().st_mtime_ns == mtimes[p.name], "finished episodes are never rewritten"
    assert ds.stats() is not None and ds.stats()["items"] == 4
    with pytest.raises(DatasetError, match="different config"):
        generate(out, 4, GeneratorConfig(seed=4), workers=1, progress=False)


def test_killed_run_resumes_without_losing_or_duplicating(tmp_path):
    out = tmp_path / "ds"
    cmd = [
        sys.executable,
        "-m",
        "strawpush.cli",
        "generate",
        "push",
        "--out",
        str(out),
        "--episodes",
        "8",
        "--workers",
        "2",
        "--seed",
        "3",
        "--no-progress",
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    ep_dir = out / "episodes"
    deadline = time.time() + 120
    while time.time() < deadline:  # kill once some (not all) episodes are finished
        if ep_dir.exists() and len(list(ep_dir.glob("*.h5"))) >= 2:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = {p.name for p in ep_dir.glob("*.h5")}
    assert 2 <= len(done_before) < 8
    # every finished file is whole
    ds = Dataset.open(out)
    for p in ds.item_paths():
        ds.read_item(p)
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert len(ds.item_paths()) == 8 and not list(ep_dir.glob("*.tmp"))
    assert f"{8 - len(done_before)} now" in r.stdout
    # and the content equals a clean run of the same episode
    a, _ = ds.read_item(7)
    b, _ = make_episode(FAST, 7)
    np.testing.assert_array_equal(a["tactile"], b["tactile"])
    np.testing.assert_array_equal(a["ee_pose"], b["ee_pose"])


def test_bad_generator_options():
    with pytest.raises(ConfigError, match="mix"):
        GeneratorConfig(mix=(("zigzag", 1.0),))
    with pytest.raises(ConfigError, match="cluster_fraction"):
        GeneratorConfig(cluster_fraction=1.5)
    with pytest.raises(ConfigError, match="episodes"):
        generate("/tmp/never-written", 0, FAST)


def test_refuses_a_foreign_folder(tmp_path):
    (tmp_path / "notes.txt").write_text("my thesis")
    with pytest.raises(DatasetError, match="not a strawpush dataset"):
        generate(tmp_path, 1, FAST, progress=False)
    assert (tmp_path / "notes.txt").read_text() == "my thesis"


def test_stats_from_item_attributes_equal_stats_from_the_arrays(tmp_path):
    from strawpush.data.stats import compute_stats

    out = tmp_path / "ds"
    generate(out, 2, FAST, workers=1, progress=False)
    ds = Dataset.open(out)
    fast = compute_stats(ds)
    # the same from the arrays: pooled over both episodes
    arrays = [ds.read_item(i)[0] for i in range(2)]
    pose = np.concatenate([a["ee_pose"] for a in arrays])
    np.testing.assert_allclose(fast["keys"]["ee_pose"]["mean"], pose.mean(0), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fast["keys"]["ee_pose"]["std"], pose.std(0, ddof=1), rtol=1e-7)
    img = np.concatenate([a["tactile"].reshape(-1, 3) for a in arrays]).astype(float)
    np.testing.assert_allclose(fast["keys"]["tactile"]["mean"], img.mean(0), rtol=1e-9)
    loc = np.concatenate([a["stem_location_mm"] for a in arrays]).astype(float)
    assert fast["keys"]["stem_location_mm"]["count"] == np.isfinite(loc).sum()
