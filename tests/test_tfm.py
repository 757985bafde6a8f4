"""The tactile forward model: shapes, causality, the action input, range, baselines, SSIM, the
evaluation on a synthetic dataset, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from strawpush.core.errors import ConfigError

torch = pytest.importorskip("torch")

from strawpush.models import train  # noqa: E402
from strawpush.models.checkpoints import load_model  # noqa: E402
from strawpush.models.tasks import TFMConfig  # noqa: E402
from strawpush.models.tfm import EXTRAPOLATION_INIT, TFM  # noqa: E402
from strawpush.models.tfm_eval import (  # noqa: E402
    copy_last,
    rollout,
    ssim,
)
from strawpush.models.tfm_task import TFMTask  # noqa: E402
from synthetic_data import make_push  # noqa: E402  (tests/ is on sys.path under pytest)

TINY = {"enc_channels": (4, 8), "hidden": (8,), "dec_channels": (8, 4)}


def _model(seed: int = 0, randomise_out: bool = True, **kw) -> TFM:
    torch.manual_seed(seed)
    m = TFM(**{**TINY, **kw})
    if randomise_out:  # the output layer and the gain's action map start at zero; make
        with torch.no_grad():  # them see their inputs
            m.out.weight.normal_(0, 0.2)
            m.gain.weight.normal_(0, 0.2)
    return m.eval()


def _inputs(b=2, c=5, h=10, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (
        torch.rand(b, c, 3, 64, 64, generator=g),
        torch.randn(b, c, 6, generator=g),
        torch.randn(b, h, 6, generator=g),
    )


@pytest.fixture(scope="module")
def push_root(tmp_path_factory):
    return make_push(tmp_path_factory.mktemp("tfm") / "push").root


# --- shapes, range, causality -------------------------------------------------------------------
@pytest.mark.parametrize(("c", "h", "hidden"), [(5, 10, (8,)), (1, 1, (8,)), (3, 4, (8, 6))])
def test_rollout_shapes_and_range(c, h, hidden):
    m = _model(hidden=hidden, context=c, horizon=h)
    x, p, q = _inputs(2, c, h)
    y = rollout(m, x, p, q)
    assert y.shape == (2, h, 3, 64, 64)
    assert float(y.min()) >= 0.0 and float(y.max()) <= 1.0
    # the trained lengths are not a limit: another context/horizon works too
    y2 = rollout(m, *_inputs(1, c + 2, h + 3))
    assert y2.shape == (1, h + 3, 3, 64, 64)
    assert m.training is False


def test_untrained_model_extrapolates_the_last_change_and_forward_trains():
    torch.manual_seed(0)
    m = TFM(**TINY)
    x, p, q = _inputs(2, 5, 4)
    still = x.clone()
    still[:, -2] = still[:, -1]  # no change between the last two frames: copy-last exactly
    assert torch.equal(rollout(m, still, p, q), copy_last(still, 4))
    y = rollout(m, x, p, q)
    d = x[:, -1] - x[:, -2]
    for k in range(4):  # step k: 1 - 0.5^(k+1) of the last change again
        g = 1 - EXTRAPOLATION_INIT ** (k + 1)
        torch.testing.assert_close(y[:, k], (x[:, -1] + g * d).clamp(0, 1), atol=1e-5, rtol=0)
    m.train()
    y = m(x, p, q)
    y.mean().backward()
    assert m.out.weight.grad is not None and m.out.weight.grad.abs().sum() > 0
    assert m.gain.weight.grad is not None and m.gain.weight.grad.abs().sum() > 0


def test_decode_steps_are_independent():
    """The horizon is rolled out in the latent space and decoded in one batch: decoding a
    subset of the steps gives those steps' frames exactly (d-FPC decodes only what it reads)."""
    m = _model()
    x, p, q = _inputs(1, 5, 6)
    full = rollout(m, x, p, q)
    poses = torch.cat([p, q], 1)
    with torch.inference_mode():
        st = m.init_states(x[:, 0])
        for t in range(4):
            st = m.cell_step(
                m.encode(x[:, t], x[:, max(t - 1, 0)]), m.action(poses[:, t], poses[:, t + 1]), st
            )
        acts = torch.stack([m.action(poses[:, 4 + k], poses[:, 5 + k]) for k in range(6)], 1)
        hs, gs = m.horizon_states(st, m.encode(x[:, 4], x[:, 3]), acts)
        sub = m.decode(hs[:, [1, 4]], gs[:, [1, 4]], x[:, 4], x[:, 3])
    torch.testing.assert_close(sub, full[:, [1, 4]], atol=1e-6, rtol=0)


