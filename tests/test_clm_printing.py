"""`generate clm`'s printing options: each sample's dots, LEDs and camera mounting drawn."""

from __future__ import annotations

import numpy as np
import pytest

from strawpush.cli import main as cli_main
from strawpush.collect import generate_clm as G
from strawpush.collect.clm_plan import PRINT_FIELDS, ClmConfig, plan_print, plan_sample
from strawpush.collect.clm_print import PrintDraw
from strawpush.collect.clm_rig import CalibrationRig
from strawpush.data.info import dataset_info
from strawpush.data.schema import CLM_KEYS
from strawpush.data.store import Dataset
from strawpush.sim.tactile import TactileRenderer
from strawpush.task.finger import Finger

#: 1 location x 1 face x 3 penetrations = 3 samples in one shard
TINY = ["--locations", "1", "--faces", "0", "--penetrations", "1", "1.5", "2", "--no-progress"]
#: the ranges of the measured set (docs/tactile.md: fixed from the pseudo-real unit's values)
PRINT = [
    "--dot-jitter-range", "0", "0.6", "--dot-size-jitter-range", "0", "0.3",
    "--mounting", "1.6", "1.2", "--led-range", "0.8", "1.2", "--glow-range", "0.7", "1.3",
]  # fmt: skip
#: the ranges that move nothing: the design's image
IDENTITY = [
    "--dot-jitter-range", "0", "0", "--dot-size-jitter-range", "0", "0",
    "--mounting", "0", "0", "--led-range", "1", "1", "--glow-range", "1", "1",
]  # fmt: skip


def _gen(out, *extra: str) -> Dataset:
    assert cli_main(["generate", "clm", "--out", str(out), *TINY, *extra]) == 0
    return Dataset.open(out)


def _only_item(ds: Dataset) -> tuple[dict, dict]:
    ((_, arrays, meta),) = ds.iter_items()
    return arrays, meta


@pytest.fixture(scope="module")
def printed(tmp_path_factory):
    ds = _gen(tmp_path_factory.mktemp("print") / "p", *PRINT)
    return ds, *_only_item(ds)


def test_recorded_draw_is_reproduced_from_the_seed_and_gives_the_image(printed):
    ds, arrays, meta = printed
    cfg = ClmConfig.from_json(ds.info["config"])
    assert cfg.dot_jitter_range_mm == (0.0, 0.6) and cfg.mounting_px == (1.6, 1.2)
    records = meta["print"]
    assert len(records) == len(meta["sample_index"]) == 3
    for k, rec in zip(meta["sample_index"], records, strict=True):
        draw = plan_print(cfg, k)
        assert draw is not None and draw.record() == rec  # the same draw from (seed, k)
        # the record alone makes the sample's untouched image, bit for bit
        d = PrintDraw(**{**rec, "mounting_px": tuple(rec["mounting_px"])})
        style = d.apply(Finger().style())
        i = meta["sample_index"].index(k)
        np.testing.assert_array_equal(
            TactileRenderer(style=style).reference, arrays["reference"][i]
        )
        assert 0 <= rec["dot_jitter_mm"] <= 0.6 and 0 <= rec["dot_size_jitter"] <= 0.3
        assert abs(rec["mounting_px"][0]) <= 1.6 and abs(rec["mounting_px"][1]) <= 1.2
        assert 0.8 <= rec["led_scale"] <= 1.2 and 0.7 <= rec["glow_scale"] <= 1.3
    # the pressed image is that style's render of the press
    rig = CalibrationRig()
    plan, _ = plan_sample(cfg, 1)
    rig.set_stiffness(plan.stiffness)
    res = rig.press(plan.location_mm / 1000, 0.0, plan.penetration_mm / 1000)
    style = plan_print(cfg, 1).apply(Finger().style())  # type: ignore[union-attr]
    i = meta["sample_index"].index(1)
    np.testing.assert_array_equal(
        TactileRenderer(style=style).render(res.travel), arrays["tactile"][i]
    )
    ranges = dataset_info(ds.root)["print_ranges"]
    lo, hi = ranges["led_scale"]
    assert lo == min(r["led_scale"] for r in records) and hi == max(r["led_scale"] for r in records)
    assert set(ranges) == {
        "dot_jitter_mm", "dot_size_jitter", "mounting_u_px", "mounting_v_px", "led_scale",
        "glow_scale",
    }  # fmt: skip


