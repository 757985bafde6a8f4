"""Reliability, second round (items 5-7): copies of items, weights and figures that are not
finite numbers, and crafted data that used to be read without bound.

Each test is the probe of one finding: it reproduces what used to pass and checks the new refusal.
The probes that used to hang or fill the memory (a FIFO, ``/dev/zero``) run in a child process
with a time and memory limit, so on code without the fix they fail instead of stopping the run.
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from strawpush.cli import main
from strawpush.collect import generate_push
from strawpush.collect.generate_push import GeneratorConfig
from strawpush.core.errors import DatasetError
from strawpush.data import schema
from strawpush.data.item_checks import check_item
from strawpush.data.splits import split_items
from strawpush.data.store import Dataset
from strawpush.data.torch_datasets import CLMDataset, TFMDataset
from strawpush.data.validate import validate
from synthetic_data import NO_CONDITIONS, make_clm

torch = pytest.importorskip("torch")

from strawpush.models.checkpoints import load_model  # noqa: E402
from strawpush.models.clm_task import CLMTask  # noqa: E402

CFG = GeneratorConfig(seed=3)
TINY_CLM = {"hidden": [32, 8], "channels": [4, 8]}


def _errors(rep) -> str:
    return "\n".join(str(p) for p in rep.problems)


def _one_line_error(capsys, cmd: str) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"strawpush {cmd}: error: "), err
    return lines[0]


def _limit_child() -> None:  # pragma: no cover - runs in the child
    resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))


def _in_child(code: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    """``code`` run by a child Python with 1 GiB of address space; a hang past ``timeout`` fails
    the test (the child is killed)."""
    try:
        return subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            timeout=timeout,
            preexec_fn=_limit_child,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"still running after {timeout} s (blocked reading?)")


# --- 5. a copied item --------------------------------------------------------------------------
def test_a_copied_episode_is_a_problem_and_never_falls_into_two_splits(push_ds):
    root = push_ds.root
    copy = push_ds.item_path(11)
    shutil.copy(push_ds.item_path(3), copy)
    for quick in (True, False):
        rep = validate(root, quick=quick)
        assert rep.bad_items == ["episodes/episode_000011.h5"], _errors(rep)
        assert "holds item 3 (attribute 'index'), but its name says item 11" in _errors(rep)
    with pytest.raises(DatasetError, match=r"episode_000011\.h5: holds item 3 .*name says item 11"):
        split_items(root)
    with pytest.raises(DatasetError, match=r"episode_000011\.h5: holds item 3"):
        TFMDataset(root, split="train", context=2, horizon=2)
    # the copy's index set to its name (or an exact repeat): noted, and split with the original
    with h5py.File(copy, "r+") as f:
        f.attrs["index"] = 11
    rep = validate(root)
    assert rep.ok, _errors(rep)
    assert any(
        n.where == "episodes/episode_000011.h5"
        and "holds the same content as episodes/episode_000003.h5" in n.message
        for n in rep.notes
    ), rep.notes
    for seed in range(20):  # by name alone, 3 and 11 fall into different splits for most seeds
        s = split_items(root, seed=seed)
        assert [k for k, v in s.items() if copy in v] == [
            k for k, v in s.items() if push_ds.item_path(3) in v
        ], seed
        assert sum(len(v) for v in s.values()) == 7


def test_a_repeated_clm_shard_shares_no_sample_across_splits(tmp_path):
    ds = make_clm(tmp_path / "clm", stats=False)
    shutil.copy(ds.item_path(0), ds.item_path(3))
    with h5py.File(ds.item_path(3), "r+") as f:
        f.attrs["index"] = 3
    rep = validate(ds.root)
    assert rep.ok and "holds the same content as shards/shard_000000.h5" in str(rep.notes)
    got = {s: CLMDataset(ds.root, split=s).location_mm.tolist() for s in ("train", "val", "test")}
    assert sum(len(v) for v in got.values()) == 20 + 20 + 10 + 20  # the repeat is kept
    for a, b in (("train", "val"), ("train", "test"), ("val", "test")):
        assert not set(got[a]) & set(got[b]), (a, b)


def test_an_episode_copied_over_another_is_redone_on_resume(tmp_path):
    out = tmp_path / "push"
    generate_push.generate(out, 3, CFG, progress=False)
    ds = Dataset.open(out)
    shutil.copy(ds.item_path(1), ds.item_path(2))
    assert any("name says item 2" in p for p in check_item(ds.item_path(2), "push").problems)
    assert validate(out, quick=True).bad_items == ["episodes/episode_000002.h5"]
    s = generate_push.generate(out, 3, CFG, progress=False)
    assert (s["written"], s["redone"], s["corrupt_indices"]) == (1, 1, [2])
    arrays, _ = ds.read_item(2)
    fresh, _ = generate_push.make_episode(CFG, 2)
    for k, a in fresh.items():  # the real episode 2, not the copy of episode 1
        if not schema.PUSH_KEYS[k].clock:  # (the controller's time is measured anew)
            np.testing.assert_array_equal(arrays[k], a)
    assert validate(out).ok


# --- 6. weights, configs and figures that are not finite ----------------------------------------
@pytest.fixture(scope="module")
def clm_dir(tmp_path_factory):
    return make_clm(tmp_path_factory.mktemp("nan") / "clm", shards=(40, 40)).root


def _clm_checkpoint(path: Path, weights: float | None = None, **over) -> Path:
    """A slim CLM checkpoint (random weights of a small config): with ``weights``, its first
    tensor (``features.0.weight``) filled with that value; ``over`` set in its config."""
    task = CLMTask()
    cfg = {**task.config_type().to_dict(), **TINY_CLM}
    sd = task.build_model(cfg).state_dict()
    if weights is not None:
        sd["features.0.weight"].fill_(weights)
    ck = {
        "format": "strawpush-checkpoint",
        "format_version": 1,
        "model": "clm",
        "config": {**cfg, "trained_on": NO_CONDITIONS, **over},
        "state_dict": sd,
    }
    torch.save(ck, path)
    return path


@pytest.mark.parametrize(
    "weights, over, needle",
    [
        (float("nan"), {}, "tensor 'features.0.weight' holds NaN"),
        (float("inf"), {}, "tensor 'features.0.weight' holds inf"),
        (None, {"x_tip_mm": float("nan")}, "config key 'x_tip_mm' is nan"),
        (None, {"input_scale": float("inf")}, "config key 'input_scale' is inf"),
        (None, {"fractions": [0.8, float("nan"), 0.1]}, "config key 'fractions[1]' is nan"),
    ],
)
def test_non_finite_weights_or_config_are_refused_naming_the_file(
    tmp_path, clm_dir, capsys, weights, over, needle
):
    ck = _clm_checkpoint(tmp_path / "bad.pt", weights, **over)
    with pytest.raises(DatasetError, match=f"{ck}: .*{needle}".replace("[", r"\[")):
        load_model("clm", ck)
    assert main(["evaluate", "clm", str(ck), "--data", str(clm_dir)]) == 2
    line = _one_line_error(capsys, "evaluate")
    assert str(ck) in line and needle in line


def test_bench_refuses_a_nan_clm_before_any_trial(tmp_path, capsys):
    ck = _clm_checkpoint(tmp_path / "nan_clm.pt", float("nan"))
    out = tmp_path / "bench"
    argv = ["bench", "--out", str(out), "--tables", "I", "--zones", "3", "--controllers", "pd"]
    argv += ["--trials", "1", "--clm", str(ck), "--no-plots", "--no-progress"]
    assert main(argv) == 2
    assert "holds NaN" in _one_line_error(capsys, "bench")
    assert not list(out.glob("trials/*.json")), "no trial ran"


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
def test_an_evaluation_whose_figures_are_not_finite_exits_non_zero(tmp_path, clm_dir, capsys):
    # every weight 3e38: finite, so it loads, but the outputs overflow float32
    ck = _clm_checkpoint(tmp_path / "huge.pt")
    sd = torch.load(ck, weights_only=True)
    for v in sd["state_dict"].values():
        if v.is_floating_point() and v.ndim:
            v.fill_(3e38)
    torch.save(sd, ck)
    rc = main(
        ["evaluate", "clm", str(ck), "--data", str(clm_dir), "--json", str(tmp_path / "f.json")]
    )
    assert rc == 2
    line = _one_line_error(capsys, "evaluate")
    assert "figures that are not finite" in line and "overall.mae_mm" in line, line
    assert not (tmp_path / "f.json").exists()


# --- 7. crafted data: non-regular files, sizes, claimed shapes, info values, zones ------------
_VALIDATE_AND_OPEN = """
import sys
from strawpush.cli import main
from strawpush.data.store import Dataset
rc = main(["dataset", "validate", "--quick", {root!r}])
try:
    Dataset.open({root!r})
