"""The values of a dataset item: physical ranges and the schema's rules, :func:`value_problems`.

A value outside its range cannot come from the testbed or the real rig (a flipped bit turns a
41.67 mm label into 1.2e-37 mm, a stray write a force into -5e6 N), so every read of an item
file refuses it (:mod:`strawpush.data.item_checks`). The bounds (:data:`RANGES`) are for the
default finger (:class:`~strawpush.scene.finger.FingerGeometry`, membrane 12..62 mm from the
lens); docs/dataset.md ("Guarantees") gives each with its reason. The location's margin
(:data:`LOCATION_MARGIN_MM`) lets the stem touch the rounded tip past the membrane; the force's
limit is twice what all 70 pins at full travel carry; a pose lies within :data:`REACH_M` of the
base; a twist stays within twice the Franka's Cartesian limits.

The schema's rules (:func:`value_problems` after the ranges): no NaN/inf, except NaN in keys
whose ``nan`` allows it (anywhere, or only where ``in_contact`` is False); push timestamps
strictly increasing; zone in {0, 1, 2, 3}, 0 exactly without contact and in contact the zone
of the location (either zone within :data:`ZONE_TOLERANCE_MM` of a boundary). A push episode's
``reward``, ``terminated`` and ``truncated`` must be the env's (:func:`outcome_problems`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from strawpush.data.schema import Key
from strawpush.scene.finger import FingerGeometry, zone_of
from strawpush.task.outcome import episode_outcome

__all__ = [
    "FORCE_MAX_N",
    "LOCATION_MARGIN_MM",
    "RANGES",
    "REACH_M",
    "ZONE_TOLERANCE_MM",
    "Range",
    "location_range_mm",
    "outcome_problems",
    "value_problems",
]

#: A zone label may be that of any location within this distance of the stored one [mm]: a
#: contact on a zone boundary (rounded to float32) is either zone.
ZONE_TOLERANCE_MM = 0.1
#: A stored reward may differ this much from the one of its stored contact: the stored stem
#: location is float32, the reward was computed from the float64 one.
REWARD_TOLERANCE = 1e-6

LOCATION_MARGIN_MM = 5.0
FORCE_MAX_N = 50.0
PENETRATION_MAX_MM = 15.0
TIME_MAX_S = 3600.0
REACH_M = 1.5
LINEAR_SPEED_MAX = 3.4
ANGULAR_SPEED_MAX = 5.0
STIFFNESS_MAX = 400.0
#: a contact anywhere on the finger's body (membrane, shell, mount) lies this close to the lens
#: along the cone axis [mm]: the neighbours' contact range
FINGER_REACH_MM = 150.0


def location_range_mm(geometry: FingerGeometry | None = None) -> tuple[float, float]:
    """Allowed contact locations [mm from the lens]: the membrane's span +- the margin."""
    g = geometry if geometry is not None else FingerGeometry()
    return (
        1000.0 * g.x_base - LOCATION_MARGIN_MM,
        1000.0 * g.x_tip + LOCATION_MARGIN_MM,
    )


def _itself(a: np.ndarray) -> np.ndarray:
    return a.astype(np.float64)


def _norm_xyz(a: np.ndarray) -> np.ndarray:
    """Per frame, the norm of the first three components (a position or a linear velocity)."""
    return np.linalg.norm(a[:, :3], axis=1)


def _angles(a: np.ndarray) -> np.ndarray:
    return np.abs(a[:, 3:6]).max(axis=1)


def _angular(a: np.ndarray) -> np.ndarray:
    return np.linalg.norm(a[:, 3:6], axis=1)


@dataclass(frozen=True)
class Range:
    """``what(values[key])`` per frame must lie in ``lo .. hi`` (``unit``)."""

    key: str
    lo: float
    hi: float
    unit: str
    what: str = ""
    of: Callable[[np.ndarray], np.ndarray] = _itself

    def text(self) -> str:
        return f"{self.lo:.4g}..{self.hi:.4g} {self.unit}".rstrip()