def test_two_samples_differ_in_every_drawn_field_and_in_their_dots(printed):
    _, arrays, meta = printed
    a, b = meta["print"][0], meta["print"][1]
    assert set(a) == set(b) == set(PrintDraw._fields)
    for name in a:
        assert a[name] != b[name], name
    assert not np.array_equal(arrays["reference"][0], arrays["reference"][1])
    # each sample prints its own dots: their rest positions differ
    st = [PrintDraw(**{**r, "mounting_px": None}).apply(Finger().style()) for r in (a, b)]
    r0, r1 = (TactileRenderer(style=s).dots.rest for s in st)
    assert np.abs(r0 - r1).max() > 1e-5


def test_each_option_draws_alone_and_leaves_the_other_draws_as_they_were():
    base = ClmConfig(random_angles_deg=10.0, stiffness_range=(50.0, 75.0), lighting=0.2)
    full = base.replace(
        dot_jitter_range_mm=(0.0, 0.6),
        dot_size_jitter_range=(0.0, 0.3),
        mounting_px=(1.6, 1.2),
        led_range=(0.8, 1.2),
        glow_range=(0.7, 1.3),
    )
    assert plan_print(base, 0) is None
    for k in range(4):
        assert plan_sample(base, k)[0] == plan_sample(full, k)[0]
        every = plan_print(full, k)
        assert every is not None
        only_led = plan_print(base.replace(led_range=(0.8, 1.2)), k)
        assert only_led == PrintDraw(None, None, None, None, every.led_scale, None)
        only_size = plan_print(base.replace(dot_size_jitter_range=(0.0, 0.3)), k)
        assert only_size == PrintDraw(None, every.dot_size_jitter, every.dot_seed, None, None, None)
    seeds = {plan_print(full, k).dot_seed for k in range(20)}  # type: ignore[union-attr]
    assert len(seeds) == 20  # a fresh print per sample


def test_mounting_moves_the_principal_point_inside_its_range():
    st = Finger().style()  # the dense dots: principal point on the bottom edge (v = 1)
    up = PrintDraw(None, None, None, (1.0, -0.64), None, None).apply(st)
    assert up.principal_u == pytest.approx(0.5 + 1 / 64) and up.principal_v == pytest.approx(0.99)
    down = PrintDraw(None, None, None, (-1.0, 0.5), None, None).apply(st)
    assert down.principal_v == 1.0 and down.principal_u == pytest.approx(0.5 - 1 / 64)
    assert PrintDraw(None, None, None, None, None, None).apply(st) == st


def test_default_and_ranges_that_move_nothing_give_todays_set_bit_for_bit(tmp_path, printed):
    plain = _gen(tmp_path / "plain")
    assert not set(PRINT_FIELDS) & set(plain.info["config"])  # the config reads as before
    a, meta = _only_item(plain)
    assert "print" not in meta
    assert np.all(a["reference"] == TactileRenderer(style=Finger().style()).reference)
    same, meta_same = _only_item(_gen(tmp_path / "same", *IDENTITY))
    assert len(meta_same["print"]) == 3
    for k in CLM_KEYS:
        np.testing.assert_array_equal(a[k], same[k], err_msg=k)
    # the pseudo-real finger without the options: the unit's own printing, no draw
    pr = ClmConfig(locations=1, faces_deg=(0.0,), finger=Finger(unit="pseudo_real"))
    assert plan_print(pr, 0) is None
    row, extra = G.make_sample(CalibrationRig(membrane=pr.finger.membrane_config()), pr, 0)
    assert "print" not in extra
    _, arrays, _ = printed
    assert not np.array_equal(row["reference"], arrays["reference"][0])


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--dot-jitter-range", "0", "3"], "must be in [0, 2] mm, got 3 (--dot-jitter-range)"),
        (["--dot-jitter-range", "0.6", "0"], "dot_jitter_range_mm needs LO <= HI"),
        (["--dot-size-jitter-range", "0", "0.5"], "[0, 0.3]"),
        (["--mounting", "5", "1"], "must be in [0, 4] tactile px, got 5 (--mounting)"),
        (["--mounting", "-1", "1"], "--mounting"),
        (["--led-range", "0.1", "1"], "must be in [0.3, 3]"),
        (["--led-range", "1.2", "0.8"], "led_range needs LO <= HI"),
        (["--glow-range", "0", "4"], "(--glow-range)"),
    ],
)
def test_out_of_range_printing_is_refused_naming_the_option_and_range(
    tmp_path, capsys, argv, needle
):
    out = tmp_path / "bad"
    try:  # argparse (a flag's form) or the config refuses it
        code = cli_main(["generate", "clm", "--out", str(out), *TINY, *argv])
    except SystemExit as e:
        code = e.code
    assert code == 2
    err = capsys.readouterr().err
    assert needle in err and "error" in err
    assert not (out / "shards").exists() or not any((out / "shards").iterdir())