except Exception as e:
    print("OPEN:", type(e).__name__, e)
sys.exit(rc)
"""


@pytest.mark.parametrize("what", ["fifo", "dev_zero", "too_large"])
def test_an_info_json_that_is_no_small_regular_file_is_refused_at_once(push_ds, what):
    info = push_ds.root / "meta" / "info.json"
    text = info.read_text()
    info.unlink()
    if what == "fifo":
        os.mkfifo(info)
    elif what == "dev_zero":
        info.symlink_to("/dev/zero")
    else:  # valid JSON, padded past the cap
        info.write_text(text + " " * schema.MAX_META_BYTES)
    r = _in_child(_VALIDATE_AND_OPEN.format(root=str(push_ds.root)))
    assert r.returncode == 1, r.stdout + r.stderr
    problem = "not a regular file" if what != "too_large" else "bytes, more than the"
    assert "meta/info.json: " in r.stdout and problem in r.stdout, r.stdout
    assert "OPEN: DatasetError" in r.stdout and problem in r.stdout.split("OPEN:")[1], r.stdout


def test_an_item_that_is_a_fifo_is_refused_at_once(push_ds):
    p = push_ds.item_path(2)
    p.unlink()
    os.mkfifo(p)
    code = f"""
import sys
from strawpush.cli import main
from strawpush.data.store import Dataset
from strawpush.data.torch_datasets import TFMDataset
root = {str(push_ds.root)!r}
rc = main(["dataset", "validate", "--quick", root])
try:
    TFMDataset(root, split="all", context=2, horizon=2)
