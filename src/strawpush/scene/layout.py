"""Where the scene's parts sit and what collides with what.

World frame = robot base frame: ``+x`` forward, ``+z`` up. At the home pose the finger frame
(site ``tcp``) is aligned with the world: its cone axis points along ``+x`` and its membrane faces
``+y``, the push direction. Stems hang along ``-z`` from the gutter and cross the cone axis.
"""

from __future__ import annotations

import numpy as np

from strawpush.scene.config import MAX_BERRIES

__all__ = [
    "ANCHOR_ABOVE_AXIS",
    "ARM_BIT",
    "BERRY_BIT",
    "FINGER_BIT",
    "FINGER_IN_FLANGE",
    "FINGER_MOUNT",
    "HOME_TCP_POS",
    "N_PLANT_BITS",
    "PLANT_BIT",
    "RIG_BIT",
    "plant_contact_bits",
]

# Contact groups (contype / conaffinity bits). MuJoCo lets two geoms collide when
# ``contype1 & conaffinity2 or contype2 & conaffinity1``; with these bits:
#   finger <-> any plant geom;  plant k <-> plant j != k (each plant has its own bit, and every
#   plant's conaffinity holds all the other plants' bits, so a plant never collides with itself);
#   arm link <-> rig (table, posts, gutter). Nothing else: not arm <-> arm, arm <-> finger,
#   finger <-> rig or plant <-> rig (the stems hang from the gutter's underside).
FINGER_BIT = 1 << 1
#: In the contype of every plant geom (and of test plants such as the CLM rig's rods): the
#: finger's conaffinity.
PLANT_BIT = 1 << 2
#: In the contype of the fruit ellipsoids only: a tag (no conaffinity holds it).
BERRY_BIT = 1 << 3
ARM_BIT = 1 << 4
RIG_BIT = 1 << 5
#: Plant ``k``'s own bit is ``1 << (_PLANT_BIT0 + k)``: one per berry a scene may grow.
N_PLANT_BITS = MAX_BERRIES
_PLANT_BIT0 = 8
_ALL_PLANTS = ((1 << N_PLANT_BITS) - 1) << _PLANT_BIT0


def plant_contact_bits(k: int) -> tuple[int, int]:
    """(contype, conaffinity) of plant ``k``'s geoms: they collide with the finger and with
    every other plant, never with plant ``k`` itself (no self-collision jitter along a stem);
    ``k < N_PLANT_BITS`` (``SceneConfig`` grows at most that many)."""
    own = 1 << (_PLANT_BIT0 + k)
    return PLANT_BIT | own, FINGER_BIT | (_ALL_PLANTS & ~own)


#: Finger frame origin (camera lens) at the home pose, world frame [m].
HOME_TCP_POS = np.array([0.45, 0.0, 0.40])
#: Height of the gutter's stem anchors above the finger axis at the home pose [m].
ANCHOR_ABOVE_AXIS = 0.07
#: Lens position in the flange frame [m]: the finger hangs below the flange on a bracket, its
#: cone axis along the flange x axis (so the wrist's last joint turns it about the stem).
FINGER_MOUNT = np.array([0.02, 0.0, 0.06])
#: Rotation flange -> finger frame: finger x = flange x, finger y = -flange y, finger z = -flange z.
FINGER_IN_FLANGE = np.diag([1.0, -1.0, -1.0])
