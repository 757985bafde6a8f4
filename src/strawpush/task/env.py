"""Gymnasium environment ``strawpush/StemPush-v0``.

Observation: ``{"tactile": (64, 64, 3) uint8, "ee_pose": (6,) float64}`` - what the real robot
sees. Action: a residual wrist rotation rate about the contact line [rad/s], shape (1,), added to
the reference push. ``info["stem_location_mm"]`` is the ground truth (None without contact).
One step is one 60 Hz tactile frame; the episode terminates when the
reference push is complete, when the stem is lost, or when the physics goes unstable (then
``info["failed"]`` says why). Reward: ``-|s - s_ref| / L``, the ground-truth stem displacement
along the cone axis normalised by the finger length; its terms are in ``info``. The reward and
the lost stem are :mod:`strawpush.task.outcome`'s, which a dataset episode stores too.

``reset(options=...)`` takes the keys of :class:`strawpush.task.push.TaskOptions` and ``delay``
(a profile name, ``"lab,compute_frames=4"``, a dict of
:class:`~strawpush.core.delays.DelayConfig` fields or a DelayConfig: the loop's sensing latency,
compute delay on the action and actuation lag, docs/delays.md; default ``ideal``, or the
constructor's ``options["delay"]``). Unless
``contact_offset`` is given, the initial contact is drawn uniformly within +-1.5 mm of the zone's
nominal location from ``self.np_random`` (so the initial state is randomised under the seed).
The finger is TaskOptions' (the shear membrane with the dense dots); ``options={"finger":
{"membrane": "pins", "dots": "pins"}}`` (constructor or reset) gives the old one.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from strawpush.core.config import check_number
from strawpush.core.delays import delay_from
from strawpush.core.errors import ConfigError, PhysicsError
from strawpush.robots.base import check_vector
from strawpush.sim.camera import camera_from
from strawpush.task.outcome import LostStem, frame_reward
from strawpush.task.push import PushTask, StepResult, TaskOptions

__all__ = ["StemPushEnv"]


class StemPushEnv(gym.Env):
    """Push a hanging strawberry stem with the tactile finger; keep it from sliding."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 60}  # noqa: RUF012 (gymnasium API)

    def __init__(
        self,
        render_mode: str | None = None,
        max_rate: float = 1.0,
        options: dict[str, Any] | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        rate = check_number("max_rate", max_rate, 0.0, unit="rad/s", lo_open=True)
        self.render_mode = render_mode
        self.max_rate = rate
        opts = dict(options) if isinstance(options, dict) else options  # else: from_dict refuses
        loop = opts if isinstance(opts, dict) else {}
        self.default_delay = delay_from(loop.pop("delay", None))
        self.default_camera = camera_from(loop.pop("camera", None))
        self.default_options = TaskOptions.from_dict(opts)
        self.observation_space = spaces.Dict(
            {
                "tactile": spaces.Box(0, 255, shape=(64, 64, 3), dtype=np.uint8),
                "ee_pose": spaces.Box(-np.inf, np.inf, shape=(6,), dtype=np.float64),
            }
        )
        self.action_space = spaces.Box(-self.max_rate, self.max_rate, shape=(1,), dtype=np.float32)
        self.task: PushTask | None = None
        self._last: StepResult | None = None
        self._lost = LostStem()

    # --- gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options is not None and not isinstance(options, dict):
            raise ConfigError(
                f"options must be a dict of TaskOptions keys (zone, trajectory, ...), got "
                f"{type(options).__name__}: {options!r}",
                param="options",
            )
        super().reset(seed=seed)
        opts = dict(options or {})
        delay = delay_from(opts.pop("delay")) if "delay" in opts else self.default_delay
        camera = camera_from(opts.pop("camera")) if "camera" in opts else self.default_camera
        if "contact_offset" not in opts:
            opts["contact_offset"] = float(self.np_random.uniform(-0.0015, 0.0015))
        if "seed" not in opts:
            opts["seed"] = int(self.np_random.integers(0, 2**31 - 1))
        task_opts = TaskOptions.from_dict(opts, base=self.default_options)
        self.task = PushTask(task_opts, delay=delay, camera=camera)
        self._lost = LostStem()
        self._last = self.task.observe()
        return self._obs(self._last), self._info(self._last)

    def step(self, action):
        if self.task is None:
            raise ConfigError("call reset() before step()")
        a = check_vector("action", action, (1,))  # one real finite rate [rad/s]
        rate = float(np.clip(a[0], -self.max_rate, self.max_rate))
        try:
            res = self.task.step(rate)
        except PhysicsError as e:
            assert self._last is not None
            info = self._info(self._last)
            info["failed"] = f"physics unstable: {e}"
            return self._obs(self._last), 0.0, True, False, info
        self._last = res
        lost = self._lost.update(res.contact.in_contact)
        info = self._info(res)
        info["action_clipped"] = bool(rate != a[0])
        terminated = res.done or lost
        if lost:
            info["lost"] = True
        return self._obs(res), float(info["reward_displacement"]), bool(terminated), False, info

    def render(self):
        """``rgb_array``: the newest tactile image in RGB order, as Gymnasium's renderers and
        video recorders expect (the observation's ``tactile`` stays BGR, the dataset's order)."""
        if self.render_mode == "rgb_array" and self._last is not None:
            return np.ascontiguousarray(self._last.image[..., ::-1])
        return None

    # --- helpers ------------------------------------------------------------------------------
    def _obs(self, r: StepResult) -> dict[str, np.ndarray]:
        return {"tactile": r.image.copy(), "ee_pose": r.ee_pose.astype(np.float64).copy()}

    def _info(self, r: StepResult) -> dict[str, Any]:
        assert self.task is not None
        c = r.contact
        ref = self.task.reference_location_mm
        # No contact: location and displacement are None (not NaN, so infos compare equal).
        loc = float(c.location_mm) if c.in_contact else None
        disp = (loc - ref) if loc is not None else None
        reward = frame_reward(c.in_contact, c.location_mm, ref, self.task.finger_length_mm)
        return {
            "stem_location_mm": loc,
            "reference_location_mm": ref,
            "displacement_mm": disp,
            "zone": c.zone,
            "contact_force": c.force,
            "in_contact": c.in_contact,
            "other_plant_force": c.other_force,
            "reward_displacement": reward,
            "time": self.task.physics.time,
            "step": self.task.k,
        }
