"""strawpush bench: a tiny benchmark writes its tables, resumes, and refuses a changed config."""

import json

import numpy as np
import pytest

from strawpush.bench.experiments import BenchConfig, Case, cases_for, trial_options
from strawpush.bench.metrics import METRIC_KEYS
from strawpush.bench.report import aggregate
from strawpush.bench.run import run_bench
from strawpush.cli import main
from strawpush.core.errors import ConfigError, DatasetError


def test_cases_and_trial_variation():
    assert [c.zone for c in cases_for(["I"])] == [1, 2, 3]
    assert {c.trajectory for c in cases_for(["II"])} == {"linear", "circular"}
    assert {c.scene for c in cases_for(["III"])} == {"cluster"}
    with pytest.raises(ConfigError, match="unknown table"):
        cases_for(["IV"])
    cfg = BenchConfig()
    case = Case("I", "single", "linear", 2)
    a, b = trial_options(case, 0, cfg), trial_options(case, 1, cfg)
    assert a == trial_options(case, 0, cfg)  # seeded: every controller sees the same trial
    assert a.contact_offset != b.contact_offset and abs(a.contact_offset) <= 1e-3


def test_aggregate_leaves_out_marked_trials():
    zeros = dict.fromkeys(METRIC_KEYS, 0.0)  # a trial record holds every metric

    def rec(status, md):
        m = {"max_displacement_mm": md}
        return {
            "case": "c",
            "table": "I",
            "scene": "single",
            "trajectory": "linear",
            "zone": 1,
            "controller": "pd",
            "status": status,
            "gt": zeros | m,
            "clm": zeros | m,
        }

    rows = aggregate([rec("ok", 2.0), rec("ok", 4.0), rec("untouched", 100.0)])
    assert rows[0]["ok"] == 2 and rows[0]["untouched"] == 1
    assert rows[0]["gt_max_displacement_mm_mean"] == pytest.approx(3.0)
    assert rows[0]["gt_max_displacement_mm_std"] == pytest.approx(1.0)


