"""strawpush: tactile-predictive control of robot pushing, in MuJoCo and on the real robot.

Importing the package is cheap: it registers the Gymnasium environment ``strawpush/StemPush-v0``
by entry-point string, and nothing heavy (torch, hardware SDKs, dm_control) is imported until used.
On Linux it defaults ``MUJOCO_GL`` to ``egl`` (offscreen OpenGL without a display) unless it is
set already (:mod:`strawpush.core.gl`).
"""

from __future__ import annotations

from strawpush.core.gl import prefer_headless_gl

prefer_headless_gl()  # before anything imports mujoco, which reads MUJOCO_GL once

__version__ = "0.1.0"

ENV_ID = "strawpush/StemPush-v0"
#: The env's time limit [steps] (Gymnasium's TimeLimit, ``truncated``).
ENV_MAX_STEPS = 900


def _register() -> None:
    import gymnasium  # registration only; importing strawpush must stay cheap

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID, entry_point="strawpush.task.env:StemPushEnv", max_episode_steps=ENV_MAX_STEPS
        )


_register()

__all__ = ["ENV_ID", "ENV_MAX_STEPS", "__version__"]
