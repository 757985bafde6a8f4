"""A user's own controller runs where the built-in ones do: bench (worker processes included),
sweep, delay-sweep and record, by ``module:Class`` from a module outside the package, or
registered once with its plot style; the report's table and the plots' legends show it."""

from __future__ import annotations

import json
import os
import sys

import pytest
from matplotlib.figure import Figure

from strawpush.cli import main
from strawpush.control import registry
from strawpush.control.registry import (
    ControllerEntry,
    controller_entry,
    make_controller,
    register_controller,
)
from strawpush.core import plugins
from strawpush.core.errors import ConfigError
from strawpush.data.validate import validate

#: what docs/controllers.md shows: it turns the wrist at a fixed rate once the membrane looks
#: touched (0.5 rad/s tip toward the stem once any pixel differs from the reference by > 12)
TOY_MODULE = """
import numpy as np
from strawpush.control.base import Controller


class Steady(Controller):
    def reset(self, context):
        super().reset(context)
        self.ref = context.reference_image.astype(np.int16)

    def act(self, obs):
        touched = np.abs(obs.image.astype(np.int16) - self.ref).max() > 12
        return 0.5 if touched else 0.0
"""
TOY = "my_lab_ctrl:Steady"


@pytest.fixture
def toy(tmp_path, monkeypatch):
    """The module written outside the package and put on the path: sys.path here, PYTHONPATH
    for worker processes; the class it holds."""
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "my_lab_ctrl.py").write_text(TOY_MODULE)
    monkeypatch.syspath_prepend(str(lib))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(lib), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setattr(registry, "_RESOLVED", {})
    monkeypatch.delitem(sys.modules, "my_lab_ctrl", raising=False)
    import my_lab_ctrl

    yield my_lab_ctrl.Steady
    sys.modules.pop("my_lab_ctrl", None)


@pytest.fixture
def drawn(monkeypatch):
    """(label, colour) of every line of every figure saved, legend texts as ``("legend", text)``."""
    seen: list[tuple[str, str]] = []
    save = Figure.savefig

    def savefig(fig, *a, **k):
        for ax in fig.axes:
            seen.extend((ln.get_label(), ln.get_color()) for ln in ax.get_lines())
        for leg in [*fig.legends, *(ax.get_legend() for ax in fig.axes)]:
            seen.extend(("legend", t.get_text()) for t in (leg.get_texts() if leg else []))
        return save(fig, *a, **k)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return seen


def _rows(out) -> dict[str, float]:
    res = json.loads((out / "results.json").read_text())
    return {r["controller"]: r["gt_max_displacement_mm_mean"] for r in res["rows"]}


def test_bench_runs_a_module_class_controller_in_worker_processes(tmp_path, toy, drawn):
    assert str(tmp_path) in sys.modules["my_lab_ctrl"].__file__  # not the package's, nor tests/
    out = tmp_path / "bench"
    argv = ["bench", "--controllers", f"open_loop,{TOY}", "--tables", "I", "--zones", "3"]
    argv += ["--trials", "2", "--workers", "2", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    disp = _rows(out)
    # turning the tip toward the stem holds the contact better than not turning at all
    assert disp[TOY] < 0.8 * disp["open_loop"], disp
    assert len(list((out / "trials").glob("*my_lab_ctrl-Steady*.json"))) == 2
    assert f"| I | single | linear | 3 | {TOY} | 2/2 |" in (out / "table.md").read_text()
    assert (out / "plots" / "I_single_linear_zone3.png").read_bytes()[:4] == b"\x89PNG"
    assert ("legend", "Steady (ground truth)") in drawn  # its label: the class name
    assert main(argv) == 0  # resumes: nothing left to run, the same figures
    assert _rows(out) == disp


def test_sweep_and_delay_sweep_take_it_too(tmp_path, toy, drawn):
    out = tmp_path / "sweep"
    argv = ["sweep", TOY, "--grid", "scene.hold=0.0,0.25", "--tables", "I", "--zones", "3"]
    assert main([*argv, "--trials", "1", "--out", str(out), "--no-progress"]) == 0
    ranked = json.loads((out / "sweep.json").read_text())["points"]
    assert sorted(p["params"]["scene.hold"] for p in ranked) == [0.0, 0.25]
    from strawpush.bench.delay_sweep import run_delay_sweep
    from strawpush.bench.experiments import Case

    img = tmp_path / "delays.png"
    case = Case("I", "single", "linear", 3)
    md = run_delay_sweep(
        tmp_path / "ds", [0], img, trials=1, cases=[case], controllers=[TOY], log=lambda s: 0
    )
    assert any(r.startswith(f"| {case.key} | Steady |") for r in md.splitlines()), md
    assert img.read_bytes()[:4] == b"\x89PNG" and ("legend", "Steady") in drawn


def test_record_takes_it(tmp_path, toy):
    root = tmp_path / "rec"
    argv = ["record", "--out", str(root), "--episodes", "1", "--zones", "3", "--controller", TOY]
    assert main([*argv, "--duration", "0.5", "--no-progress"]) == 0
    assert validate(root).ok


def test_registered_once_it_has_its_style_and_order_everywhere(tmp_path, monkeypatch, toy, drawn):
    Steady = toy
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))  # undone after
    entry = register_controller(
        ControllerEntry(
            "steady_test", lambda cfg, clm, tfm: Steady(), label="steady turn",
            color="tab:purple", line="-.", order=-1,
        )
    )  # fmt: skip
    assert controller_entry("steady_test") is entry and isinstance(
        make_controller("steady_test"), Steady
    )
    with pytest.raises(ConfigError, match="takes no settings"):
        make_controller("steady_test", gain=2)
    with pytest.raises(ConfigError, match="registered already"):
        register_controller(ControllerEntry("pd", lambda c, clm, tfm: Steady()))
    out = tmp_path / "b"
    argv = ["bench", "--controllers", "open_loop,steady_test", "--tables", "I", "--zones", "3"]
    assert main([*argv, "--trials", "1", "--out", str(out), "--no-progress"]) == 0
    rows = [r for r in (out / "table.md").read_text().splitlines() if "| linear | 3 |" in r]
    assert "steady_test" in rows[0] and "open_loop" in rows[1]  # its order, -1, comes first
    assert ("steady turn (ground truth)", "tab:purple") in drawn  # its label and colour
    assert ("open loop (ground truth)", "tab:grey") in drawn


