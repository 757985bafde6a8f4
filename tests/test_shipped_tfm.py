"""The shipped TFM loads and beats copy-last-frame on a freshly generated pushing set."""

import glob
import json

import h5py
import numpy as np
import pytest
import torch

from strawpush.cli import main
from strawpush.control.perception import ContactEstimator
from strawpush.models.checkpoints import load_model
from strawpush.models.tfm_eval import copy_last, rollout, ssim
from strawpush.models.weights import DEFAULT_TFM_WEIGHTS


@pytest.fixture(scope="module")
def fresh_pushes(tmp_path_factory):
    out = tmp_path_factory.mktemp("fresh") / "push"
    # the conditions the shipped TFM was trained under: the default finger, the lab loop
    args = ["generate", "push", "--out", str(out), "--episodes", "4", "--seed", "77"]
    rc = main([*args, "--delay", "lab", "--no-progress"])
    assert rc == 0
    return out


def test_shipped_tfm_beats_copy_last_and_helps_the_clm(fresh_pushes):
    path = DEFAULT_TFM_WEIGHTS
    assert path.is_file() and path.stat().st_size < 1_000_000
    meta = json.loads(path.with_suffix(".json").read_text())
    assert "command" in meta and "config" in meta
    m = load_model("tfm", None).net
    c, h = m.context, m.horizon
    xs, ps, qs, fut, refs, loc = [], [], [], [], [], []
    for f in sorted(glob.glob(str(fresh_pushes / "episodes" / "*.h5"))):
        with h5py.File(f, "r") as e:
            img = e["tactile"][:].transpose(0, 3, 1, 2).astype(np.float32) / 255
            ee, plan, s = e["ee_pose"][:], e["planned_pose"][:], e["stem_location_mm"][:]
        for t in range(5, len(img) - c - h, 5):
            xs.append(img[t : t + c])
            ps.append(ee[t : t + c])
            qs.append(plan[t + c : t + c + h])
            fut.append(img[t + c : t + c + h])
            refs.append(img[0])
            loc.append(s[t + c + h - 1])
    x, p, q = (torch.tensor(np.array(a), dtype=torch.float32) for a in (xs, ps, qs))
    y = torch.tensor(np.array(fut))
    with torch.inference_mode():
        out = rollout(m, x, p, q)
    l1 = (out - y).abs().mean((0, 2, 3, 4))
    base = (copy_last(x, h) - y).abs().mean((0, 2, 3, 4))
    assert len(xs) > 40
    assert torch.all(l1 < base), (l1 / base).tolist()  # every horizon step
    s_model = ssim(out, y).mean(0)
    s_copy = ssim(copy_last(x, h).expand_as(y).contiguous(), y).mean(0)
    assert torch.all(s_model > s_copy), (s_model - s_copy).tolist()  # every horizon step
    # the CLM reads the predicted t+H frame closer to the truth than the copied last frame
    est = ContactEstimator()
    loc = np.array(loc)
    ok = np.isfinite(loc)
    ref = torch.tensor(np.array(refs))[ok]
    e_pred = est.locate_diff_mm(out[ok, -1] - ref) - loc[ok]
    e_last = est.locate_diff_mm(x[ok, -1] - ref) - loc[ok]
    # ... by a margin (held-out test split: 1.00 vs 1.36 mm at t+10, docs/models.md)
    assert np.mean(np.abs(e_pred)) < 0.9 * np.mean(np.abs(e_last))
    # the record says what the weights were trained under: the lab loop, the default finger
    rec = meta["config"]["trained_on"]
    assert rec["delay_profile"] == "lab" and rec["finger"]["membrane"] == "shear"
