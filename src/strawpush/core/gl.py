"""Offscreen OpenGL without a display, chosen so that a broken driver never takes the process down.

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when ``mujoco`` is first imported. Without a
display the default (GLFW) cannot make a context, and a failed GLFW or EGL initialisation may
abort the process (SIGABRT) instead of raising, the second time if not the first. So:

- :func:`prefer_headless_gl` sets ``MUJOCO_GL=egl`` on Linux unless the caller chose a backend
  (``import strawpush`` and the CLI call it, before anything imports ``mujoco``);
- :func:`offscreen_gl_error` tries one offscreen render in a child process, once per backend, and
  returns why it failed (``None`` where it works); :func:`require_offscreen_gl` turns that into
  a one-line :class:`~strawpush.core.errors.ConfigError`, so nothing in this process ever touches
  a context that cannot be made;
- :func:`choose_offscreen_gl` (the test session's start) probes ``egl`` then ``osmesa`` when no
  backend is set and keeps the first that renders.

Debian packages: ``libegl1 libgl1-mesa-dri`` (EGL on Mesa llvmpipe, CPU) or ``libosmesa6``.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys

from strawpush.core.errors import ConfigError

__all__ = [
    "HEADLESS_BACKENDS",
    "choose_offscreen_gl",
    "offscreen_gl_error",
    "prefer_headless_gl",
    "require_offscreen_gl",
]

#: the display-less backends tried, in order, by :func:`choose_offscreen_gl`
HEADLESS_BACKENDS = ("egl", "osmesa")
_PROBE = (
    "import mujoco\n"
    'm = mujoco.MjModel.from_xml_string(\'<mujoco><worldbody><geom size="0.1"/></worldbody>'
    "</mujoco>')\n"
    "r = mujoco.Renderer(m, 16, 16)\n"
    "r.update_scene(mujoco.MjData(m))\n"
    "assert r.render().shape == (16, 16, 3)\n"
)
_PROBE_TIMEOUT_S = 120.0


_defaulted: str | None = None  # the value prefer_headless_gl set, not the caller


def prefer_headless_gl() -> None:
    """Default ``MUJOCO_GL`` to ``egl`` on Linux (the caller's own choice is kept).

    Must run before ``mujoco`` is imported to take effect; elsewhere (macOS, Windows) MuJoCo's own
    default is kept, since ``egl`` is not a backend there.
    """
    global _defaulted
    if sys.platform.startswith("linux") and not os.environ.get("MUJOCO_GL"):
        os.environ["MUJOCO_GL"] = _defaulted = "egl"


@functools.cache
def _probe(backend: str) -> str | None:
    env = dict(os.environ, MUJOCO_GL=backend)
    try:
        r = subprocess.run(
            [sys.executable, "-c", _PROBE],
            env=env,
            capture_output=True,
            text=True,
            timeout=_PROBE_TIMEOUT_S,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return f"MUJOCO_GL={backend or '(unset)'}: a render hung for {_PROBE_TIMEOUT_S} s"
    if r.returncode == 0:
        return None
    lines = [ln.strip() for ln in r.stderr.splitlines() if ln.strip()]
    why = lines[-1] if lines else f"exit status {r.returncode}"
    if r.returncode < 0:
        why = f"killed by signal {-r.returncode}" + (f" ({why})" if lines else "")
    return f"MUJOCO_GL={backend or '(unset)'}: {why}"


def offscreen_gl_error() -> str | None:
    """Why no offscreen OpenGL context can be made with this process's ``MUJOCO_GL`` (one line),
    or ``None`` where one can. Probed once per backend, in a child process."""
    return _probe(os.environ.get("MUJOCO_GL", "").strip().lower())


def require_offscreen_gl(what: str) -> None:
    """Raise a one-line :class:`ConfigError` naming ``what`` needed OpenGL and how to get it."""
    err = offscreen_gl_error()
    if err is not None:
        raise ConfigError(
            f"{what} needs an offscreen OpenGL context and none could be made ({err}); set "
            "MUJOCO_GL=egl (Debian: apt-get install libegl1 libgl1-mesa-dri) or MUJOCO_GL=osmesa "
            "(libosmesa6)"
        )


def choose_offscreen_gl() -> str | None:
    """Keep the caller's ``MUJOCO_GL``; without one, set the first of :data:`HEADLESS_BACKENDS`
    that renders. Returns why none works, or ``None``. Call it before ``mujoco`` is imported."""
    if os.environ.get("MUJOCO_GL", _defaulted) != _defaulted:
        return offscreen_gl_error()
    errors = []
    for backend in HEADLESS_BACKENDS:
        err = _probe(backend)
        if err is None:
            os.environ["MUJOCO_GL"] = backend
            return None
        errors.append(err)
    os.environ["MUJOCO_GL"] = HEADLESS_BACKENDS[0]
    return "; ".join(errors)
