"""Under a sensing delay each stored image shows an earlier moment than its frame's labels: the
episode records the lag, and the datasets read an image's label where the image was taken."""

import glob
import json

import h5py
import numpy as np
import pytest

from strawpush.cli import main
from strawpush.core.errors import DatasetError
from strawpush.data.alignment import LAG_KEY, image_frames, lag_problem
from strawpush.data.itemfile import text_hash
from strawpush.data.torch_datasets import CLMDataset, TFMDataset
from strawpush.data.validate import validate
from synthetic_data import PUSH_EPISODES, make_push


@pytest.fixture(scope="module")
def lab_push(tmp_path_factory):
    out = tmp_path_factory.mktemp("lag") / "push"
    args = ["generate", "push", "--out", str(out), "--episodes", "2", "--seed", "5"]
    assert main([*args, "--delay", "lab", "--no-progress"]) == 0
    return out


def _episodes(root):
    return sorted(glob.glob(str(root / "episodes" / "*.h5")))


def test_a_lab_episode_records_each_images_lag(lab_push):
    for path in _episodes(lab_push):
        with h5py.File(path, "r") as f:
            lag = np.asarray(json.loads(f.attrs["meta"])[LAG_KEY])
            n = f["tactile"].shape[0]
        assert lag.shape == (n,)
        # the lab loop: 2 frames of latency plus up to 1 of jitter, once the line has filled
        assert set(lag[3:]) <= {2, 3} and 3 in lag and 2 in lag
        assert lag[0] == 0  # before anything arrives the first frame is shown
        src = np.arange(n) - lag
        assert np.all(np.diff(src) >= 0)  # frames arrive in order


def test_datasets_label_an_image_with_the_moment_it_shows(lab_push):
    ds = CLMDataset(lab_push, split="all", source="push")
    tfm = TFMDataset(lab_push, split="all", context=2, horizon=3)
    checked = 0
    for k, path in enumerate(ds.files):
        with h5py.File(path, "r") as f:
            loc = f["stem_location_mm"][:]
            lag = np.asarray(json.loads(f.attrs["meta"])[LAG_KEY])
        sel = ds._file == k
        frames = ds._frame[sel]
        np.testing.assert_array_equal(ds.location_mm[sel], loc[frames - lag[frames]])
        # the frame's own label differs from its image's while the stem slides
        assert np.nanmax(np.abs(loc[frames] - ds.location_mm[sel])) > 0.2
        checked += len(frames)
    assert checked > 100
    w = tfm[40]
    path, s = tfm.window(40)
    with h5py.File(path, "r") as f:
        loc = f["stem_location_mm"][:]
    at = tfm.image_frames[path][s : s + tfm.T]
    np.testing.assert_allclose(w["stem_location_mm"].numpy(), np.nan_to_num(loc[at]), rtol=0)


def test_an_ideal_record_or_none_is_aligned_as_it_is_and_a_bad_one_is_refused(tmp_path):
    assert np.array_equal(image_frames({}, 4), np.arange(4))
    assert np.array_equal(image_frames({LAG_KEY: [0, 1, 1, 2]}, 4), [0, 0, 1, 1])
    assert lag_problem({LAG_KEY: [0, 1, 1, 2]}, 4) is None and lag_problem({}, 4) is None
    for bad in ([0, 1], [0, -1, 0, 0], [1, 0, 0, 0], [0.5, 0, 0, 0]):
        assert LAG_KEY in lag_problem({LAG_KEY: bad}, 4)
    # a bad record in a file: a problem for validate, and every read refuses the file
    ds = make_push(tmp_path / "push", episodes=PUSH_EPISODES[:2])
    p = ds.item_path(1)
    with h5py.File(p, "r+") as f:
        meta = json.loads(f.attrs["meta"])
        f.attrs["meta"] = text = json.dumps({**meta, LAG_KEY: [1] * 80})  # frame 0 has none before
        f.attrs["meta_sha256"] = text_hash(text)
    rep = validate(ds.root)
    assert rep.bad_items == ["episodes/episode_000001.h5"]
    assert f"meta '{LAG_KEY}' must be >= 0 and reach no frame before the first" in str(rep.problems)
    with pytest.raises(DatasetError, match=rf"episode_000001\.h5: meta '{LAG_KEY}'"):
        TFMDataset(ds.root, split="all", context=2, horizon=2)


def test_frame_labels_on_request_and_a_bad_choice_refused(lab_push):
    from strawpush.core.errors import ConfigError
    from strawpush.models.clm_task import CLMTask

    img = CLMDataset(lab_push, split="all", source="push")
    own = CLMDataset(lab_push, split="all", source="push", align=False)
    path = own.files[0]
    with h5py.File(path, "r") as f:
        loc = f["stem_location_mm"][:]
    sel = own._file == 0
    np.testing.assert_array_equal(own.location_mm[sel], loc[own._frame[sel]])
    assert not np.array_equal(img.location_mm, own.location_mm)
    task = CLMTask()
    cfg = task.config_type().to_dict()
    assert cfg["push_labels"] == "image"
    with pytest.raises(ConfigError, match=r"clm\.push_labels must be one of image, frame"):
        task.config_type.from_dict({**cfg, "push_labels": "later"})