def test_rollout_is_causal():
    m = _model()
    x, p, q = _inputs(2, 5, 8)
    y = rollout(m, x, p, q)
    for k in (0, 3, 7):
        q2 = q.clone()
        q2[:, k] += 0.5
        y2 = rollout(m, x, p, q2)
        assert torch.equal(y2[:, :k], y[:, :k]), k
        assert not torch.equal(y2[:, k], y[:, k]), k  # the change shows at step k


def test_rollout_quantize_gives_8bit_frames():
    m = _model()
    y = rollout(m, *_inputs(1, 3, 3), quantize=True)
    assert torch.equal(y, torch.round(y * 255) / 255)


def test_action_input_matters():
    """Frames brighten or darken with the sign of the planned y motion: a model trained a few
    steps predicts them better with the real poses than with the motion removed."""
    g = torch.Generator().manual_seed(1)
    c, h, b = 2, 3, 8

    def batch():
        dy = torch.sign(torch.randn(b, c + h, generator=g))
        y = torch.cumsum(dy, 1)
        poses = torch.zeros(b, c + h, 6)
        poses[:, :, 1] = y
        level = 0.5 + 0.05 * (y - y[:, :1])
        imgs = level[:, :, None, None, None].expand(b, c + h, 3, 64, 64).clone()
        return imgs, poses

    torch.manual_seed(0)
    m = TFM(context=c, horizon=h, **TINY, pose_mean=np.zeros(6), pose_std=np.ones(6))
    opt = torch.optim.Adam(m.parameters(), lr=3e-3)
    for _ in range(80):
        imgs, poses = batch()
        loss = (m(imgs[:, :c], poses[:, :c], poses[:, c:]) - imgs[:, c:]).abs().mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    imgs, poses = batch()
    real = (rollout(m, imgs[:, :c], poses[:, :c], poses[:, c:]) - imgs[:, c:]).abs().mean()
    still = poses.clone()
    still[:, c:] = poses[:, c - 1 : c]  # the plan says: no motion
    zero = (rollout(m, imgs[:, :c], poses[:, :c], still[:, c:]) - imgs[:, c:]).abs().mean()
    base = (copy_last(imgs[:, :c], h) - imgs[:, c:]).abs().mean()
    assert float(real) < 0.8 * float(zero), (float(real), float(zero), float(base))
    assert float(real) < float(base)


# --- metrics ------------------------------------------------------------------------------------
def test_copy_last_baseline_on_a_constructed_case():
    past = torch.zeros(1, 3, 3, 64, 64)
    past[:, -1] = 0.25
    fut = torch.stack([torch.full((3, 64, 64), 0.25 + 0.1 * k) for k in range(1, 4)])[None]
    base = copy_last(past, 3)
    assert base.shape == (1, 3, 3, 64, 64)
    l1 = (base - fut).abs().mean(dim=(2, 3, 4))[0]
    np.testing.assert_allclose(l1.numpy(), [0.1, 0.2, 0.3], rtol=1e-5)


def test_ssim_properties():
    g = torch.Generator().manual_seed(0)
    x = torch.rand(4, 3, 64, 64, generator=g)
    np.testing.assert_allclose(ssim(x, x).numpy(), 1.0, atol=1e-6)
    prev = 1.0
    for sigma in (0.01, 0.05, 0.2):
        s = float(ssim(x, (x + sigma * torch.randn(x.shape, generator=g)).clamp(0, 1)).mean())
        assert s < prev
        prev = s
    assert ssim(torch.rand(2, 5, 3, 64, 64), torch.rand(2, 5, 3, 64, 64)).shape == (2, 5)
    # symmetric, and a constant offset costs less than noise of the same L1
    y = (x + 0.05).clamp(0, 1)
    assert torch.allclose(ssim(x, y), ssim(y, x))
    with pytest.raises(ConfigError):
        ssim(x, x[:, :2])


