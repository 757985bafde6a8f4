"""The CLM calibration set's plan: its config (:class:`ClmConfig`) and what each sample does.

The grid is ``locations`` rod locations ``spacing_mm`` apart along the cone axis (centred on the
membrane), on every face in ``faces_deg``, at every depth in ``penetrations_mm``; sample ``k``'s
random draws (rod tilt, membrane stiffness, lighting) come from
``np.random.default_rng(np.random.SeedSequence([seed, k]))``, its membrane friction scale from
a stream of its own (:func:`plan_sample`), and its finger's printing and mounting (dots, LEDs,
principal point; :func:`plan_print`) from another. Used by
``strawpush generate clm`` and by the real-sensor calibration recording.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from strawpush.collect.clm_print import PrintDraw, draw_print
from strawpush.core.config import Config, setting
from strawpush.core.constants import MAX_NOISE_STD
from strawpush.core.errors import ConfigError
from strawpush.scene.config import MembraneConfig
from strawpush.scene.finger import FingerGeometry
from strawpush.sim.camera import camera_from, camera_setting
from strawpush.task.finger import Finger, FingerUnit

__all__ = [
    "DEFAULT_FACES",
    "DEFAULT_PENETRATIONS",
    "FRICTION_STREAM",
    "GENERATOR_VERSION",
    "GEOMETRY",
    "LOCATION_MARGIN_MM",
    "MAX_SETTLE_S",
    "PRINT_FIELDS",
    "ClmConfig",
    "SamplePlan",
    "plan_print",
    "plan_sample",
]

#: Give up (drop the sample) if the membrane has not settled after this long [s].
MAX_SETTLE_S = 2.0
#: Locations must keep this far from the membrane's base ring and tip [mm].
LOCATION_MARGIN_MM = 2.0
#: Version of the generator's physics and recording: part of the dataset config, so a dataset
#: made by an older generator is never silently extended by a newer one.
GENERATOR_VERSION = 1

#: the faces [deg] and penetrations [mm] of the paper's set
DEFAULT_FACES = (-60.0, -30.0, 0.0, 30.0, 60.0)
DEFAULT_PENETRATIONS = (1.0, 2.0, 3.0)


#: the finger every set is made on (its membrane's extent bounds the grid)
GEOMETRY = FingerGeometry()
_HALF_CONE_DEG = float(np.rad2deg(GEOMETRY.theta_max))
_STIFFNESS = {f.name: f.metadata for f in dataclasses.fields(MembraneConfig)}["stiffness"]
#: the third entropy word of a sample's friction stream (``SeedSequence([seed, k, this])``)
FRICTION_STREAM = 0xF41C
#: a finger unit's field bounds (``FingerUnit``), which the friction and printing ranges keep to
_UNIT = {f.name: f.metadata for f in dataclasses.fields(FingerUnit)}
#: the ClmConfig fields that randomise the finger's printing and mounting per sample
PRINT_FIELDS = (
    "dot_jitter_range_mm",
    "dot_size_jitter_range",
    "mounting_px",
    "led_range",
    "glow_range",
)


@dataclass(frozen=True)
class ClmConfig(Config):
    """Everything that determines the content of a CLM calibration set (lengths in mm and
    angles in degrees, as on the command line); each field's range is declared with it."""

    SECTION: ClassVar[str] = "clm"
    #: the finger every set is made on
    geometry: ClassVar[FingerGeometry] = GEOMETRY

    locations: int = setting(
        10, lo=1, hi=1000, doc="rod locations along the cone axis, centred on the membrane"
    )
    spacing_mm: float = setting(5.0, lo=0.05, hi=50.0, unit="mm", doc="location spacing")
    faces_deg: tuple[float, ...] = setting(
        DEFAULT_FACES,
        lo=-_HALF_CONE_DEG,
        hi=_HALF_CONE_DEG,
        unit="deg (the half-cone's extent)",
        doc="distinct angles around the cone axis of the pressed faces (0: the ridge facing the "
        "stem), e.g. --faces -60 -30 0 30 60 or --faces=-60,0,60",
    )
    penetrations_mm: tuple[float, ...] = setting(
        DEFAULT_PENETRATIONS,
        lo=0.0,
        hi=min(5.0, 1000.0 * MembraneConfig().travel - 1.0),
        unit="mm",
        doc="distinct commanded penetrations of the rod into the undeformed membrane",
    )
    random_angles_deg: float = setting(
        0.0, lo=0.0, hi=60.0, unit="deg", doc="rod tilt drawn uniformly in +-this per sample"
    )
    stiffness_range: tuple[float, float] | None = setting(
        None,
        lo=_STIFFNESS["lo"],
        hi=_STIFFNESS["hi"],
        unit=_STIFFNESS["unit"],
        doc="membrane pin stiffness LO HI drawn uniformly per sample (null: the scene's; above "
        "~400 N/m the pins are unstable at the 1/180 s timestep and such samples are dropped)",
    )
    friction_range: tuple[float, float] | None = setting(
        None,
        lo=_UNIT["friction_scale"]["lo"],
        hi=_UNIT["friction_scale"]["hi"],
        unit="(x the finger's membrane friction)",
        doc="membrane <-> rod friction scaled per sample by a factor drawn uniformly in LO HI "
        "(null: the finger's own friction)",
    )
    # the finger's printing and mounting per sample (plan_print; null: the finger's own)
    dot_jitter_range_mm: tuple[float, float] | None = setting(
        None,
        lo=0.0,
        hi=1000.0 * _UNIT["dot_jitter"]["hi"],
        unit="mm",
        doc="printed dots' position jitter (std) drawn uniformly in LO HI per sample, each sample "
        "printing its own dots (a fresh dot seed); null: the finger's own",
    )
    dot_size_jitter_range: tuple[float, float] | None = setting(
        None,
        lo=0.0,
        hi=_UNIT["dot_size_jitter"]["hi"],
        unit="(std of the radius, a fraction)",
        doc="printed dots' radius jitter (std) drawn uniformly in LO HI per sample, each sample "
        "printing its own dots (a fresh dot seed); null: the finger's own",
    )
    mounting_px: tuple[float, float] | None = setting(
        None,
        lo=0.0,
        hi=_UNIT["camera_offset_px"]["hi"],
        unit="tactile px",
        doc="camera mounting: the principal point moved by uniform draws in +-U (right) and +-V "
        "(down) per sample, kept inside TactileStyle's range (principal_v <= 1: on the dense "
        "dots a downward move stops at the design's bottom edge); null: the finger's own",
    )
    led_range: tuple[float, float] | None = setting(
        None,
        lo=_UNIT["led_scale"]["lo"],
        hi=_UNIT["led_scale"]["hi"],
        unit="(x the finger's LED gain on the dots)",
        doc="LED gain on the dots scaled per sample by a factor drawn uniformly in LO HI (null: 1)",
    )
    glow_range: tuple[float, float] | None = setting(
        None,
        lo=_UNIT["glow_scale"]["lo"],
        hi=_UNIT["glow_scale"]["hi"],
        unit="(x the finger's LED glow on the interior)",
        doc="LED glow on the interior (TactileStyle.vignette) scaled per sample by a factor "
        "drawn uniformly in LO HI (null: 1)",
    )
    noise_std: float = setting(
        0.0,
        lo=0.0,
        hi=MAX_NOISE_STD,
        unit="grey levels",
        doc="Gaussian pixel noise on the tactile and the reference image",
    )
    lighting: float = setting(
        0.0,
        lo=0.0,
        hi=0.9,
        unit="(fraction of the LED brightness)",
        doc="LED brightness jitter: led_gain and the glow scaled by a factor drawn uniformly in "
        "[1 - lighting, 1 + lighting] per sample",
    )
    samples_per_shard: int = setting(
        64, lo=1, hi=100_000, doc="samples per HDF5 shard file (the unit of work and of resuming)"
    )
    seed: int = setting(0, lo=0, hi=2**63 - 1, doc="sample k uses SeedSequence([seed, k])")
    rod_radius_mm: float = setting(
        1.5, lo=0.3, hi=5.0, unit="mm", doc="rod radius (a stem is 1.2-2 mm)"
    )
    rod_length_mm: float = setting(30.0, lo=4.0, hi=100.0, unit="mm", doc="rod length")
    approach_s: float = setting(0.15, lo=0.01, hi=2.0, unit="s", doc="the rod's approach time")
    settle_s: float = setting(
        0.3, lo=0.01, hi=MAX_SETTLE_S, unit="s", doc="settling time before the image is taken"
    )
    #: recorded in the set's config only when not ideal (each sample draws its own camera,
    #: seeded by the sample)
    camera: str = camera_setting()
    #: the finger; always recorded (at the top level of the set's config)
    finger: Finger = field(default_factory=Finger)

    def _check(self) -> None:
        for name in ("faces_deg", "penetrations_mm"):
            v = getattr(self, name)
            if not v or len(set(v)) != len(v):
                raise ConfigError(
                    f"{self.SECTION}.{name} must be one or more distinct values, got {list(v)}",
                    param=name,
                )
        ranges = ("stiffness_range", "friction_range", *PRINT_FIELDS)
        for name in [n for n in ranges if n != "mounting_px"]:
            r = getattr(self, name)
            if r is not None and r[0] > r[1]:
                raise ConfigError(f"{name} needs LO <= HI, got {r[0]:g} > {r[1]:g}", param=name)
        x = self.locations_mm()
        g = self.geometry
        lo_ok = 1000.0 * g.x_base + LOCATION_MARGIN_MM
        hi_ok = 1000.0 * g.x_tip - LOCATION_MARGIN_MM
        if x[0] < lo_ok - 1e-9 or x[-1] > hi_ok + 1e-9:
            raise ConfigError(
                f"locations {self.locations} x spacing_mm {self.spacing_mm:g} mm span "
                f"{x[-1] - x[0]:g} mm ({x[0]:g} .. {x[-1]:g} mm from the lens), but locations must "
                f"lie on the membrane, {lo_ok:g} .. {hi_ok:g} mm ({hi_ok - lo_ok:g} mm); use fewer "
                "locations or a smaller spacing_mm"
            )

    # --- the grid -----------------------------------------------------------------------------
    def locations_mm(self) -> np.ndarray:
        g = self.geometry
        centre = 1000.0 * (g.x_base + 0.5 * g.length)
        return centre + (np.arange(self.locations) - 0.5 * (self.locations - 1)) * self.spacing_mm

    @property
    def n_samples(self) -> int:
        return self.locations * len(self.faces_deg) * len(self.penetrations_mm)

    @property
    def n_shards(self) -> int:
        return -(-self.n_samples // self.samples_per_shard)

    def shard_samples(self, shard: int) -> range:
        s = self.samples_per_shard
        return range(shard * s, min((shard + 1) * s, self.n_samples))

    def grid_index(self, k: int) -> tuple[int, int, int]:
        """(face, location, penetration) indices of sample ``k`` (penetration varies fastest)."""
        n_loc, n_pen = self.locations, len(self.penetrations_mm)
        return k // (n_loc * n_pen), (k // n_pen) % n_loc, k % n_pen

    def to_json(self) -> dict:
        """The dataset config (everything that affects the content; not workers): the fields,
        the finger's at the top level."""
        d = self.to_dict()
        d.update(d.pop("finger"))
        if camera_from(self.camera).is_ideal:
            del d["camera"]
        for name in ("friction_range", *PRINT_FIELDS):  # the sets made before they existed
            if getattr(self, name) is None:  # read the same
                del d[name]
        d["generator"] = "clm"
        d["generator_version"] = GENERATOR_VERSION
        return d

    @classmethod
    def from_json(cls, d: dict) -> ClmConfig:
        """The config of :meth:`to_json`."""
        d = {k: v for k, v in d.items() if k not in ("generator", "generator_version")}
        finger = {k: d.pop(k) for k in Finger.field_names() if k in d}
        return cls.from_dict({**d, "finger": finger})


class SamplePlan(NamedTuple):
    """What sample number ``sample`` does (all drawn from its own seeded generator)."""

    sample: int
    location_mm: float
    face_deg: float
    penetration_mm: float
    rod_angle_deg: float
    stiffness: float
    light_gain: float
    friction_scale: float


def plan_sample(cfg: ClmConfig, k: int) -> tuple[SamplePlan, np.random.Generator]:
    """Parameters of sample ``k`` and its generator (used afterwards for pixel noise).

    The three uniforms are always drawn, so sample k's draws do not depend on which options are
    switched on; the friction scale (1 without ``friction_range``) comes from its own stream,
    ``SeedSequence([seed, k, FRICTION_STREAM])``, so the other draws are those of a set made
    without it.
    """
    fi, li, pi = cfg.grid_index(k)
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, k]))
    u = rng.uniform(-1.0, 1.0, size=3)
    if cfg.stiffness_range is None:
        stiffness = MembraneConfig().stiffness
    else:
        lo, hi = cfg.stiffness_range
        stiffness = lo + (hi - lo) * 0.5 * (u[1] + 1.0)
    friction_scale = 1.0
    if cfg.friction_range is not None:
        lo, hi = cfg.friction_range
        seq = np.random.SeedSequence([cfg.seed, k, FRICTION_STREAM])
        friction_scale = float(np.random.default_rng(seq).uniform(lo, hi))
    plan = SamplePlan(
        sample=k,
        location_mm=float(cfg.locations_mm()[li]),
        face_deg=cfg.faces_deg[fi],
        penetration_mm=cfg.penetrations_mm[pi],
        rod_angle_deg=float(cfg.random_angles_deg * u[0]) + 0.0,  # no -0.0
        stiffness=float(stiffness),
        light_gain=float(1.0 + cfg.lighting * u[2]),
        friction_scale=friction_scale,
    )
    return plan, rng


def plan_print(cfg: ClmConfig, k: int) -> PrintDraw | None:
    """Sample ``k``'s printing and mounting (:func:`~strawpush.collect.clm_print.draw_print`
    from the set's seed), or None when no option of :data:`PRINT_FIELDS` is set (the finger's
    own, and no draw at all)."""
    ranges = {n: getattr(cfg, n) for n in PRINT_FIELDS}
    if all(r is None for r in ranges.values()):
        return None
    return draw_print(cfg.seed, k, **ranges)
