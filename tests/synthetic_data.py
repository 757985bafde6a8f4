"""Small synthetic datasets written item by item, shaped like the generators' output.

Shared by the dataset, torch-dataset and model tests (``tests/`` is on ``sys.path`` under pytest);
the fixtures built on them live in ``conftest.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from strawpush.data import Dataset
from strawpush.data.stats import compute_stats
from strawpush.scene.finger import FingerGeometry, zone_of
from strawpush.task.outcome import episode_outcome

FPS = 60.0
GEOM = FingerGeometry()
ZONE_U = {1: 0.70, 2: 0.30, 3: 0.50}


#: the finger the synthetic sets record (their images are drawn by hand, not rendered: the old
#: finger's names, so that a model trained on them meets the default finger as another one)
SYNTHETIC_FINGER = {"membrane": "pins", "dots": "pins", "renderer": "analytic"}
#: a ``trained_on`` record that names no loop and no finger (hand-made checkpoints)
NO_CONDITIONS = {
    "version": 1,
    "delay": None,
    "delay_profile": None,
    "finger": None,
    "mixed": [],
    "folders": [],
}


def learner_arrays(contact: np.ndarray, loc: np.ndarray) -> dict[str, np.ndarray]:
    """A push episode's learner keys for its contact: no reference location (reward 0), the
    env's end flags, a small steady action, 0.5 ms a decision, no controller estimate and no
    neighbour touching the finger."""
    n = len(contact)
    return {
        "neighbour_force": np.zeros(n, np.float32),
        "neighbour_location_mm": np.full(n, np.nan, np.float32),
        "action_residual_rate": np.where(np.arange(n) < n - 1, 0.1, 0.0),
        "compute_ms": np.where(np.arange(n) < n - 1, 0.5, 0.0).astype(np.float32),
        "controller_estimate_mm": np.full(n, np.nan, np.float32),
        **episode_outcome(contact, loc, None, 50.0),
    }


def push_episode(n: int, first_contact: int, zone: int, disp_mm: float, last_contact: int = -1):
    """One push episode shaped like a simulated one: frames at 1/60 s, smooth poses, contact
    from ``first_contact`` to ``last_contact`` (inclusive; -1: to the end), the stem sliding
    ``disp_mm`` (max |s - s0|) along the finger from the zone's nominal location.

    The tactile image of frame k is ``(k + 3 * channel) % 256`` everywhere, so a test can read
    the frame index back from a sample.
    """
    k = np.arange(n)
    t = k / FPS
    last = n - 1 if last_contact < 0 else last_contact
    contact = (k >= first_contact) & (k <= last)
    ee = np.zeros((n, 6))
    ee[:, 0] = 0.4 + 0.05 * t
    ee[:, 1] = 0.1 * np.sin(t)
    ee[:, 2] = 0.3 + 0.01 * t**2
    ee[:, 5] = 0.2 * t
    planned = ee + 0.001
    twist = np.gradient(ee, 1.0 / FPS, axis=0)
    s0 = (GEOM.x_base + ZONE_U[zone] * GEOM.length) * 1000.0
    m = max(last - first_contact, 1)
    frac = np.clip((k - first_contact) / m, 0.0, 1.0)
    loc = np.where(contact, s0 + disp_mm * frac, np.nan).astype(np.float32)
    zones = np.array(
        [zone_of(GEOM, float(x) / 1000.0) if c else 0 for x, c in zip(loc, contact, strict=True)],
        dtype=np.int8,
    )
    img = np.empty((n, 64, 64, 3), dtype=np.uint8)
    for c in range(3):
        img[..., c] = ((k + 3 * c) % 256)[:, None, None]
    return {
        "timestamp": t,
        "tactile": img,
        "ee_pose": ee,
        "planned_pose": planned,
        "twist": twist,
        "stem_location_mm": loc,
        "in_contact": contact,
        "zone": zones,
        "contact_force": np.where(contact, 0.5 + frac, 0.0).astype(np.float32),
        **learner_arrays(contact, loc),
    }


#: (frames, first contact frame, zone, displacement mm) of the default synthetic push set
PUSH_EPISODES = [
    (60, 10, 1, 4.0),
    (80, 20, 2, 8.0),
    (100, 15, 3, 2.0),
    (120, 30, 1, 10.0),
    (140, 25, 2, 6.0),
    (90, 12, 3, 3.0),
]


def make_push(root: Path, episodes=PUSH_EPISODES, stats: bool = True, zone_attr: bool = True):
    ds = Dataset.create(root, "push", {"synthetic": True, **SYNTHETIC_FINGER}, fps=FPS)
    for i, (n, fc, z, d) in enumerate(episodes):
        attrs = {"seed": i, **({"initial_zone": z} if zone_attr else {})}
        ds.write_item(i, push_episode(n, fc, z, d), attrs)
    if stats:
        ds.write_stats(compute_stats(ds))
    return ds


def clm_shard(n: int, seed: int):
    rng = np.random.default_rng(seed)
    loc = rng.uniform(GEOM.x_base * 1000 + 1, GEOM.x_tip * 1000 - 1, n).astype(np.float32)
    ref = np.full((n, 64, 64, 3), 100, dtype=np.uint8)
    tac = ref.copy()
    for i in range(n):  # a bright blob at a row set by the location
        r = int((loc[i] - GEOM.x_base * 1000) / (GEOM.length * 1000) * 63)
        tac[i, r, :, :] = 200
    return {
        "tactile": tac,
        "reference": ref,
        "location_mm": loc,
        "penetration_mm": rng.uniform(0.5, 3.0, n).astype(np.float32),
        "force": rng.uniform(0.1, 2.0, n).astype(np.float32),
        "face_deg": rng.choice([-40.0, 0.0, 40.0], n).astype(np.float32),
        "rod_angle_deg": np.zeros(n, np.float32),
        "membrane_stiffness": np.full(n, 300.0, np.float32),
    }


def make_clm(root: Path, shards=(20, 20, 10), stats: bool = True):
    ds = Dataset.create(root, "clm", {"synthetic": True, **SYNTHETIC_FINGER})
    for i, n in enumerate(shards):
        ds.write_item(i, clm_shard(n, i), {"seed": i})
    if stats:
        ds.write_stats(compute_stats(ds))
    return ds


def copy_last_tfm():
    """A TFM whose every prediction is the last frame: no residual, no change gain."""
    import torch

    from strawpush.models.tfm import TFM

    m = TFM(context=4, horizon=10, enc_channels=(4, 8), hidden=(8,), dec_channels=(8, 4))
    with torch.no_grad():
        for t in (m.out.weight, m.out.bias, m.gain.weight, m.gain.bias, m.g0):
            t.zero_()
    return m.eval()
