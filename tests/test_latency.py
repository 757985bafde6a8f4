"""`strawpush latency` runs with random weights and prints a median."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("torch")

from strawpush.cli import main


def test_latency_runs_with_random_weights(tmp_path, capsys):
    out = tmp_path / "lat.json"
    rc = main(
        [
            "latency",
            "--tfm",
            "random",
            "--clm",
            "random",
            "--repeats",
            "3",
            "--warmup",
            "1",
            "--variants",
            "plain,inference_mode,channels_last,jit",
            "--json",
            str(out),
        ]
    )
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "median ms" in text and "random initialisation" in text
    res = json.loads(out.read_text())
    assert res["threads"] == 1
    assert res["variants"]["plain"]["median_ms"] > 0
    assert "best_median_ms" in res and "meets_target" in res


def test_latency_unknown_variant_is_a_usage_error(capsys):
    rc = main(["latency", "--tfm", "random", "--clm", "random", "--variants", "warp9"])
    assert rc == 2
    assert "unknown variant" in capsys.readouterr().err