def _ranges() -> dict[str, list[Range]]:
    lo, hi = location_range_mm()
    poses = [
        r
        for k in ("ee_pose", "planned_pose")
        for r in (
            Range(k, 0.0, REACH_M, "m", "position distance from the base", _norm_xyz),
            Range(k, 0.0, 2 * math.pi, "rad", "largest |angle|", _angles),
        )
    ]
    return {
        "push": [
            Range("timestamp", 0.0, TIME_MAX_S, "s"),
            *poses,
            Range("twist", 0.0, LINEAR_SPEED_MAX, "m/s", "linear speed", _norm_xyz),
            Range("twist", 0.0, ANGULAR_SPEED_MAX, "rad/s", "angular speed", _angular),
            Range("stem_location_mm", lo, hi, "mm"),
            Range("contact_force", 0.0, FORCE_MAX_N, "N"),
            Range("neighbour_force", 0.0, FORCE_MAX_N, "N"),
            Range("neighbour_location_mm", -FINGER_REACH_MM, FINGER_REACH_MM, "mm"),
            Range("compute_ms", 0.0, 1000.0 * TIME_MAX_S, "ms"),
        ],
        "clm": [
            Range("location_mm", lo, hi, "mm"),
            Range("penetration_mm", 0.0, PENETRATION_MAX_MM, "mm"),
            Range("force", 0.0, FORCE_MAX_N, "N"),
            Range("face_deg", -90.0, 90.0, "deg"),
            Range("rod_angle_deg", -90.0, 90.0, "deg"),
            Range("membrane_stiffness", 0.0, STIFFNESS_MAX, "N/m"),
        ],
    }


#: The ranges checked per dataset kind.
RANGES: dict[str, list[Range]] = _ranges()


def value_problems(values: dict[str, np.ndarray], keys: dict[str, Key], kind: str) -> list[str]:
    """The problems of the values of one item (module docstring): first one per range that a
    finite value leaves, e.g. ``key 'location_mm' is 1.2e-37 mm at sample 3, outside the
    physical range 7..67 mm``, then the schema's rules."""
    out: list[str] = []
    frame = "sample" if kind == "clm" else "frame"
    for r in RANGES.get(kind, []):
        a = values.get(r.key)
        if a is None or len(a) == 0:
            continue
        with np.errstate(invalid="ignore", over="ignore"):
            q = r.of(np.asarray(a))
            bad = np.isfinite(q) & ((q < r.lo) | (q > r.hi))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            what = f" ({r.what})" if r.what else ""
            out.append(
                f"key {r.key!r}{what} is {q[i]:.4g} {r.unit} at {_frames_text(bad, frame)}, "
                f"outside the physical range {r.text()}"
            )
    return out + _rule_problems(values, keys, kind)


def _rule_problems(values: dict[str, np.ndarray], keys: dict[str, Key], kind: str) -> list[str]:
    """Problems of the values of one item: NaN/inf, NaN exactly without contact, and (push)
    timestamps and zones."""
    out: list[str] = []
    contact = values.get("in_contact")
    for name, a in values.items():
        key = keys[name]
        if a.dtype.kind not in "fc":
            continue
        per_frame = a.reshape(len(a), -1)
        nan = np.isnan(per_frame).any(axis=1)
        inf = np.isinf(per_frame).any(axis=1)
        if inf.any():
            out.append(f"key {name!r} has inf at {_frames_text(inf)}")
        if not key.nan:
            if nan.any():
                out.append(f"key {name!r} has NaN at {_frames_text(nan)}")
        elif key.nan == "without contact" and contact is not None:
            bad = nan & contact
            if bad.any():
                out.append(
                    f"key {name!r} is NaN at {_frames_text(bad)} while in_contact is True "
                    "(in-contact frames need a finite value)"
                )
            stray = ~nan & ~inf & ~contact
            if stray.any():
                out.append(
                    f"key {name!r} is finite at {_frames_text(stray)} while in_contact is False "
                    "(schema: NaN without contact)"
                )
    if kind == "push":
        t = values.get("timestamp")
        if t is not None and len(t) > 1:
            with np.errstate(invalid="ignore"):
                back = np.concatenate([[False], ~(np.diff(t) > 0)])
            back &= np.isfinite(t) & np.isfinite(np.roll(t, 1))
            if back.any():
                i = int(np.flatnonzero(back)[0])
                out.append(
                    f"timestamps not strictly increasing at {_frames_text(back)} "
                    f"(t[{i - 1}]={t[i - 1]:.6g} s, t[{i}]={t[i]:.6g} s)"
                )
        z = values.get("zone")
        if z is not None:
            out += _check_zones(z, contact, values.get("stem_location_mm"))
    return out


