"""The tactile image backends: the dense dot pattern, the offscreen (OpenGL) renderer, bad input.

The offscreen tests need an OpenGL context without a display (MUJOCO_GL=egl or osmesa); they skip,
saying why, where none can be made.
"""

from __future__ import annotations

import numpy as np
import pytest

from strawpush.core.errors import ConfigError
from strawpush.scene.finger import FingerGeometry
from strawpush.sim.dots import DotField
from strawpush.sim.render_offscreen import OffscreenTactileRenderer
from strawpush.sim.tactile import TactileRenderer, TactileStyle
from strawpush.task.finger import Finger


def _offscreen(style: TactileStyle | None = None) -> OffscreenTactileRenderer:
    try:
        return OffscreenTactileRenderer(style=style)
    except ConfigError as e:
        if "needs an offscreen OpenGL context" in str(e):
            pytest.skip(f"no offscreen OpenGL context on this machine: {e}")
        raise


def _bump(n_pins: int = 70, row: int = 5, col: int = 3, depth: float = 1e-3) -> np.ndarray:
    g = FingerGeometry()
    pins = g.pins()
    d2 = (pins.row - row) ** 2 + (pins.col - col) ** 2
    return depth * np.exp(-d2 / 2.0)


def _centroids(img: np.ndarray, uv: np.ndarray, h: int = 2) -> np.ndarray:
    """Intensity centroids in (2h+1)^2 windows at ``uv``."""
    g = img.astype(float).mean(-1)
    g = np.maximum(g - np.percentile(g, 30), 0.0)
    ys, xs = np.mgrid[-h : h + 1, -h : h + 1] + 0.5
    out = np.full((len(uv), 2), np.nan)
    for i, (u, v) in enumerate(uv):
        iu, iv = int(u), int(v)
        if h <= iu < img.shape[1] - h and h <= iv < img.shape[0] - h:
            w = g[iv - h : iv + h + 1, iu - h : iu + h + 1]
            out[i] = ((w * (xs + iu)).sum() / w.sum(), (w * (ys + iv)).sum() / w.sum())
    return out


def _push(zone: int, membrane: str = "pins") -> tuple[np.ndarray, np.ndarray]:
    """(pin displacements (frames, 70, 3), contact force per frame) of an open-loop linear
    push."""
    from strawpush.task.push import PushTask, TaskOptions  # the task layer: test-only use

    task = PushTask(TaskOptions(zone=zone, finger={"membrane": membrane}))
    disp, force = [], []
    while task.k < task.trajectory.n_steps:
        force.append(task.step(0.0).contact.force)
        disp.append(task.physics.pin_displacement())
    return np.array(disp), np.array(force)


# --- the dense pattern ------------------------------------------------------------------------
def test_dense_pattern_has_enough_dots_over_the_whole_half_cone():
    r = TactileRenderer(style=TactileStyle())
    g = r.geometry
    assert r.n_dots >= 120
    assert r.n_markers == 70  # the physical degrees of freedom stay the pins
    x = r.dots.x
    assert x.min() < g.x_base + 0.1 * g.length and x.max() > g.x_tip - 0.1 * g.length
    assert r.dots.theta.min() < -np.deg2rad(70) and r.dots.theta.max() > np.deg2rad(70)


def test_dense_field_interpolates_the_pins_bilinearly():
    g = FingerGeometry()
    field = DotField(g, TactileStyle(deadband=0.0, pin_length=0.0))
    pins = g.pins()
    # a field linear in (axial position, angle) inside the pin grid is reproduced exactly
    q = 1e-3 * (pins.position[:, 0] - g.x_base) / g.length + 1e-4 * pins.theta
    inside = (field.x >= g.row_x()[0]) & (field.x <= g.row_x()[-1])
    inside &= np.abs(field.theta) <= g.theta_max
    moved = field.rest - field.positions(q)  # inward along the normal by the travel
    travel = np.einsum("ij,ij->i", moved, field.normal)
    want = 1e-3 * (field.x - g.x_base) / g.length + 1e-4 * field.theta
    np.testing.assert_allclose(travel[inside], want[inside], atol=1e-12)


def test_displacement_along_the_normal_equals_travel():
    r = TactileRenderer()
    q = _bump()
    disp = -q[:, None] * r.geometry.pins().normal  # inward = minus the outward normal
    np.testing.assert_allclose(r.dots.positions(disp), r.dots.positions(q), atol=1e-15)
    assert np.array_equal(r.render(disp), r.render(q))


def test_untouched_dense_membrane_is_the_reference():
    r = TactileRenderer(style=TactileStyle())
    assert np.array_equal(r.render(np.full(70, 2e-6)), r.reference)
    assert not np.array_equal(r.render(_bump()), r.reference)


@pytest.mark.parametrize("membrane", ["pins", "shear"])
def test_dense_zone1_changes_at_least_half_the_pixels_of_zone2(membrane):
    """Measured (experiments/renderer_agreement.py): 0.55 with the pins membrane, 0.69 with the
    shear membrane."""
    r = TactileRenderer(style=TactileStyle())
    ref = r.reference.astype(int)
    frac = {}
    for zone in (1, 2):
        disp, _ = _push(zone, membrane)
        imgs = np.array([r.render(q) for q in disp]).astype(int)
        frac[zone] = float((np.abs(imgs - ref).max(-1) > 10).mean((1, 2)).max())
    assert frac[1] >= 0.5 * frac[2], frac


# --- bad input --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"pattern": "dense", "dot_rows": 5, "dot_cols": 5}, "[120, 4096]"),
        ({"pattern": "dense", "dot_rows": 100}, "[2, 64]"),
        ({"size": 8}, "[16, 512]"),
        ({"pattern": "hexagonal"}, "pins, dense"),
        ({"projection": "pinhole"}, "equidistant, equisolid, orthographic"),
    ],
)
def test_bad_style_is_a_config_error_naming_the_range(kwargs, words):
    with pytest.raises(ConfigError, match=words.replace("[", r"\[").replace("]", r"\]")):
        TactileStyle(**kwargs)


