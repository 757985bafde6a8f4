"""The MuJoCo scene: configs, the Panda, IK, the tactile finger, the plants, model building.

The names below are the scene's public API; importing them loads MuJoCo and NumPy only. The
default asset's generator (:mod:`strawpush.scene.asset`, which needs dm_control and the IK) and
the IK itself (:mod:`strawpush.scene.ik`, mink) are imported from their own modules.
"""

from strawpush.scene.build import arm_model, build_model, build_spec
from strawpush.scene.config import (
    DEFAULT_CLUSTER,
    BerrySpec,
    MembraneConfig,
    SceneConfig,
    StemConfig,
)
from strawpush.scene.finger import FingerGeometry, PinLayout, zone_of

__all__ = [
    "DEFAULT_CLUSTER",
    "BerrySpec",
    "FingerGeometry",
    "MembraneConfig",
    "PinLayout",
    "SceneConfig",
    "StemConfig",
    "arm_model",
    "build_model",
    "build_spec",
    "zone_of",
]