def outcome_problems(values: dict[str, np.ndarray], meta: dict) -> list[str]:
    """Where a push episode's ``reward`` (within :data:`REWARD_TOLERANCE`), ``terminated`` and
    ``truncated`` are not the env's (:func:`~strawpush.task.outcome.episode_outcome` of its
    stored contact, and its ``meta``'s reference location and finger length)."""
    names = ("in_contact", "stem_location_mm", "reward", "terminated", "truncated")
    if any(k not in values for k in names) or len(values["in_contact"]) == 0:
        return []
    ref, length = meta.get("reference_location_mm"), meta.get("finger_length_mm", 50.0)
    if not all(isinstance(v, (int, float)) for v in (ref, length)):
        ref, length = None, 50.0  # no reference: no reward
    want = episode_outcome(values["in_contact"], values["stem_location_mm"], ref, length)
    out = []
    for name, w in want.items():
        a = values[name]
        with np.errstate(invalid="ignore"):
            bad = ~(np.abs(a - w) <= REWARD_TOLERANCE) if name == "reward" else a != w
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            out.append(
                f"key {name!r} is {a[i]} at {_frames_text(bad)}, but the env's is {w[i]} "
                "(strawpush.task.outcome, of the stored contact)"
            )
    return out


def _check_zones(z: np.ndarray, contact: np.ndarray | None, loc: np.ndarray | None) -> list[str]:
    """Problems of a push item's zone labels: in {0, 1, 2, 3}, 0 exactly without contact (an
    in-contact frame off the membrane has no zone: the message says so), and in contact one of
    the zones (:func:`~strawpush.scene.finger.zone_of`, default finger) within
    :data:`ZONE_TOLERANCE_MM` of the location."""
    out = []
    bad = ~np.isin(z, (0, 1, 2, 3))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        out.append(f"key 'zone' is {int(z[i])} at {_frames_text(bad)} (allowed: 0, 1, 2, 3)")
    if contact is None:
        return out
    g = FingerGeometry()
    zero_in = (z == 0) & contact
    if zero_in.any():
        i = int(np.flatnonzero(zero_in)[0])
        x = np.nan if loc is None else float(loc[i])
        lo, hi = g.x_base * 1000.0, g.x_tip * 1000.0
        hint = (
            f" (stem_location_mm {x:.2f} at frame {i}: off the membrane, {lo:.1f}..{hi:.1f} mm;"
            " the schema has no zone for in-contact frames there)"
        )
        off = np.isfinite(x) and not lo <= x <= hi
        out.append(
            f"key 'zone' is 0 at {_frames_text(zero_in)} while in contact" + (hint if off else "")
        )
    nz_out = (z != 0) & ~contact & ~bad
    if nz_out.any():
        out.append(f"key 'zone' is nonzero at {_frames_text(nz_out)} without contact (must be 0)")
    if loc is None:
        return out
    tol = ZONE_TOLERANCE_MM
    wrong = np.zeros(len(z), dtype=bool)
    for j in np.flatnonzero(contact & ~zero_in & ~bad & np.isfinite(loc)):
        x = float(loc[j])
        wrong[j] = int(z[j]) not in {zone_of(g, (x + d) / 1000.0) for d in (-tol, 0.0, tol)}
    if wrong.any():
        k = int(np.flatnonzero(wrong)[0])
        x = float(loc[k])
        out.append(
            f"key 'zone' is {int(z[k])} at {_frames_text(wrong)} where stem_location_mm "
            f"{x:.2f} mm lies in zone {zone_of(g, x / 1000.0)} (the finger's zones; {tol:g} mm "
            "tolerance at their boundaries)"
        )
    return out


def _frames_text(bad: np.ndarray, unit: str = "frame") -> str:
    """'frame 12' or 'frame 12 (and 3 more frames)' for a boolean per-frame mask."""
    idx = np.flatnonzero(bad)
    s = "s" if len(idx) > 2 else ""
    more = f" (and {len(idx) - 1} more {unit}{s})" if len(idx) > 1 else ""
    return f"{unit} {int(idx[0])}{more}"