def test_unknown_backend_lists_the_choices():
    geom, style = FingerGeometry(), TactileStyle()
    with pytest.raises(ConfigError, match="analytic, offscreen"):
        Finger(renderer="vulkan")
    assert isinstance(Finger(renderer="analytic").make_renderer(geom, style), TactileRenderer)


def test_bad_travel_and_supersample():
    r = TactileRenderer(style=TactileStyle())
    with pytest.raises(ConfigError, match="NaN"):
        r.render(np.full(70, np.nan))
    with pytest.raises(ConfigError, match=r"\(70,\)"):
        r.render(np.zeros(69))
    with pytest.raises(ConfigError, match=r"supersample must be in \[1, 8\]"):
        OffscreenTactileRenderer(supersample=0)


# --- offscreen backend ------------------------------------------------------------------------
@pytest.mark.parametrize("style", [TactileStyle.pins(), TactileStyle()], ids=["pins", "dense"])
def test_offscreen_dot_centroids_agree_with_analytic(style):
    a, b = TactileRenderer(style=style), _offscreen(style)
    for q in (np.zeros(70), _bump(), _bump(row=8, col=3, depth=6e-4)):
        ia, ib = a.render(q), b.render(q)
        assert ib.shape == (style.size, style.size, 3) and ib.dtype == np.uint8
        uv = a.lens.project(a.dots.positions(q))
        dist = np.linalg.norm(uv[:, None] - uv[None], axis=-1)
        np.fill_diagonal(dist, np.inf)
        h = 2 if style.pattern == "pins" else 1  # the dense dots are ~3 px apart
        keep = dist.min(1) >= 2 * h - 0.5  # windows holding one dot
        err = np.linalg.norm(_centroids(ia, uv, h) - _centroids(ib, uv, h), axis=1)[keep]
        err = err[np.isfinite(err)]
        assert len(err) >= 10
        assert err.max() < 0.5, err.max()


def test_offscreen_untouched_membrane_is_its_reference_and_noise_is_seeded():
    b = _offscreen(TactileStyle(noise_std=2.0))
    with pytest.raises(ConfigError, match="Generator"):
        b.render(np.zeros(70))
    x = b.render(np.zeros(70), rng=np.random.default_rng(1))
    y = b.render(np.zeros(70), rng=np.random.default_rng(1))
    assert np.array_equal(x, y)
    clean = _offscreen()
    assert np.array_equal(clean.render(np.full(70, 2e-6)), clean.reference)


def test_offscreen_clm_reading_agrees_with_analytic_over_pushes():
    """The shipped CLM on both backends' images of every in-contact frame of the zone 1-3
    open-loop pushes (the frames of experiments/renderer_agreement.py; docs/tactile.md)."""
    pytest.importorskip("torch")
    from strawpush.control.perception import ContactEstimator  # loads torch

    a, b = TactileRenderer(style=TactileStyle.pins()), _offscreen(TactileStyle.pins())
    clm = ContactEstimator()
    diff, loaded = [], []
    for zone in (1, 2, 3):
        disp, force = _push(zone)
        c = force > 1e-3
        la = clm.locate_mm(np.array([a.render(q) for q in disp[c]]), a.reference)
        lb = clm.locate_mm(np.array([b.render(q) for q in disp[c]]), b.reference)
        diff.append(np.abs(la - lb))
        loaded.append(np.abs(la - lb)[force[c] > 0.1])
    every, pressed = np.concatenate(diff), np.concatenate(loaded)
    # measured: median 0.32 mm; force > 0.1 N: p95 1.33, max 1.56 mm (zone 1, the crowded tip)
    assert np.median(every) < 0.5, np.median(every)
    assert np.percentile(pressed, 95) < 1.5 and pressed.max() < 2.0, np.sort(pressed)[-5:]


@pytest.mark.parametrize("style", [TactileStyle.pins(), TactileStyle()], ids=["pins", "dense"])
def test_both_backends_render_the_shear_membranes_displacement_field(style):
    """The shear membrane's (70, 3) marker field (normal + tangential): its shear moves the
    dots along the membrane, and both backends draw them at the same place."""
    disp, force = _push(3, membrane="shear")
    k = int(np.argmax(force))
    field = disp[k]
    g = FingerGeometry()
    normal = g.pins().normal
    travel = -np.einsum("ij,ij->i", field, normal)
    shear = field + travel[:, None] * normal
    assert np.abs(shear).max() > 5e-5  # the push sheared the membrane (~0.1 mm)
    a, b = TactileRenderer(style=style), _offscreen(style)
    moved = a.dots.positions(field) - a.dots.positions(travel)
    want = a.dots.at_dots(shear)
    np.testing.assert_allclose(moved, want, atol=1e-12)  # the tangential part, as it is
    assert not np.array_equal(a.render(field), a.render(travel))
    uv = a.lens.project(a.dots.positions(field))
    dist = np.linalg.norm(uv[:, None] - uv[None], axis=-1)
    np.fill_diagonal(dist, np.inf)
    h = 2 if style.pattern == "pins" else 1
    keep = dist.min(1) >= 2 * h - 0.5
    ia, ib = a.render(field), b.render(field)
    err = np.linalg.norm(_centroids(ia, uv, h) - _centroids(ib, uv, h), axis=1)[keep]
    err = err[np.isfinite(err)]
    assert len(err) >= 10 and err.max() < 0.5, err.max()
    assert not np.array_equal(ib, b.render(travel))