except Exception as e:
    print("LOAD:", type(e).__name__, e)
print("ASIDE:", [q.name for q in Dataset.open(root).set_aside_corrupt()])
sys.exit(rc)
"""
    r = _in_child(code)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "episodes/episode_000002.h5: is a FIFO (named pipe), not a regular file" in r.stdout
    assert "LOAD: DatasetError" in r.stdout and "episode_000002.h5: is a FIFO" in r.stdout
    assert "ASIDE: ['episode_000002.h5.corrupt']" in r.stdout, r.stdout


def _claim_frames(path: Path, n: int) -> None:
    """Rewrite the item ``path`` so that every key claims ``n`` frames while only its first rows
    are stored (HDF5 reads chunks never written as zeros): a few kB claiming ``n`` frames."""
    tmp = path.with_name(path.name + ".craft")
    with h5py.File(path, "r") as f, h5py.File(tmp, "w", libver=("v110", "v110")) as g:
        for k, v in f.attrs.items():
            g.attrs[k] = v
        for name, d in f.items():
            a = d[()]
            chunks = (32, *a.shape[1:])
            g.create_dataset(
                name,
                shape=(n, *a.shape[1:]),
                dtype=a.dtype,
                chunks=chunks,
                fletcher32=True,
                compression="gzip",
            )
            g[name][: len(a)] = a
    os.replace(tmp, path)


def test_an_item_claiming_more_frames_than_it_stores_is_refused_by_quick_resume_and_loaders(
    push_ds,
):
    p = push_ds.item_path(0)
    _claim_frames(p, 20_000)
    assert p.stat().st_size < 200_000  # the 20,000 frames it claims are 250 MB
    rep = validate(push_ds.root, quick=True)
    assert rep.bad_items == ["episodes/episode_000000.h5"], _errors(rep)
    assert "claims 20000 frames but stores only" in _errors(rep)
    assert any("claims 20000 frames" in m for m in check_item(p, "push").problems)  # resume
    with pytest.raises(DatasetError, match=r"episode_000000\.h5: key '\w+' claims 20000 frames"):
        TFMDataset(push_ds.root, split="all", context=2, horizon=2)
    with pytest.raises(DatasetError, match=r"episode_000000\.h5: key '\w+' claims 20000 frames"):
        CLMDataset(push_ds.root, split="all", source="push")


@pytest.mark.parametrize(
    "field, value, needle",
    [
        ("fps", 1e308, "fps is 1e+308"),
        ("fps", 0.5, "fps is 0.5"),
        ("fps", "60", "fps is '60'"),
        ("config", "garbage", "config is 'garbage', not a JSON object"),
        ("config", [1, 2], "config is [1, 2], not a JSON object"),
    ],
)
def test_info_json_values_out_of_range_are_refused(push_ds, tmp_path, capsys, field, value, needle):
    info = push_ds.root / "meta" / "info.json"
    j = json.loads(info.read_text())
    j[field] = value
    info.write_text(json.dumps(j))
    rep = validate(push_ds.root, quick=True)
    assert not rep.ok and f"meta/info.json: {needle}" in _errors(rep), _errors(rep)
    with pytest.raises(DatasetError, match=needle.replace("[", r"\[").replace("+", r"\+")):
        Dataset.open(push_ds.root)
    argv = ["train", "tfm", "--data", str(push_ds.root), "--out", str(tmp_path / "run")]
    assert main([*argv, "--epochs", "1", "--no-progress"]) == 2
    assert needle in _one_line_error(capsys, "train")


def _set_frame(path: Path, frame: int, zone: int, loc_mm: float | None = None) -> None:
    """Set one in-contact frame's zone label (and location) in place, checksums recomputed."""
    from strawpush.data.itemfile import array_hash
    from strawpush.data.schema import HASH_ATTR

    with h5py.File(path, "r+") as f:
        for name, value in (("zone", zone), ("stem_location_mm", loc_mm)):
            if value is None:
                continue
            a = f[name][()]
            a[frame] = value
            f[name][...] = a
            f[name].attrs[HASH_ATTR] = array_hash(name, a.dtype, a.shape, [a])


