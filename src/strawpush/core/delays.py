"""The delays of a tactile control loop, declared once: sensing, compute, actuation, jitter.

A real loop is not instantaneous. The camera image the controller receives shows the membrane
as it was ``sensing_frames`` frames ago (plus a seeded random 0..``jitter_frames`` per frame);
the action decided from frame ``k`` takes effect at frame ``k + compute_frames`` (or
``ceil(compute time / control period)`` with ``compute_from_timing``); and the robot follows a
Cartesian velocity command through its own dynamics: the motion generator's acceleration limits
(``dynamics_factor`` times the Franka's documented Cartesian limits, as franky's Ruckig
smoothing applies them) and a first-order lag of time constant ``actuation_tau`` (None: none).

:data:`PROFILES` names the built-in profiles: ``ideal`` (all zero: the simulated loop as it was,
bit for bit) and ``lab`` (the best documented estimate of the paper's system; docs/delays.md
gives the source of every number). Every dataset and benchmark records the profile it ran with
(:meth:`DelayConfig.to_dict`). :class:`DelayLine` is the one queue both the sensing buffer
(:mod:`strawpush.robots.delayed`) and the runner's action queue use.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, TypeVar

from strawpush.core.config import Config, profile_spec, setting
from strawpush.core.errors import ConfigError

__all__ = [
    "MAX_DELAY_FRAMES",
    "PAPER_COMPUTE_FRAMES",
    "PROFILES",
    "DelayConfig",
    "DelayLine",
    "delay_from",
    "profile_of",
    "same_loop",
]

#: the longest sensing / compute delay accepted [frames] (d-FPC's horizon is 10 frames); a
#: timing-derived compute delay is capped here too
MAX_DELAY_FRAMES = 10

#: the paper's computation time per step (i7-8700K) as whole 60 Hz frames, ceil(t / (1/60 s)):
#: PD ~19 ms -> 2, d-FPC ~55-60 ms -> 4 (docs/delays.md)
PAPER_COMPUTE_FRAMES: dict[str, int] = {"open_loop": 0, "pd": 2, "dfpc": 4}

_TAU_HINT = "; use None (null) for no lag"
T = TypeVar("T")


@dataclass(frozen=True)
class DelayConfig(Config):
    """One control loop's delays. Frames are tactile frames (1/60 s by default)."""

    SECTION: ClassVar[str] = "delay"

    name: str = setting("custom", doc="the profile's name in tables and metadata")
    sensing_frames: int = setting(
        0, lo=0, hi=MAX_DELAY_FRAMES, doc="frames from the membrane to the controller's image"
    )
    compute_frames: int = setting(
        0, lo=0, hi=MAX_DELAY_FRAMES, doc="frames the controller's decision takes to apply"
    )
    compute_from_timing: bool = setting(
        False,
        doc="derive the compute delay from the controller's measured compute time (ceil(t / "
        "period), per step, at most MAX_DELAY_FRAMES) instead of compute_frames",
    )
    actuation_tau: float | None = setting(
        None,
        lo=0.0,
        lo_open=True,
        hi=0.5,
        unit="s",
        doc="first-order lag of the robot's response to a velocity command; null: no lag",
    )
    dynamics_factor: float | None = setting(
        None,
        lo=0.0,
        lo_open=True,
        hi=1.0,
        doc="motion-generator smoothing: the Franka's Cartesian acceleration limits times this "
        "factor (franky's relative_dynamics_factor); null: no limit",
    )
    jitter_frames: int = setting(0, lo=0, hi=4, doc="extra sensing delay drawn per step, up to")
    seed: int = setting(0, lo=0, doc="seed of the jitter draws")

    def __post_init__(self) -> None:
        try:
            super().__post_init__()
        except ConfigError as e:
            hint = _TAU_HINT if "actuation_tau" in str(e) else ""
            raise ConfigError(f"{e}{hint}", param="delay") from None

    def _check(self) -> None:
        if self.sensing_frames + self.jitter_frames > MAX_DELAY_FRAMES:
            raise ConfigError(
                f"delay.sensing_frames + delay.jitter_frames must be <= {MAX_DELAY_FRAMES}, got "
                f"{self.sensing_frames} + {self.jitter_frames}",
                param="delay",
            )

    @property
    def is_ideal(self) -> bool:
        """No delay at all: the loop of the ``ideal`` profile (:func:`same_loop`)."""
        return _loop_fields(self) == _loop_fields(PROFILES["ideal"])

    @property
    def has_actuation(self) -> bool:
        """Whether the robot's response is modelled (a lag or an acceleration limit)."""
        return self.actuation_tau is not None or self.dynamics_factor is not None

    @property
    def total_frames(self) -> int:
        """Frames from the membrane state to the effect of the action decided on it (the
        fixed part; jitter and a timing-derived compute delay come on top)."""
        return self.sensing_frames + self.compute_frames

    def describe(self) -> str:
        """The delays in words, for messages: ``"sensing 2, compute 2 frames, jitter up to 1
        frame, actuation lag 10 ms, dynamics factor 0.2"``; ``"no delays"`` when ideal."""
        if self.is_ideal:
            return "no delays"
        compute = "compute from timing" if self.compute_from_timing else "compute"
        parts = [f"sensing {self.sensing_frames}, {compute} {self.compute_frames} frames"]
        if self.jitter_frames:
            parts.append(f"jitter up to {self.jitter_frames} frame{'s' * (self.jitter_frames > 1)}")
        if self.actuation_tau is not None:
            parts.append(f"actuation lag {1000.0 * self.actuation_tau:g} ms")
        if self.dynamics_factor is not None:
            parts.append(f"dynamics factor {self.dynamics_factor:g}")
        return ", ".join(parts)

    def compute_delay(self, compute_s: float, period_s: float) -> int:
        """The compute delay of one step [frames]: ``compute_frames``, or with
        ``compute_from_timing`` ``ceil(compute_s / period_s)`` capped at MAX_DELAY_FRAMES."""
        if not self.compute_from_timing:
            return self.compute_frames
        frames = math.ceil(max(0.0, compute_s) / period_s - 1e-9)
        return min(MAX_DELAY_FRAMES, max(0, frames))


