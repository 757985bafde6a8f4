"""Offscreen OpenGL that cannot be made is a clear error, never a dead process.

Each case runs in a child process with ``MUJOCO_GL=glfw`` and no display: MuJoCo's GLFW backend
cannot make a context there, and before the probe the second try aborted the whole process.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from strawpush.core import gl


def _no_display_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = "glfw"
    return env


def _run(args: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        args, env=_no_display_env(), capture_output=True, text=True, timeout=300, check=False
    )


def test_a_backend_that_cannot_render_raises_every_time_and_the_process_lives():
    code = (
        "from strawpush.core.errors import ConfigError\n"
        "from strawpush.sim.render_offscreen import OffscreenTactileRenderer\n"
        "for _ in range(3):\n"
        "    try:\n"
        "        OffscreenTactileRenderer()\n"
        "    except ConfigError as e:\n"
        "        msg = str(e)\n"
        "    else:\n"
        "        raise SystemExit('rendered without a display')\n"
        "print(msg)\n"
    )
    r = _run([sys.executable, "-c", code])
    assert r.returncode == 0, r.stderr[-2000:]
    msg = r.stdout.strip()
    assert "needs an offscreen OpenGL context" in msg and "MUJOCO_GL=glfw" in msg
    assert "MUJOCO_GL=egl" in msg and "analytic" in msg  # says what works instead
    assert "\n" not in msg


def test_snapshot_without_gl_is_one_line_and_exit_2(tmp_path):
    out = tmp_path / "scene.png"
    r = _run([sys.executable, "-m", "strawpush.cli", "snapshot", "--out", str(out)])
    assert r.returncode == 2, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("strawpush snapshot: error:"), r.stderr
    assert "Traceback" not in r.stderr and not out.exists()


def test_the_callers_backend_is_kept_and_the_default_is_egl(monkeypatch):
    monkeypatch.setattr(gl, "_defaulted", None)
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    gl.prefer_headless_gl()
    assert os.environ["MUJOCO_GL"] == "osmesa"
    monkeypatch.delenv("MUJOCO_GL")
    gl.prefer_headless_gl()
    assert os.environ.get("MUJOCO_GL", "") == ("egl" if sys.platform.startswith("linux") else "")


def test_the_probe_names_the_backend_and_is_asked_once(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "not-a-backend")
    gl._probe.cache_clear()
    err = gl.offscreen_gl_error()
    assert err is not None and err.startswith("MUJOCO_GL=not-a-backend:")
    assert "invalid value" in err  # MuJoCo's own words, from the child's last line
    assert gl.offscreen_gl_error() is err  # cached: one child process per backend
    with pytest.raises(gl.ConfigError, match="needs an offscreen OpenGL context"):
        gl.require_offscreen_gl("this test")
    gl._probe.cache_clear()
