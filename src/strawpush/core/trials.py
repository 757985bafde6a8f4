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

from typing import Any

import numpy as np

__all__ = ["JITTER_M", "OFFSET_MM", "STIFFNESS_SPREAD", "trial_draw"]

#: the defaults of the draws (``bench.offset_mm`` ..., ``sim.offset_mm`` ...)
OFFSET_MM = 1.0
JITTER_M = 0.002
STIFFNESS_SPREAD = 0.1


def trial_draw(
    seed: int, trial: int, offset_mm: float, stiffness: float, stiffness_spread: float
) -> dict[str, Any]:
    """Trial ``trial``'s draws (module docstring) for ``TaskOptions``: ``contact_offset`` [m],
    ``stem_stiffness`` (about the centre ``stiffness``) and ``seed``."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, trial, 4242]))
    offset = rng.uniform(-offset_mm, offset_mm) / 1000.0
    stiff = stiffness * (1 + rng.uniform(-stiffness_spread, stiffness_spread))
    return {
        "contact_offset": float(offset),
        "stem_stiffness": float(stiff),
        "seed": int(rng.integers(0, 2**31 - 1)),
    }