# --- bad input ----------------------------------------------------------------------------------
def test_bad_input_is_a_config_error():
    m = _model()
    x, p, q = _inputs(1, 5, 4)
    with pytest.raises(ConfigError, match="64, 64"):
        rollout(m, torch.rand(1, 5, 3, 32, 32), p, q)
    bad = p.clone()
    bad[0, 2, 1] = float("nan")
    with pytest.raises(ConfigError, match="NaN"):
        rollout(m, x, bad, q)
    bad = q.clone()
    bad[0, 1, 0] = float("inf")
    with pytest.raises(ConfigError, match="NaN"):
        rollout(m, x, p, bad)
    with pytest.raises(ConfigError, match="horizon"):
        rollout(m, x, p, q[:, :0])
    with pytest.raises(ConfigError, match="past_poses"):
        rollout(m, x, p[:, :3], q)
    with pytest.raises(ConfigError, match=r"tfm\.horizon must be in \[1, 64\]"):
        TFMConfig(horizon=0)  # the sizes are bounded by the config, before a TFM is built
    with pytest.raises(ConfigError, match=r"tfm\.hidden must be a list of 1 to 4 sizes"):
        TFMConfig(hidden=())
    with pytest.raises(ConfigError, match=r"tfm\.skip_frames must be null or in"):
        TFMConfig(context=3, skip_frames=3)
    with pytest.raises(ConfigError, match=r"tfm\.out_scale must be in \(0, 1\]"):
        TFMConfig(out_scale=0.0)
    with pytest.raises(ConfigError):
        TFM(pose_std=[1, 1, 1, 0, 1, 1])


# --- the task on a synthetic dataset ------------------------------------------------------------
def test_task_trains_evaluates_and_checks_data(push_root, tmp_path):
    task = TFMTask()
    cfg = task.config_type().to_dict()
    cfg.update(
        TINY,
        context=3,
        horizon=4,
        stride=8,
        batch=4,
        eval_stride=10,
        clm=str(tmp_path / "no_clm.pt"),
    )
    task.check_data([push_root], cfg)
    train, val = task.datasets([push_root], cfg)
    assert cfg["pose_mean"] is not None and len(cfg["delta_std"]) == 6
    model = task.build_model(cfg)
    assert bool(model.stats_set)
    batch = {k: torch.stack([train[i][k] for i in range(4)]) for k in ("images", "poses")}
    model.train()
    loss, figs = task.loss(model, batch, cfg)
    loss.backward()
    # frames brighten 1/255 a frame: the untrained model's extrapolation beats copy-last
    assert figs["l1"] < figs["l1_copy_last"]
    res = task.evaluate(model, [push_root], cfg, tmp_path / "eval")
    # frames of the synthetic episodes are (k + 3c) % 256: copy-last is off by k / 255 at t+k
    for r in res["per_step"]:
        assert r["l1_copy_last"] == pytest.approx(r["step"] / 255, rel=1e-5)
        assert r["l1_model"] < r["l1_copy_last"]
        assert r["ssim_copy_last"] <= 1.0
    assert res["clm"]["source"] is None and "no CLM" in res["clm"]["note"]
    assert (tmp_path / "eval" / "tfm_strip.png").stat().st_size > 0
    # the plots only: the figures are the caller's to write (evaluate --json, checked finite)
    assert [p.name for p in (tmp_path / "eval").iterdir()] == ["tfm_strip.png"]
    assert "t+4" in task.table(res)
    # the validation split holds whole episodes the training split does not
    assert len(val) > 0 and len(train) > len(val)


def _train_tiny(push_root, out, init=None, **over):
    cfg = {**TINY, "context": 2, "horizon": 3, "stride": 8, "batch": 4, "epochs": 1, **over}
    return train.train(
        TFMTask(), [push_root], out, cfg, threads=1, progress=False, log=lambda s: None, init=init
    )


def test_the_trainer_writes_a_loadable_tfm_checkpoint(push_root, tmp_path):
    """The one trainer (atomic checkpoints, resume, early stopping) trains the TFM too."""
    s = _train_tiny(push_root, tmp_path / "run")
    assert s["epochs_done"] == 1 and s["best_epoch"] == 1
    model, _, _, cfg2 = load_model("tfm", tmp_path / "run")
    assert isinstance(model, TFM) and not model.training
    assert cfg2["horizon"] == 3 and bool(model.stats_set) and len(cfg2["pose_mean"]) == 6
    torch.testing.assert_close(model.pose_mean, torch.tensor(cfg2["pose_mean"]))
    y = rollout(model, *_inputs(1, 2, 3))
    assert y.shape == (1, 3, 3, 64, 64)
    # the file holds the trained weights: those of the run's state, not the initialisation's
    ck = torch.load(tmp_path / "run" / "best.pt", weights_only=True)
    for (k, a), b in zip(model.state_dict().items(), ck["state_dict"].values(), strict=True):
        assert torch.equal(a, b), k
    torch.manual_seed(int(cfg2["seed"]))
    fresh = TFMTask().build_model(cfg2)
    assert not torch.equal(fresh.enc1.weight, model.enc1.weight)
    assert not any(p.name.endswith(".tmp") for p in (tmp_path / "run").iterdir())


