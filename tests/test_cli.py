"""The command line: demo output, asset rebuild, perf figures, bad arguments."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from strawpush import cli
from strawpush.cli import main
from strawpush.scene import asset as scene


def test_demo_writes_pictures_and_a_summary(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--zones", "2", "--no-table"]) == 0
    sheet = cv2.imread(str(tmp_path / "tactile_contact_sheet.png"))
    plot = cv2.imread(str(tmp_path / "stem_location.png"))
    assert sheet is not None and plot is not None
    # one zone: a row of frames and a row of differences, 8 frames of 64 px scaled x3
    assert sheet.shape == (2 * 64 * 3, 8 * 64 * 3, 3)
    # the difference row is black before contact (below its label) and lit after it
    diff_row = sheet[192:, :, :]
    assert diff_row[:, :192].max() == 255  # the label
    assert diff_row[16:, :192].max() == 0
    assert diff_row[16:, -192:].max() > 100
    summary = json.loads((tmp_path / "summary.json").read_text())
    z = summary["zones"]["2"]
    assert z["max_displacement_frac"] >= 0.2
    assert z["final_location_mm"] > z["reference_mm"]
    out = capsys.readouterr().out
    assert "max disp mm" in out and "% length" in out


def test_demo_prints_a_quick_table_one(tmp_path, capsys):
    args = ["demo", "--out", str(tmp_path), "--zones", "3", "--trials", "1"]
    assert main([*args, "--controllers", "open_loop,pd"]) == 0
    out = capsys.readouterr().out
    assert "quick Table I" in out and "| I | single | linear | 3 | pd | 1/1 |" in out
    assert "loop lab" in out  # the loop the shipped weights were trained under
    bench = json.loads((tmp_path / "bench" / "results.json").read_text())
    assert bench["delay"]["sensing_frames"] == 2
    summary = json.loads((tmp_path / "summary.json").read_text())
    rows = {r["controller"]: r for r in summary["table_I"]["rows"]}
    ol, pd = rows["open_loop"], rows["pd"]
    assert pd["gt_max_displacement_mm_mean"] < 0.6 * ol["gt_max_displacement_mm_mean"]
    assert (tmp_path / "bench" / "table.md").exists()
    assert main([*args, "--controllers", "open_loop,mpc"]) == 2
    assert "available: dfpc, open_loop, oracle_dfpc, oracle_frames, pd" in capsys.readouterr().err
    assert main([*args, "--out", str(tmp_path / "d2"), "--delay", "slow"]) == 2
    assert "--delay" in capsys.readouterr().err


def test_build_assets_reproduces_the_default_scene(tmp_path):
    out = tmp_path / "scene.xml"
    assert main(["build-assets", "--out", str(out)]) == 0
    assert out.read_text() == scene.default_xml_text()


def test_perf_prints_and_saves_figures(tmp_path, capsys):
    js = tmp_path / "perf.json"
    assert main(["perf", "--frames", "100", "--pushes", "1", "--json", str(js)]) == 0
    fig = json.loads(js.read_text())
    assert fig["tactile_fps"] > 0
    assert set(fig["push"]) == {
        "single/linear",
        "single/circular",
        "cluster/linear",
        "cluster/circular",
    }
    for r in fig["push"].values():
        assert r["realtime_factor_median"] > 0 and np.isfinite(r["ik_us"])
    assert "frames/s" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [
        ["demo", "--zones", "4"],
        ["demo", "--zones", "x"],
        ["demo", "--scene", "forest"],
        ["perf", "--frames", "0"],
        ["launch"],
    ],
)
def test_bad_arguments_exit_with_usage_error(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    assert "error" in capsys.readouterr().err


def test_view_without_display_is_a_clear_error(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    assert main(["view"]) == 2
    assert "needs a display" in capsys.readouterr().err


def test_commands_needing_torch_say_how_to_install_it(monkeypatch, capsys):
    import builtins

    real_import = builtins.__import__

    def no_torch(name, *a, **k):
        if name == "torch" or name.startswith("torch."):
            raise ModuleNotFoundError("No module named 'torch'", name="torch")
        return real_import(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_torch)
    # as if never imported: the module that needs torch imports it at its top
    monkeypatch.delitem(sys.modules, "strawpush.bench.latency", raising=False)
    assert main(["latency", "--repeats", "1"]) == 2
    err = capsys.readouterr().err
    assert "needs torch" in err and "pip install torch==2.13.0" in err


def _leaf_parsers(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()):
    """``(command words, parser)`` of every (sub)command that runs a handler."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield prefix, parser
        return
    for name, sp in subs[0].choices.items():
        yield from _leaf_parsers(sp, (*prefix, name))


def test_cli_help_lists_every_command(capsys):
    """Every command module is registered, every command has a handler, and
    ``strawpush [<command> ...] --help`` exits 0 for each of them."""
    modules = {p.stem for p in Path(cli.__file__).parent.glob("*.py")}
    assert modules - {"__init__", "__main__", "common"} == set(cli.COMMANDS)
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    top = capsys.readouterr().out
    leaves = list(_leaf_parsers(cli.build_parser()))
    assert len(leaves) >= len(cli.COMMANDS)
    for words, parser in leaves:
        assert words[0] in top
        assert callable(parser.get_default("handler")), words
        with pytest.raises(SystemExit) as e:
            main([*words, "--help"])
        assert e.value.code == 0, words
        assert f"usage: strawpush {' '.join(words)}" in capsys.readouterr().out


def test_cli_parser_loads_no_torch():
    """`strawpush --help` builds every parser without importing torch (or matplotlib, ray)."""
    code = (
        "import sys; from strawpush.cli import build_parser; build_parser(); "
        "print(sorted(m for m in ('torch', 'matplotlib', 'ray') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_every_option_says_what_it_does_and_progress_has_one_spelling():
    import argparse

    from strawpush.cli import build_parser

    bare, progress = [], set()

    def walk(parser, path):
        for a in parser._actions:
            if isinstance(a, argparse._SubParsersAction):
                for name, sp in a.choices.items():
                    walk(sp, [*path, name])
            elif a.option_strings and a.dest != "help":
                text = (a.help or "").replace("(default: %(default)s)", "").strip()
                if not text or text.startswith("("):
                    bare.append(f"{' '.join(path)} {a.option_strings[0]}")
                progress.update(s for s in a.option_strings if "quiet" in s or "progress" in s)

    walk(build_parser(), [])
    assert not bare, f"options without a help text: {bare}"
    assert progress == {"--no-progress"}
