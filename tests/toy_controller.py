"""A controller of a user's own, outside the package (what docs/controllers.md shows): it turns
the wrist at a fixed rate once the membrane looks touched. Tests run it by ``module:Class``."""

from __future__ import annotations

import numpy as np

from strawpush.control.base import ControlContext, Controller, ControlObservation


class Steady(Controller):
    """0.5 rad/s tip-toward-the-stem once any pixel differs from the reference by > 12 grey
    levels; 0 before."""

    name = "steady"

    def reset(self, context: ControlContext) -> None:
        super().reset(context)
        self.ref = context.reference_image.astype(np.int16)

    def act(self, obs: ControlObservation) -> float:
        touched = np.abs(obs.image.astype(np.int16) - self.ref).max() > 12
        return 0.5 if touched else 0.0