def test_a_zone_label_that_contradicts_the_location_is_a_problem(push_ds):
    p = push_ds.item_path(1)  # zone 2 from 27 mm, sliding 8 mm towards the tip past 32 mm
    arrays, _ = push_ds.read_item(1)
    k = int(np.flatnonzero(arrays["in_contact"])[0])
    assert arrays["zone"][k] == 2
    _set_frame(p, k, 3)
    rep = validate(push_ds.root)
    assert rep.bad_items == ["episodes/episode_000001.h5"], _errors(rep)
    assert f"key 'zone' is 3 at frame {k}" in _errors(rep)
    assert "stem_location_mm 27.00 mm lies in zone 2" in _errors(rep), _errors(rep)
    # at a zone boundary (32 mm: zone 2 below, 3 above) the label may be either within 0.1 mm
    _set_frame(p, k, 2, 32.05)
    _set_frame(p, k + 1, 3, 31.95)
    assert validate(push_ds.root).ok, _errors(validate(push_ds.root))
    _set_frame(p, k, 2, 32.3)
    assert "key 'zone' is 2 at frame" in _errors(validate(push_ds.root))


def test_a_meta_attribute_over_the_cap_is_refused(push_ds):
    p = push_ds.item_path(4)
    with h5py.File(p, "r+") as f:
        f.attrs["meta"] = json.dumps({"pad": "x" * schema.MAX_META_BYTES})
    rep = validate(push_ds.root, quick=True)
    assert "attribute 'meta' is" in _errors(rep) and "bytes, more than the" in _errors(rep)
    with pytest.raises(DatasetError, match=r"episode_000004\.h5: attribute 'meta' is \d+ bytes"):
        TFMDataset(push_ds.root, split="all", context=2, horizon=2)
