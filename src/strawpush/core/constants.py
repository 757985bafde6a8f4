"""Names of bodies, joints, sites, cameras and asset paths, in one place."""

from __future__ import annotations

from pathlib import Path

# --- Franka Panda -----------------------------------------------------------------------------
ARM_JOINTS: tuple[str, ...] = tuple(f"joint{i}" for i in range(1, 8))
ARM_ACTUATORS: tuple[str, ...] = tuple(f"actuator{i}" for i in range(1, 8))
FLANGE_SITE = "flange"
TCP_SITE = "tcp"  # tactile-finger frame: on the cone axis at the camera lens

# --- tactile finger ---------------------------------------------------------------------------
FINGER_BODY = "finger"
FINGER_CAMERA = "tactile_cam"
FINGER_LIGHT = "tactile_led"
PIN_PREFIX = "pin"  # pin bodies/joints/geoms are named pin_<row>_<col>

# --- growing rig ------------------------------------------------------------------------------
RIG_BODY = "rig"
STEM_PREFIX = "stem"  # stem<k>_seg<j>
BERRY_PREFIX = "berry"  # berry<k>

# --- timing -----------------------------------------------------------------------------------
TACTILE_FPS = 60.0
PHYSICS_SUBSTEPS = 3  # physics steps per tactile frame (dt = 1/180 s)
TIMESTEP = 1.0 / (TACTILE_FPS * PHYSICS_SUBSTEPS)
#: the most Gaussian pixel noise any config takes [grey levels], declared once (the image style,
#: the simulated sensor, both generators): at 50 an 8-bit tactile image is mostly noise
MAX_NOISE_STD = 50.0
#: the largest seed a command takes (NumPy's legacy seeds end there)
MAX_SEED = 2**32 - 1


def _find_assets() -> Path:
    package = Path(__file__).resolve().parents[1]  # src/strawpush (or site-packages/strawpush)
    for cand in (package.parents[1] / "assets", package / "_assets"):
        if (cand / "franka_cluster.xml").exists():
            return cand
    return package.parents[1] / "assets"


ASSETS_DIR = _find_assets()
DEFAULT_SCENE_XML = ASSETS_DIR / "franka_cluster.xml"