def test_bench_settings_take_the_one_grammar(tmp_path, capsys):
    """``bench --set`` reads ``CTRL.KEY=VALUE`` as every other --set does: a key given twice is
    refused (it used to let the last one win silently)."""

    argv = ["bench", "--out", str(tmp_path / "b"), "--set", "pd.kp=12", "--set", "pd.kp=20"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "pd.kp is given twice" in err and "--set" in err


def test_tiny_bench_writes_results_resumes_and_refuses_other_config(tmp_path):
    out = tmp_path / "b"
    cfg = BenchConfig(controllers={"open_loop": {}, "pd": {}}, trials=1)
    res = run_bench(out, cfg, tables=["I"], zones=[3], progress=False, quiet=True)
    rows = {r["controller"]: r for r in res["rows"]}
    assert set(rows) == {"open_loop", "pd"}
    ol, pd = rows["open_loop"], rows["pd"]
    assert ol["gt_max_displacement_mm_mean"] > 10.0  # the open-loop stem slides
    assert pd["gt_max_displacement_mm_mean"] < ol["gt_max_displacement_mm_mean"]
    assert ol["gt_action_integral_rad_mean"] == 0.0 and pd["gt_action_integral_rad_mean"] > 0
    # the CLM-based figures measure the same slide, within a couple of mm
    assert abs(ol["clm_max_displacement_mm_mean"] - ol["gt_max_displacement_mm_mean"]) < 3.0
    for f in ("table.md", "results.json", "trials.csv", "plots/I_single_linear_zone3.png"):
        assert (out / f).stat().st_size > 0
    assert "| I | single | linear | 3 | pd | 1/1 |" in (out / "table.md").read_text()
    (cmp,) = res["comparisons_gt"]  # PD against open loop, one pair: no interval yet
    assert (cmp["a"], cmp["b"], cmp["n"], cmp["verdict"]) == (
        "pd",
        "open_loop",
        1,
        "too few trials",
    )
    assert "| pd vs open_loop | 1 |" in (out / "table.md").read_text()
    # resume: finished trials are not run again
    trial = out / "trials" / "I_single_linear_zone3_pd_0.json"
    assert json.loads(trial.read_text())["backend"] == "onnxruntime"  # what the timings ran on
    mtime = trial.stat().st_mtime_ns
    res2 = run_bench(out, cfg, tables=["I"], zones=[3], progress=False, quiet=True, plots=False)
    assert trial.stat().st_mtime_ns == mtime
    assert json.loads(json.dumps(res2["rows"])) == json.loads(json.dumps(res["rows"]))
    with pytest.raises(DatasetError, match="another configuration"):  # other pd gains
        run_bench(
            out,
            BenchConfig(controllers={"pd": {"kp": 5.0}}, trials=1),
            tables=["I"],
            zones=[3],
            progress=False,
            quiet=True,
        )


def test_bench_cli_bad_input(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["bench", "--controllers", "mpc", "--out", str(tmp_path)])
    assert main(["bench", "--controllers", "pd", "--set", "pd.gain=1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "unknown key(s) pd.gain" in err and err.rstrip().endswith("(--set)")
    assert (
        main(["bench", "--controllers", "dfpc", "--set", "dfpc.kp=[1,2]", "--out", str(tmp_path)])
        == 2
    )
    assert "one gain per horizon step" in capsys.readouterr().err
    assert not np.any([p.suffix == ".json" for p in tmp_path.glob("trials/*")])


def test_sweep_points_grid_random_couple():
    from strawpush.bench.sweep import sweep_points

    pts = sweep_points(
        ["pd.kp=5,10", "scene.membrane_stiffness=50,60"], couple=["pd.kd=pd.kp*0.125"]
    )
    assert len(pts) == 4 and {p["pd.kd"] for p in pts} == {0.625, 1.25}
    r = sweep_points(ranges=["pd.kp=1:100:log"], n_random=20, seed=3)
    assert len(r) == 20 and all(1 <= p["pd.kp"] <= 100 for p in r)
    assert r == sweep_points(ranges=["pd.kp=1:100:log"], n_random=20, seed=3)
    with pytest.raises(ConfigError, match="not both"):
        sweep_points(["pd.kp=1"], ["pd.kp=1:2"], 3)
    with pytest.raises(ConfigError, match="lo < hi"):
        sweep_points(ranges=["pd.kp=5:1"], n_random=2)


def test_sweep_ranks_gains_by_the_objective(tmp_path):
    from strawpush.bench.sweep import run_sweep, sweep_points

    pts = sweep_points(["pd.kp=0,20"], couple=["pd.kd=pd.kp*0.125"])
    base = BenchConfig(controllers={"pd": {}}, trials=1, seed=100)
    res = run_sweep(tmp_path / "s", "pd", pts, base, tables=["I"], zones=[3], progress=False)
    best, worst = res["points"]
    # kp = 0 is open loop: more slide than PD at kp = 20
    assert best["params"]["pd.kp"] == 20 and worst["params"]["pd.kp"] == 0
    assert best["objective"] < 0.6 * worst["objective"]
    assert "| 1 | 20 | 2.5 |" in (tmp_path / "s" / "sweep.md").read_text()
    with pytest.raises(ConfigError, match=r"sweep point 0 .*neither scene nor a controller"):
        run_sweep(tmp_path / "t", "pd", [{"dfpc.kp": 1}], base, tables=["I"], zones=[3])
    # an objective no trial reports: refused before any trial runs (it used to fail at the end)
    with pytest.raises(ConfigError, match="objective must be one of max_displacement_mm"):
        run_sweep(tmp_path / "o", "pd", pts, base, objective="max_disp", zones=[3])
    assert not (tmp_path / "o").exists()


def test_sweep_runs_its_trials_under_the_given_loop_delay(tmp_path):
    from strawpush.bench.sweep import run_sweep
    from strawpush.core.delays import delay_from

    pts = [{"pd.kp": 20.0, "pd.kd": 2.5}]
    kw = {"tables": ["I"], "zones": [3], "progress": False}
    ideal = run_sweep(tmp_path / "i", "pd", pts, BenchConfig(trials=1, seed=100), **kw)
    lab_cfg = BenchConfig(trials=1, seed=100, delay=delay_from("lab").to_dict())
    lab = run_sweep(tmp_path / "l", "pd", pts, lab_cfg, **kw)
    (rec,) = [json.loads(f.read_text()) for f in (tmp_path / "l").rglob("trials/*.json")]
    assert rec["delay"]["sensing_frames"] == 2 and rec["delay"]["compute_frames"] == 2
    # PD reacting 4 frames late holds the stem worse than in the ideal loop
    assert lab["points"][0]["objective"] > ideal["points"][0]["objective"] + 0.3
    # gains past the horizon under the delay: refused before anything is written
    late = [{"dfpc.profile": "uniform", "dfpc.kp_sum": 10.0}]
    with pytest.raises(ConfigError, match="past its horizon"):
        run_sweep(tmp_path / "d", "dfpc", late, lab_cfg, **kw)
    assert not (tmp_path / "d").exists()


def test_bench_adds_a_controller_to_a_finished_folder(tmp_path):
    out = tmp_path / "b"
    kw = {"tables": ["I"], "zones": [3], "progress": False, "quiet": True, "plots": False}
    run_bench(out, BenchConfig(controllers={"open_loop": {}}, trials=1), **kw)
    res = run_bench(out, BenchConfig(controllers={"open_loop": {}, "pd": {}}, trials=1), **kw)
    assert {r["controller"] for r in res["rows"]} == {"open_loop", "pd"}
    with pytest.raises(DatasetError, match="seed"):
        run_bench(out, BenchConfig(controllers={"pd": {}}, trials=1, seed=5), **kw)


def test_a_trial_that_never_touches_the_stem_is_marked_not_averaged(tmp_path):
    # no push: the finger waits next to the stem and never touches it
    cfg = BenchConfig(controllers={"open_loop": {}}, trials=1, scene={"distance": 0.0})
    res = run_bench(
        tmp_path / "b", cfg, tables=["I"], zones=[3], progress=False, quiet=True, plots=False
    )
    (row,) = res["rows"]
    assert row["untouched"] == 1 and row["ok"] == 0
    assert np.isnan(row["gt_max_displacement_mm_mean"])
    assert (
        "| I | single | linear | 3 | open_loop | 0/1 | - |"
        in (tmp_path / "b" / "table.md").read_text()
    )
    with pytest.raises(ConfigError, match="unknown scene settings"):
        BenchConfig(scene={"zone": 2})


def test_trials_are_bounded_before_anything_is_planned(tmp_path, capsys):
    from strawpush.bench.experiments import MAX_TRIALS

    with pytest.raises(ConfigError, match=rf"trials must be in \[1, {MAX_TRIALS}\]") as e:
        BenchConfig(trials=100_000_000)
    assert e.value.param == "trials"
    out = tmp_path / "b"
    assert main(["bench", "--trials", "100000000", "--out", str(out)]) == 2
    assert "(--trials)" in capsys.readouterr().err
    assert not out.exists()


def test_library_errors_name_the_parameter_the_cli_the_flag(tmp_path, capsys):
    with pytest.raises(ConfigError) as e:
        BenchConfig().with_settings({"kp": 3})
    assert e.value.param == "settings" and "--" not in str(e.value)
    assert main(["bench", "--set", "kp=3", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "give scene.KEY or CTRL.KEY" in err and err.rstrip().endswith("(--set)")
    assert main(["sweep", "pd", "--grid", "x", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.rstrip().endswith("(--grid)")


def test_the_oracle_rows_are_marked_privileged_everywhere(tmp_path):
    out = tmp_path / "b"
    cfg = BenchConfig(controllers={"open_loop": {}, "oracle_dfpc": {}}, trials=1)
    res = run_bench(out, cfg, tables=["I"], zones=[3], progress=False, quiet=True, plots=False)
    rows = {r["controller"]: r for r in res["rows"]}
    assert rows["oracle_dfpc"]["privileged"] is True and "privileged" not in rows["open_loop"]
    assert res["privileged"] == ["oracle_dfpc"]
    ol = rows["open_loop"]["gt_max_displacement_mm_mean"]
    assert rows["oracle_dfpc"]["gt_max_displacement_mm_mean"] < 0.5 * ol
    md = (out / "table.md").read_text()
    assert "| oracle_dfpc - privileged (sim only) | 1/1 |" in md
    assert "oracle_dfpc / open loop (disp.), privileged (sim only)" in md
    csv = (out / "trials.csv").read_text().splitlines()
    assert csv[0].startswith("table,case,controller,privileged,")
    assert any(",oracle_dfpc,1," in line for line in csv) and any(
        ",open_loop,0," in line for line in csv
    )
    trial = json.loads((out / "trials" / "I_single_linear_zone3_oracle_dfpc_0.json").read_text())
    assert trial["privileged"] is True and 0 < trial["rollout_ms_mean"] < 200
    assert trial["backend"] == "simulator"


def test_bench_delay_is_recorded_refused_on_resume_and_checked_against_dfpc(tmp_path, capsys):
    from strawpush.bench.run import bench_config

    late = {"dfpc.profile": "late", "dfpc.kp_sum": 10.0, "dfpc.kd_sum": 1.25}  # t+6 .. t+10
    with pytest.raises(ConfigError, match="a delay longer than d-FPC's horizon") as e:
        bench_config(["dfpc"], late, delay={"sensing_frames": 1})
    assert e.value.param == "delay"
    with pytest.raises(ConfigError, match="a delay longer than d-FPC's horizon"):
        bench_config(["dfpc"], delay={"sensing_frames": 6})  # the default gains: t+1 .. t+5
    assert bench_config(["dfpc"], delay="lab").delay.sensing_frames == 2
    assert bench_config(["pd"], delay="ideal").delay is None  # ideal: not recorded
    out = tmp_path / "b"
    kw = {"tables": ["I"], "zones": [3], "progress": False, "quiet": True, "plots": False}
    cfg = bench_config(["pd"], trials=1, delay={"sensing_frames": 2})
    res = run_bench(out, cfg, **kw)
    assert res["delay"]["sensing_frames"] == 2 and res["config"]["delay"]["sensing_frames"] == 2
    saved = json.loads((out / "bench_config.json").read_text())
    assert saved["config"]["delay"]["sensing_frames"] == 2
    trial = json.loads((out / "trials" / "I_single_linear_zone3_pd_0.json").read_text())
    assert trial["delay"]["sensing_frames"] == 2
    for other in (None, {"sensing_frames": 3}):
        with pytest.raises(DatasetError, match="delay"):
            run_bench(out, bench_config(["pd"], trials=1, delay=other), **kw)
    args = ["bench", "--controllers", "dfpc", "--delay", "lab", "--out", str(out)]
    assert main([*args, "--set", 'dfpc.profile="late"', "--set", "dfpc.kp_sum=10"]) == 2
    assert "a delay longer than d-FPC's horizon" in capsys.readouterr().err


def test_variants_parse_resolve_and_set_every_trials_scene():
    from strawpush.bench.variants import VARIANTS, parse_variant
    from strawpush.scene.config import MembraneConfig, StemConfig

    assert set(VARIANTS) == {
        "stem_soft",
        "stem_stiff",
        "berry_40g",
        "membrane_soft",
        "membrane_stiff",
        "contact_tip",
    }
    assert parse_variant(None) is None and parse_variant(" ") is None
    v = parse_variant("stem_soft, berry_40g")
    assert v.spec == "stem_soft,berry_40g"
    assert v.resolve() == pytest.approx(
        {"stem_stiffness": 0.5 * StemConfig.stiffness, "berry_mass": 0.04}
    )
    assert parse_variant("membrane_soft").resolve({"membrane_stiffness": 90.0}) == pytest.approx(
        {"membrane_stiffness": 0.67 * 90.0}
    )
    assert parse_variant("membrane_stiff").resolve()["membrane_stiffness"] == pytest.approx(
        1.5 * MembraneConfig.stiffness
    )
    for bad, msg in (
        ("stem_wobbly", "unknown variant"),
        ("stem_colour=3", "unknown scene key"),
        ("stem_stiffness=soft", "must be a number"),
        ("stem_stiffness=x0", "factor must be > 0"),
        ("stem_soft,stem_stiffness=x3", "more than once"),
        ("berry_mass=x2", "no single default"),
    ):
        with pytest.raises(ConfigError, match=msg) as e:
            parse_variant(bad).resolve()
        assert e.value.param == "variant"
    with pytest.raises(ConfigError, match="berry") as e:  # out of BerrySpec's 5-80 g
        BenchConfig(variant="berry_mass=0.2")
    assert e.value.param == "variant"
    case = Case("I", "single", "linear", 1)
    nominal = BenchConfig()
    for i in range(2):
        a = trial_options(case, i, nominal)
        soft = trial_options(case, i, BenchConfig(variant="stem_soft"))
        tip = trial_options(case, i, BenchConfig(variant="contact_tip"))
        berry = trial_options(case, i, BenchConfig(variant="berry_40g"))
        assert soft.stem_stiffness == pytest.approx(0.5 * a.stem_stiffness)  # same +-10 % draw
        assert tip.contact_offset == pytest.approx(a.contact_offset + 0.003)
        assert berry.berry_mass == 0.04 and berry.stem_stiffness == a.stem_stiffness
        assert tip.seed == soft.seed == a.seed


def test_bench_variant_is_recorded_and_refused_on_resume(tmp_path, capsys):
    from strawpush.bench.run import bench_config

    out = tmp_path / "b"
    kw = {"tables": ["I"], "zones": [3], "progress": False, "quiet": True, "plots": False}
    res = run_bench(out, bench_config(["open_loop"], trials=1, variant="stem_stiff"), **kw)
    assert res["variant"]["spec"] == "stem_stiff"
    assert res["variant"]["settings"]["stem_stiffness"] == pytest.approx(0.1)
    saved = json.loads((out / "bench_config.json").read_text())
    assert saved["config"]["variant"] == "stem_stiff"
    trial = json.loads((out / "trials" / "I_single_linear_zone3_open_loop_0.json").read_text())
    assert trial["variant"] == "stem_stiff"
    assert trial["options"]["stem_stiffness"] > 0.09  # 2 x 0.05 +-10 %
    assert "slip_instances_authors" in trial["gt"] and "slip_instances_authors" in trial["clm"]
    assert "Scene variant: stem_stiff (stem_stiffness = 0.1)" in (out / "table.md").read_text()
    for other in (None, "stem_soft", "stem_stiffness=x2.5"):
        with pytest.raises(DatasetError, match="variant"):
            run_bench(out, bench_config(["open_loop"], trials=1, variant=other), **kw)
    assert main(["bench", "--variant", "stem_wobbly", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "unknown variant" in err and err.rstrip().endswith("(--variant)")


def test_a_plot_title_names_the_loop_and_the_camera():
    from strawpush.bench.report import _loop_words
    from strawpush.core.delays import PROFILES
    from strawpush.sim.camera import PROFILES as CAMERAS

    assert _loop_words([{}]) == "loop ideal; camera ideal"
    lab = {"delay": PROFILES["lab"].to_dict(), "camera": CAMERAS["real"].to_dict()}
    assert _loop_words([lab]) == "loop lab; camera real"
    custom = _loop_words([{"delay": {"sensing_frames": 3}}])
    assert custom == "loop custom (sensing 3, compute 0 frames); camera ideal"
