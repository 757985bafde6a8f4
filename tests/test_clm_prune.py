"""Removing the CLM's never-active units keeps every reading on the data they were found on."""

import numpy as np
import torch

from strawpush.models.checkpoints import CHECKPOINT_FORMAT, CHECKPOINT_VERSION, load_model
from strawpush.models.clm import CLMNet, dataset_differences, export_pruned, prune_dead_units
from strawpush.models.tasks import CLMConfig


def _net(seed=0):
    torch.manual_seed(seed)
    net = CLMNet(hidden=(64, 16)).eval()
    with torch.no_grad():  # kill some units for sure: a large negative bias
        net.head[1].bias[:20] = -1e3
        net.head[3].bias[:4] = -1e3
    return net


def test_pruned_clm_gives_the_same_readings_with_fewer_units():
    net = _net()
    g = torch.Generator().manual_seed(1)
    batches = [torch.rand(16, 3, 64, 64, generator=g) * 0.4 - 0.2 for _ in range(4)]
    pruned, info = prune_dead_units(net, batches)
    assert info["hidden_before"] == [64, 16]
    h1, h2 = info["hidden_after"]
    assert h1 <= 44 and h2 <= 12  # the forced-dead units went, maybe more
    assert info["samples"] == 64
    x = torch.cat(batches)
    with torch.no_grad():
        np.testing.assert_allclose(
            pruned.to_mm(pruned(x)).numpy(), net.to_mm(net(x)).numpy(), atol=1e-4, rtol=0
        )
    assert info["max_abs_diff_mm"] < 1e-4
    lin = [m for m in pruned.head if isinstance(m, torch.nn.Linear)]
    assert [m.out_features for m in lin] == [h1, h2, 1]


def test_export_pruned_writes_a_loadable_smaller_checkpoint(tmp_path):
    from synthetic_data import NO_CONDITIONS, make_clm

    data = make_clm(tmp_path / "clm").root
    net = _net()
    cfg = {**CLMConfig().to_dict(), "hidden": [64, 16], "trained_on": NO_CONDITIONS}
    src = tmp_path / "full.pt"
    torch.save(
        {
            "format": CHECKPOINT_FORMAT,
            "format_version": CHECKPOINT_VERSION,
            "model": "clm",
            "config": cfg,
            "state_dict": net.state_dict(),
        },
        src,
    )
    info = export_pruned(src, [data], tmp_path / "pruned.pt", half=False)
    small, _, _, small_cfg = load_model("clm", tmp_path / "pruned.pt")
    assert small_cfg["hidden"] == info["hidden_after"] and info["hidden_after"][0] < 64
    assert info["bytes"] < src.stat().st_size
    x = torch.cat(list(dataset_differences([data])))
    assert len(x) == info["samples"] == 50
    with torch.no_grad():
        np.testing.assert_allclose(
            small.to_mm(small(x)).numpy(), net.to_mm(net(x)).numpy(), atol=1e-4, rtol=0
        )
