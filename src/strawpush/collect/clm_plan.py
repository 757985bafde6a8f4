"""The CLM calibration set's plan: its config (:class:`ClmConfig`) and what each sample does.

The grid is ``locations`` rod locations ``spacing_mm`` apart along the cone axis (centred on the
membrane), on every face in ``faces_deg``, at every depth in ``penetrations_mm``; sample ``k``'s
random draws (rod tilt, membrane stiffness, lighting) come from
``np.random.default_rng(np.random.SeedSequence([seed, k]))`` (:func:`plan_sample`). Used by
``strawpush generate clm`` and by the real-sensor calibration recording.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import numpy as np

from strawpush.core.config import check_int, check_number
from strawpush.core.constants import MAX_NOISE_STD
from strawpush.core.errors import ConfigError
from strawpush.scene.config import MembraneConfig
from strawpush.scene.finger import FingerGeometry
from strawpush.task.finger import FINGER_DEFAULTS, check_finger, finger_record

__all__ = [
    "DEFAULT_FACES",
    "DEFAULT_PENETRATIONS",
    "GENERATOR_VERSION",
    "LOCATION_MARGIN_MM",
    "MAX_SETTLE_S",
    "ClmConfig",
    "SamplePlan",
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


@dataclass(frozen=True)
class ClmConfig:
    """Everything that determines the content of a CLM calibration set. Validated on creation.

    Lengths in mm and angles in degrees (as on the command line).

    locations / spacing_mm: number of rod locations along the cone axis and their spacing,
        centred on the membrane.
    faces_deg: angles around the cone axis of the pressed faces (0 = the ridge facing the stem).
    penetrations_mm: commanded penetrations of the rod into the undeformed membrane.
    random_angles_deg: rod tilt drawn uniformly in +-this (0: the rod lies straight across).
    stiffness_range: membrane (pin) stiffness drawn uniformly in [lo, hi] N/m per sample; None
        keeps the scene's default membrane.
    noise_std: Gaussian pixel noise (grey levels) on the tactile and the reference image.
    lighting: LED brightness jitter, a fraction: led_gain and the LED glow are scaled by a factor
        drawn uniformly in [1 - lighting, 1 + lighting] per sample.
    samples_per_shard: samples per HDF5 shard file (the unit of work and of resuming).
    seed: base seed; sample k uses SeedSequence([seed, k]).
    membrane / dots / renderer: the finger (:mod:`strawpush.task.finger`): membrane model
        (shear | pins), dot pattern (dense | pins), image backend (analytic | offscreen);
        always recorded.
    """

    locations: int = 10
    spacing_mm: float = 5.0
    faces_deg: tuple[float, ...] = DEFAULT_FACES
    penetrations_mm: tuple[float, ...] = DEFAULT_PENETRATIONS
    random_angles_deg: float = 0.0
    stiffness_range: tuple[float, float] | None = None
    noise_std: float = 0.0
    lighting: float = 0.0
    samples_per_shard: int = 64
    seed: int = 0
    rod_radius_mm: float = 1.5
    rod_length_mm: float = 30.0
    approach_s: float = 0.15
    settle_s: float = 0.3
    membrane: str = FINGER_DEFAULTS["membrane"]
    dots: str = FINGER_DEFAULTS["dots"]
    renderer: str = FINGER_DEFAULTS["renderer"]
    geometry: FingerGeometry = field(default_factory=FingerGeometry, compare=False, repr=False)

    def __post_init__(self) -> None:
        check_int("locations", self.locations, 1, 1000)
        check_number("spacing_mm", self.spacing_mm, 0.05, 50.0, "mm")
        faces = tuple(float(f) for f in self.faces_deg)
        if not faces:
            raise ConfigError("faces_deg needs at least one angle", param="faces_deg")
        tmax = float(np.rad2deg(self.geometry.theta_max))
        for f in faces:
            check_number("faces_deg", f, -tmax, tmax, "deg (the half-cone's extent)")
        if len(set(faces)) != len(faces):
            raise ConfigError(
                f"faces_deg must be distinct angles, got {list(faces)}", param="faces_deg"
            )
        pens = tuple(float(p) for p in self.penetrations_mm)
        if not pens:
            raise ConfigError("penetrations_mm needs at least one depth", param="penetrations_mm")
        max_pen = min(5.0, 1000.0 * MembraneConfig().travel - 1.0)
        for p in pens:
            check_number("penetrations_mm", p, 0.0, max_pen, "mm")
        if len(set(pens)) != len(pens):
            raise ConfigError(
                f"penetrations_mm must be distinct depths, got {list(pens)}",
                param="penetrations_mm",
            )
        object.__setattr__(self, "faces_deg", faces)
        object.__setattr__(self, "penetrations_mm", pens)
        check_number("random_angles_deg", self.random_angles_deg, 0.0, 60.0, "deg")
        if self.stiffness_range is not None:
            rng = tuple(float(v) for v in self.stiffness_range)
            if len(rng) != 2:
                raise ConfigError(
                    f"stiffness_range takes (lo, hi), got {self.stiffness_range!r}",
                    param="stiffness_range",
                )
            lo, hi = rng
            try:
                MembraneConfig(stiffness=lo)
                MembraneConfig(stiffness=hi)
            except ConfigError as e:
                raise ConfigError(f"stiffness_range: {e}", param="stiffness_range") from None
            if lo > hi:
                raise ConfigError(
                    f"stiffness_range needs LO <= HI, got {lo:g} > {hi:g}",
                    param="stiffness_range",
                )
            object.__setattr__(self, "stiffness_range", (lo, hi))
        check_number("noise_std", self.noise_std, 0.0, MAX_NOISE_STD, "grey levels")
        check_number("lighting", self.lighting, 0.0, 0.9, "(fraction of the LED brightness)")
        check_int("samples_per_shard", self.samples_per_shard, 1, 100_000)
        check_int("seed", self.seed, 0, 2**63 - 1)
        check_number("rod_radius_mm", self.rod_radius_mm, 0.3, 5.0, "mm")
        check_number("rod_length_mm", self.rod_length_mm, 4.0, 100.0, "mm")
        check_number("approach_s", self.approach_s, 0.01, 2.0, "s")
        check_number("settle_s", self.settle_s, 0.01, MAX_SETTLE_S, "s")
        for kind in FINGER_DEFAULTS:
            check_finger(kind, getattr(self, kind), kind)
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
        if not (0 <= k < self.n_samples):
            raise ConfigError(f"sample index must be in [0, {self.n_samples}), got {k}")
        n_loc, n_pen = self.locations, len(self.penetrations_mm)
        return k // (n_loc * n_pen), (k // n_pen) % n_loc, k % n_pen

    def to_json(self) -> dict:
        """The dataset config (everything that affects the content; not workers)."""
        d = asdict(self)
        d.pop("geometry")
        d["faces_deg"] = list(self.faces_deg)
        d["penetrations_mm"] = list(self.penetrations_mm)
        d["stiffness_range"] = list(self.stiffness_range) if self.stiffness_range else None
        d["generator"] = "clm"
        d["generator_version"] = GENERATOR_VERSION
        return d

    def finger(self) -> dict[str, str]:
        """The finger the samples are made on, as recorded (membrane, dots, renderer)."""
        return finger_record(self.membrane, self.dots, self.renderer)

    @classmethod
    def from_json(cls, d: dict) -> ClmConfig:
        """The config of :meth:`to_json`."""
        d = {k: v for k, v in d.items() if k not in ("generator", "generator_version")}
        d["faces_deg"] = tuple(d["faces_deg"])
        d["penetrations_mm"] = tuple(d["penetrations_mm"])
        if d.get("stiffness_range") is not None:
            d["stiffness_range"] = tuple(d["stiffness_range"])
        return cls(**d)


class SamplePlan(NamedTuple):
    """What sample number ``sample`` does (all drawn from its own seeded generator)."""

    sample: int
    location_mm: float
    face_deg: float
    penetration_mm: float
    rod_angle_deg: float
    stiffness: float
    light_gain: float


def plan_sample(cfg: ClmConfig, k: int) -> tuple[SamplePlan, np.random.Generator]:
    """Parameters of sample ``k`` and its generator (used afterwards for pixel noise).

    The three uniforms are always drawn, so sample k's draws do not depend on which options are
    switched on.
    """
    fi, li, pi = cfg.grid_index(k)
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, k]))
    u = rng.uniform(-1.0, 1.0, size=3)
    if cfg.stiffness_range is None:
        stiffness = MembraneConfig().stiffness
    else:
        lo, hi = cfg.stiffness_range
        stiffness = lo + (hi - lo) * 0.5 * (u[1] + 1.0)
    plan = SamplePlan(
        sample=k,
        location_mm=float(cfg.locations_mm()[li]),
        face_deg=cfg.faces_deg[fi],
        penetration_mm=cfg.penetrations_mm[pi],
        rod_angle_deg=float(cfg.random_angles_deg * u[0]) + 0.0,  # no -0.0
        stiffness=float(stiffness),
        light_gain=float(1.0 + cfg.lighting * u[2]),
    )
    return plan, rng
