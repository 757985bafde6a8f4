"""Fixtures shared by several test modules (no test module imports another).

Builders of synthetic data and the fake franky module are plain modules beside this file
(``synthetic_data.py``, ``fake_franky.py``); the fixtures built on them are here.
"""

from __future__ import annotations

import shutil
import sys

import pytest

# before anything imports mujoco (which reads MUJOCO_GL once): the session sets its own
# offscreen OpenGL backend, probed in a child process, so a broken driver skips the offscreen
# tests instead of aborting the run
from strawpush.core.gl import choose_offscreen_gl

choose_offscreen_gl()  # a missing or broken GL: the offscreen tests skip, saying why

from fake_franky import make_fake_franky  # noqa: E402
from strawpush.data import Dataset  # noqa: E402
from synthetic_data import make_push  # noqa: E402


@pytest.fixture(scope="session")
def _push_template(tmp_path_factory):
    return make_push(tmp_path_factory.mktemp("template") / "push").root


@pytest.fixture
def push_ds(tmp_path, _push_template):
    """A fresh copy of the default synthetic push set (built once: stats take a while)."""
    shutil.copytree(_push_template, tmp_path / "push")
    return Dataset.open(tmp_path / "push")


@pytest.fixture
def fake(monkeypatch):
    mod = make_fake_franky()
    monkeypatch.setitem(sys.modules, "franky", mod)
    return mod