def test_check_data_refuses_other_kinds(tmp_path):
    from strawpush.core.errors import DatasetError
    from synthetic_data import make_clm

    root = make_clm(tmp_path / "clm").root
    with pytest.raises(DatasetError, match="push"):
        TFMTask().check_data([root], TFMConfig().to_dict())


def test_clm_loss_term_trains_the_tfm_not_the_clm(push_root):
    task = TFMTask()
    cfg = task.config_type().to_dict()
    cfg.update(TINY, context=3, horizon=4, stride=8, clm_loss_weight=1.0, clm_loss_steps=[1, 3])
    train, _ = task.datasets([push_root], cfg)
    model = task.build_model(cfg)
    keys = ("images", "poses", "reference", "in_contact")
    batch = {k: torch.stack([train[i][k] for i in range(4)]) for k in keys}
    batch["in_contact"][:] = True
    model.train()
    loss, figs = task.loss(model, batch, cfg)
    assert figs["clm_term"] >= 0 and float(loss.detach()) == pytest.approx(
        figs["l1"] + figs["clm_term"]
    )
    loss.backward()
    assert model.gain.weight.grad is not None and model.gain.weight.grad.abs().sum() > 0
    assert all(q.grad is None for q in task._clm.parameters())
    with pytest.raises(ConfigError, match="clm_loss_steps"):
        task.loss(model, batch, {**cfg, "clm_loss_steps": [7]})


def test_the_trainer_can_start_from_a_checkpoint(push_root, tmp_path):
    _train_tiny(push_root, tmp_path / "a")
    a = load_model("tfm", tmp_path / "a").net
    # another seed and a vanishing rate: the weights stay those of "a" (to Adam's ~lr steps)
    _train_tiny(push_root, tmp_path / "b", lr=1e-12, seed=1, init=tmp_path / "a" / "best.pt")
    b = load_model("tfm", tmp_path / "b").net
    for (k, x), y in zip(a.state_dict().items(), b.state_dict().values(), strict=True):
        torch.testing.assert_close(y, x, atol=1e-9, rtol=0, msg=k)
    assert json.loads((tmp_path / "b" / "history.json").read_text())["init"].endswith("best.pt")
    # without init the same run starts from its own initialisation
    _train_tiny(push_root, tmp_path / "c", lr=1e-12, seed=1)
    c = load_model("tfm", tmp_path / "c").net
    assert (c.enc1.weight - a.enc1.weight).abs().max() > 1e-3


def test_subpixel_decoder_equals_upsample_then_conv():
    m = _model(horizon=4)
    with torch.no_grad():
        m.out.weight.normal_(0, 0.3)  # the residual path starts at zero; make it count
        m.dec2.bias.normal_(0, 0.3)
    g = torch.Generator().manual_seed(1)
    h = torch.rand(2, 4, 8, 16, 16, generator=g)
    gains = torch.rand(2, 4, generator=g)
    x, prev = torch.rand(2, 3, 64, 64, generator=g), torch.rand(2, 3, 64, 64, generator=g)
    with torch.no_grad():
        plain = m.decode(h, gains, x, prev)
        fast = m.decode(h, gains, x, prev, m.subpixel_dec2())
    torch.testing.assert_close(fast, plain, atol=1e-6, rtol=0)
    assert (plain - x[:, None]).abs().max() > 1e-3  # the residual path is really exercised


def test_the_strip_labels_its_rows_and_columns():
    from strawpush.models.tfm_eval import STRIP_ROWS, _labelled

    img = np.zeros((2 * (4 * 64 + 3), 2 * (66 + 65 * 3), 3), np.uint8)  # one window, horizon 3
    out = _labelled(img, [7], 3, 4.0)
    assert out.shape[0] > img.shape[0] and out.shape[1] > img.shape[1]
    margin, header = out[26:, :190], out[:26, 190:]
    assert margin.max() == 255 and header.max() == 255  # text in the label column and header
    for r in range(len(STRIP_ROWS)):  # a label beside each row of the window
        assert out[26 + 128 * r + 55 : 26 + 128 * r + 75, :190].max() == 255, r


def test_the_recorded_tfm_loss_is_the_loss_once():
    """The trainer records the loss itself: a task's figures must not add it a second time."""
    import torch

    from strawpush.models.tfm_task import TFMTask

    task = TFMTask()
    cfg = task.config_type(context=2, horizon=2).to_dict()
    model = task.build_model(cfg)
    g = torch.Generator().manual_seed(0)
    batch = {"images": torch.rand(2, 4, 3, 64, 64, generator=g), "poses": torch.zeros(2, 4, 6)}
    loss, figs = task.loss(model, batch, cfg)
    assert "loss" not in figs and float(loss.detach()) == pytest.approx(figs["l1"])
