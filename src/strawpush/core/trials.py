"""Each trial's scene variation, drawn once for the benchmark and the simulated recording.

Trial ``i`` of a benchmark case (:func:`strawpush.bench.experiments.trial_options`) and episode
``i`` of ``strawpush record --robot sim`` (:class:`strawpush.task.rigs.SimRig`) draw from
``SeedSequence([seed, i, 4242])``, in this order: the initial contact offset along the cone axis
(uniform in +-``offset_mm``), the stem stiffness (its centre times 1 + a uniform draw in
+-``stiffness_spread``) and the task's seed (a cluster's neighbours' positions, within the scene
``jitter``; the planner push; the camera's draws). With the same seed and settings, episode ``i``
of a recording in a zone is trial ``i`` of that zone's benchmark case.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from strawpush.core.config import Config, setting
from strawpush.core.constants import MAX_SEED

__all__ = ["TrialDraw"]


@dataclass(frozen=True)
class TrialDraw(Config):
    """The seed and the spreads of each trial's draw (module docstring), declared once: the
    benchmark's ``bench`` and the simulated recording's ``sim`` extend it."""

    seed: int = setting(0, lo=0, hi=MAX_SEED, doc="seed of the trials' (episodes') draws")
    offset_mm: float = setting(
        1.0, lo=0.0, unit="mm", doc="spread of each trial's (episode's) initial contact offset"
    )
    jitter_m: float = setting(
        0.002, lo=0.0, unit="m", doc="random shift of a cluster's neighbours (scene jitter)"
    )
    stiffness_spread: float = setting(
        0.1, lo=0.0, hi=0.9, doc="relative spread of each trial's (episode's) stem stiffness"
    )

    def draw(self, trial: int, stiffness: float) -> dict[str, Any]:
        """Trial ``trial``'s draws (module docstring) for ``TaskOptions``: ``contact_offset``
        [m], ``stem_stiffness`` (about the centre ``stiffness``) and ``seed``."""
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, trial, 4242]))
        offset = rng.uniform(-self.offset_mm, self.offset_mm) / 1000.0
        spread = self.stiffness_spread
        stiff = stiffness * (1 + rng.uniform(-spread, spread))
        return {
            "contact_offset": float(offset),
            "stem_stiffness": float(stiff),
            "seed": int(rng.integers(0, 2**31 - 1)),
        }
