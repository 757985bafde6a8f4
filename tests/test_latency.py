"""`strawpush latency` runs with random weights and prints a median."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("torch")

from strawpush.cli import main


def _latency(tmp_path, variants):
    """`strawpush latency` with random weights, 3 repeats: (exit code, JSON path)."""
    out = tmp_path / "lat.json"
    args = ["latency", "--tfm", "random", "--clm", "random", "--repeats", "3", "--warmup", "1"]
    return main([*args, "--variants", variants, "--json", str(out)]), out


def test_latency_runs_with_random_weights(tmp_path, capsys):
    rc, out = _latency(tmp_path, "plain,onnxruntime")
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "median ms" in text and "random initialisation" in text
    res = json.loads(out.read_text())
    assert res["threads"] == 1
    assert res["variants"]["plain"]["median_ms"] > 0
    assert res["variants"]["onnxruntime"]["median_ms"] > 0
    assert res["tfm_only"]["median_ms"] > 0 and res["clm_only"]["median_ms"] > 0
    assert "best_median_ms" in res and "meets_target" in res


def test_latency_unknown_variant_is_a_usage_error(capsys):
    rc = main(["latency", "--tfm", "random", "--clm", "random", "--variants", "warp9"])
    assert rc == 2
    assert "unknown variant" in capsys.readouterr().err


def test_latency_online_variants_time_the_controller_paths(tmp_path, capsys):
    """What d-FPC runs, on a simulated push (random weights)."""
    rc, out = _latency(tmp_path, "online_onnxruntime,controller_onnxruntime")
    assert rc == 0, capsys.readouterr().out
    res = json.loads(out.read_text())
    for v in ("online_onnxruntime", "controller_onnxruntime"):
        assert res["variants"][v]["median_ms"] > 0, res["variants"][v]
    # the default gains in the lab loop (D = 4): kp, kd on t+5..t+9, and de_5 needs e_4
    assert res["controller_read_steps"] == [4, 5, 6, 7, 8, 9]


def test_latency_times_the_location_predictor_beside_the_tfm_step(tmp_path, capsys):
    """The location predictor's d-FPC step (CLM + numpy predictor), its numpy part alone and
    its exported graph are timed and printed; the TFM step's best and target leave them out."""
    rc, out = _latency(tmp_path, "location,location_onnxruntime,plain")
    text = capsys.readouterr().out
    assert rc == 0, text
    res = json.loads(out.read_text())
    for v in ("location", "location_onnxruntime"):
        assert res["variants"][v]["median_ms"] > 0, res["variants"][v]
        assert any(line.split()[:1] == [v] for line in text.splitlines()), text
    assert 0 < res["locpred_only"]["median_ms"] < res["variants"]["location"]["median_ms"]
    assert "locpred_only" in text and res["locpred_context"] == 5
    assert res["locpred"] == "locpred_default.pt" and res["locpred_parameters"] > 1000
    assert res["best"] == "plain"  # the location rows, faster, are another predictor's
    rc, out = _latency(tmp_path, "plain")
    assert rc == 0 and "locpred" not in json.loads(out.read_text())  # not loaded unasked


def test_steal_fraction_is_the_eighth_field_share():
    from strawpush.bench.latency_report import steal_fraction

    before = [100, 0, 50, 800, 0, 0, 0, 50, 0, 0]
    after = [160, 0, 70, 880, 0, 0, 0, 90, 0, 0]  # +60 user +20 system +80 idle +40 steal
    assert steal_fraction(before, after) == pytest.approx(40 / 200)
    assert steal_fraction(None, after) is None
    assert steal_fraction(before, before) is None  # no time passed
