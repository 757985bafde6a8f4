"""The one door to weights: what a spec means is decided once, and what the benchmark hashes is
what the loaders load."""

from __future__ import annotations

import hashlib
import shutil

import pytest

from strawpush.bench.run import _weights_sha
from strawpush.core.errors import DatasetError
from strawpush.models.checkpoints import read_checkpoint
from strawpush.models.weights import DEFAULT_CLM_WEIGHTS, DEFAULT_TFM_WEIGHTS, weights_path


def test_a_spec_means_one_file(tmp_path):
    assert weights_path("clm", None) == DEFAULT_CLM_WEIGHTS
    assert weights_path("tfm", "") == DEFAULT_TFM_WEIGHTS
    assert weights_path("tfm", tmp_path) == tmp_path / "best.pt"  # a run folder
    assert weights_path("clm", tmp_path / "x.pt") == tmp_path / "x.pt"
    with pytest.raises(ValueError, match="shipped"):
        weights_path("cnn", None)


def test_the_benchmark_hashes_what_the_loader_reads(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    # a folder holding only an exported file: the loader reads best.pt and refuses it, and the
    # benchmark's hash no longer falls back to another file than the one loaded
    shutil.copy(DEFAULT_TFM_WEIGHTS, run / "tfm.pt")
    with pytest.raises(DatasetError, match=r"best\.pt does not exist"):
        read_checkpoint(run, "tfm")
    assert _weights_sha("tfm", str(run)) is None
    shutil.copy(DEFAULT_TFM_WEIGHTS, run / "best.pt")
    assert read_checkpoint(run, "tfm")["model"] == "tfm"
    want = hashlib.sha256((run / "best.pt").read_bytes()).hexdigest()
    got = _weights_sha("tfm", str(run))
    assert got is not None and want.startswith(got[:16])
    assert _weights_sha("tfm", None) == _weights_sha("tfm", str(run))  # the same bytes