class DelayLine(Generic[T]):
    """Values decided at step ``k`` that arrive ``d`` steps later, in order: a value never
    overtakes an earlier one (a ROS topic over TCP delivers in order, so a late one holds back
    those behind it: the arrival step is ``max(k + d, previous arrival)``); when several arrive
    at one step only the newest is current (a queue of one), and before the first arrival the
    ``initial`` value is.

    ``put(k, value, d)`` (returns the arrival step) then ``get(k)``: with ``d == 0`` the value
    is current at once. ``horizon`` bounds ``d``.
    """

    def __init__(self, initial: T, horizon: int = MAX_DELAY_FRAMES):
        self._current = initial
        self._last_arrival = -1
        self._pending: deque[tuple[int, T]] = deque()  # (arrival step, value), in order
        self.horizon = int(horizon)

    def put(self, step: int, value: T, delay: int) -> int:
        if not 0 <= delay <= self.horizon:
            raise ConfigError(
                f"delay must be in [0, {self.horizon}] frames, got {delay!r}", param="delay"
            )
        self._last_arrival = max(step + delay, self._last_arrival)
        self._pending.append((self._last_arrival, value))
        return self._last_arrival

    def get(self, step: int) -> T:
        while self._pending and self._pending[0][0] <= step:
            self._current = self._pending.popleft()[1]
        return self._current


def delay_from(spec: Any) -> DelayConfig:
    """A :class:`DelayConfig` from a profile name (optionally with ``,key=value`` overrides:
    ``"lab,compute_frames=4"``), a dict of fields (``{"sensing_frames": 3}``, optionally with
    ``"profile": "lab"`` as the base), a DelayConfig, or None (``ideal``)."""
    return profile_spec(spec, DelayConfig, PROFILES, "delay", "lab,compute_frames=4")


def _loop_fields(d: DelayConfig) -> tuple:
    """What makes a loop: every field but the name and the jitter's seed (another seed draws
    other jitter from the same loop)."""
    return tuple(getattr(d, k) for k in DelayConfig.field_names() if k not in ("name", "seed"))


def same_loop(a: Any, b: Any) -> bool:
    """Whether two delay specs (:func:`delay_from`'s) describe the same loop: equal in every
    field but the name and the jitter's seed."""
    return _loop_fields(delay_from(a)) == _loop_fields(delay_from(b))


def profile_of(spec: Any) -> str | None:
    """The name of the built-in profile (:data:`PROFILES`) a delay spec is the loop of
    (:func:`same_loop`), or None (a custom loop)."""
    d = delay_from(spec)
    return next((n for n, p in PROFILES.items() if _loop_fields(p) == _loop_fields(d)), None)


#: the built-in profiles; docs/delays.md cites the source of each ``lab`` number
PROFILES: dict[str, DelayConfig] = {
    "ideal": DelayConfig(name="ideal"),
    # the paper's loop as best documented: 60 Hz camera on a Raspberry Pi streamed over ROS
    # (2 frames + up to 1 of jitter, estimate), PD's 19 ms per step (2 frames; d-FPC's
    # 55-60 ms is 4: PAPER_COMPUTE_FRAMES), the Franka behind franky at this repository's
    # dynamics factor 0.2 and a 10 ms tracking lag (estimate)
    "lab": DelayConfig(
        name="lab",
        sensing_frames=2,
        compute_frames=2,
        actuation_tau=0.01,
        dynamics_factor=0.2,
        jitter_frames=1,
        seed=0,
    ),
}