def test_a_name_that_resolves_to_nothing_lists_what_exists():
    with pytest.raises(ConfigError, match="available: dfpc, open_loop") as e:
        controller_entry("nosuch")
    assert "module:Class" in str(e.value) and "strawpush.controllers" in str(e.value)
    with pytest.raises(ConfigError, match="not a Controller subclass"):
        controller_entry("os:path")


def test_an_installed_packages_entry_point_resolves(monkeypatch, toy):
    Steady = toy

    class EP:
        name = "steady_ep"

        def load(self):
            return Steady

    monkeypatch.setattr(
        plugins,
        "entry_points",
        lambda group: [EP()] if group == registry.ENTRY_POINT_GROUP else [],
    )
    monkeypatch.setattr(registry, "_RESOLVED", {})
    assert isinstance(make_controller("steady_ep"), Steady)
    assert "steady_ep" not in registry.controller_names()  # the built-in list stays as it is


#: a user's predictors (docs/controllers.md): ``Held`` holds the newest reading over the horizon
#: (what the built-in copy_last does), ``Blind`` predicts nothing (NaN: no term of the law)
PRED_MODULE = """
import numpy as np
from strawpush.control.predictors import Predictor


class Held(Predictor):
    def reset(self, context, estimator):
        self.last = float("nan")

    def observe(self, image, ee_pose, reading_mm):
        self.last = float(reading_mm)

    @property
    def ready(self):
        return bool(np.isfinite(self.last))

    def predict_mm(self, plan):
        return np.full(self.horizon, self.last)


class Blind(Held):
    def predict_mm(self, plan):
        return np.full(self.horizon, np.nan)
"""


@pytest.fixture
def preds(tmp_path, monkeypatch):
    """The predictors' module outside the package, on sys.path and PYTHONPATH (workers)."""
    lib = tmp_path / "plib"
    lib.mkdir()
    (lib / "my_lab_pred.py").write_text(PRED_MODULE)
    monkeypatch.syspath_prepend(str(lib))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(lib), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.delitem(sys.modules, "my_lab_pred", raising=False)
    yield lib
    sys.modules.pop("my_lab_pred", None)


def _bench(out, controllers, predictor, workers=1):
    argv = ["bench", "--controllers", controllers, "--set", f"dfpc.predictor={predictor}"]
    argv += ["--tables", "I", "--zones", "3", "--trials", "1", "--workers", str(workers)]
    assert main([*argv, "--out", str(out), "--no-progress", "--no-plots"]) == 0
    return _rows(out)


def test_bench_runs_a_users_predictor_by_module_class_in_worker_processes(tmp_path, preds):
    """A Predictor subclass by ``module:Class`` (built as ``cls(horizon)``) runs in d-FPC in the
    bench's worker processes: predicting nothing, d-FPC never turns the wrist, so the stem
    slides exactly as in open loop; holding the reading, it is the built-in copy_last, trial
    for trial, and holds the stem better than open loop."""
    blind = _bench(tmp_path / "blind", "open_loop,dfpc", "my_lab_pred:Blind", workers=2)
    assert blind["dfpc"] == blind["open_loop"]
    held = _bench(tmp_path / "held", "dfpc", "my_lab_pred:Held")
    copy = _bench(tmp_path / "copy", "dfpc", "copy_last")
    assert held == copy and held["dfpc"] < 0.8 * blind["open_loop"], (held, blind)
    trial = json.loads(
        (tmp_path / "held" / "trials" / "I_single_linear_zone3_dfpc_0.json").read_text()
    )
    assert "privileged" not in trial  # a user's predictor is not privileged unless it says so


def test_a_users_predictor_by_entry_point_and_the_errors(monkeypatch, preds):
    import my_lab_pred

    from strawpush.control.dfpc import PREDICTOR_GROUP, predictor_class

    class EP:
        name = "held_ep"

        def load(self):
            return my_lab_pred.Held

    monkeypatch.setattr(
        plugins, "entry_points", lambda group: [EP()] if group == PREDICTOR_GROUP else []
    )
    assert predictor_class("held_ep") is my_lab_pred.Held
    assert isinstance(make_controller("dfpc", predictor="held_ep").predictor, my_lab_pred.Held)
    with pytest.raises(ConfigError, match="'my_lab_pred:np' is a module, not a Predictor subclass"):
        predictor_class("my_lab_pred:np")
    with pytest.raises(
        ConfigError, match=r"unknown dfpc\.predictor 'nope'; available: tfm, copy_last"
    ):
        predictor_class("nope")
