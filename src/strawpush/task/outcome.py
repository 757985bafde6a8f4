"""The reward and the end of an episode of ``strawpush/StemPush-v0``, defined once.

The env (:mod:`strawpush.task.env`) takes each step's reward and ``terminated`` from here, and
an episode written to a dataset (:func:`strawpush.collect.record.episode_arrays`) stores them
from here too (checked by every read: :func:`strawpush.data.values.outcome_problems`), so the
stored ``reward`` / ``terminated`` / ``truncated`` cannot drift from what the env gives.
"""

from __future__ import annotations

import numpy as np

from strawpush import ENV_MAX_STEPS

__all__ = ["LOST_FRAMES", "LostStem", "episode_outcome", "frame_reward"]

#: Frames without contact (after the first contact) that count as losing the stem.
LOST_FRAMES = 12


def frame_reward(
    in_contact: bool, location_mm: float, reference_mm: float | None, finger_length_mm: float
) -> float:
    """The reward of a frame: ``-|s - s_ref| / L`` (the stem's displacement along the cone axis
    from the reference contact, over the finger's length); 0 without contact, or without a
    reference (a replayed episode that records none)."""
    if not in_contact or reference_mm is None:
        return 0.0
    return -abs(float(location_mm) - reference_mm) / finger_length_mm


class LostStem:
    """Counts the frames without contact since the last contact, after a first one."""

    def __init__(self) -> None:
        self.touched, self.lost = False, 0

    def update(self, in_contact: bool) -> bool:
        """Take the next frame's contact; whether the stem is lost (:data:`LOST_FRAMES`)."""
        if in_contact:
            self.touched, self.lost = True, 0
        elif self.touched:
            self.lost += 1
        return self.lost >= LOST_FRAMES


def episode_outcome(
    in_contact: np.ndarray,
    location_mm: np.ndarray,
    reference_mm: float | None,
    finger_length_mm: float,
) -> dict[str, np.ndarray]:
    """Per frame of a whole push (frame 0 the reset, the last frame the push complete): the
    env's ``reward`` of the frame, and whether the env's episode has ended by it: ``terminated``
    (the push complete, or the stem lost) and ``truncated`` (the env's time limit,
    :data:`~strawpush.ENV_MAX_STEPS` steps). Both are False up to the frame the env ends at and
    True from it on (a recording runs the whole push; the env ends at the first True)."""
    n = len(in_contact)
    reward = np.array(
        [
            frame_reward(c, x, reference_mm, finger_length_mm)
            for c, x in zip(in_contact, location_mm, strict=True)
        ],
        np.float64,
    )
    lost = LostStem()
    ended = np.array([False] + [lost.update(bool(c)) for c in in_contact[1:]])[:n]
    ended[-1:] = True  # the push is complete
    return {
        "reward": reward,
        "terminated": np.logical_or.accumulate(ended),
        "truncated": np.arange(n) >= ENV_MAX_STEPS,
    }
