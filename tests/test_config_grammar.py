"""One KEY=VALUE grammar on the command line: bench --set, train --set, sweep --grid / --fix."""

from __future__ import annotations

import pytest

from strawpush.bench.sweep import sweep_points
from strawpush.core.config import parse_assignment, parse_set, parse_value
from strawpush.core.errors import ConfigError


@pytest.mark.parametrize(
    ("text", "value"),
    [("12", 12), (" 1e-3 ", 1e-3), ("-2.5", -2.5), ("[1, 2]", [1, 2]), ("true", True),
     ('"a b"', "a b"), ("last", "last"), ("runs/clm", "runs/clm"), ("null", None)],
)  # fmt: skip
def test_a_value_is_json_else_a_bare_word_or_path(text, value):
    assert parse_value(text, "x", "p") == value


@pytest.mark.parametrize("text", ["[1,", "1,", "", "  ", "-", "{'a': 1}", "0.1.2"])
def test_text_that_starts_like_json_but_is_not_is_refused(text):
    with pytest.raises(ConfigError, match="must be JSON"):
        parse_value(text, "x", "p")


def test_the_front_ends_read_the_same_values():
    items = ["kp=12", "kd=[0, 1]", "profile=last", "clm=runs/clm"]
    want = {"kp": 12, "kd": [0, 1], "profile": "last", "clm": "runs/clm"}
    assert parse_set(items) == want
    dotted = parse_set([f"dfpc.{i}" for i in items], param="settings")
    assert dotted == {f"dfpc.{k}": v for k, v in want.items()}
    assert sweep_points(grids=["pd.kp=12,last"], fixed=["pd.clm=runs/clm"]) == [
        {"pd.kp": 12, "pd.clm": "runs/clm"},
        {"pd.kp": "last", "pd.clm": "runs/clm"},
    ]
    for bad in (lambda: parse_set(["kp=[1,"]), lambda: parse_set(["pd.kp=[1,"], param="settings")):
        with pytest.raises(ConfigError, match="must be JSON"):
            bad()
    with pytest.raises(ConfigError, match="fixed takes NAME=VALUE"):
        sweep_points(grids=["pd.kp=1"], fixed=["pd.kd"])
    with pytest.raises(ConfigError, match="set takes key=value"):
        parse_assignment("=3", "set", "key=value")


def test_a_parameter_swept_twice_is_refused():
    with pytest.raises(ConfigError, match=r"grids: pd\.kp given more than once"):
        sweep_points(grids=["pd.kp=1,2", "pd.kp=3"])
    with pytest.raises(ConfigError, match=r"ranges: pd\.kp given more than once"):
        sweep_points(ranges=["pd.kp=1:2", "pd.kp=3:4"], n_random=2)


# --- flags generated from config fields -------------------------------------------------------
def _parser(cls):
    import argparse

    from strawpush.cli.common import add_config_flags

    p = argparse.ArgumentParser()
    add_config_flags(p, cls)
    return p


def test_config_flags_take_their_defaults_and_help_from_the_fields():
    from strawpush.cli.common import config_from_args
    from strawpush.core.delays import DelayConfig

    p = _parser(DelayConfig)
    text = " ".join(p.format_help().split())
    assert DelayConfig.field_help("compute_frames").endswith("(in [0, 10]; default: 0)")
    assert f"--compute-frames N {DelayConfig.field_help('compute_frames')}" in text
    assert "--no-compute-from-timing" in text
    assert config_from_args(DelayConfig, p.parse_args([])) == DelayConfig()
    got = config_from_args(
        DelayConfig, p.parse_args(["--jitter-frames", "2", "--compute-from-timing"])
    )
    assert (got.jitter_frames, got.compute_from_timing) == (2, True)
    base = DelayConfig(sensing_frames=3)
    assert config_from_args(DelayConfig, p.parse_args(["--seed", "4"]), base) == base.replace(
        seed=4
    )


def test_a_bad_flag_value_is_refused_by_the_config_naming_the_flag(capsys):
    import argparse

    from strawpush.cli import _flag_of
    from strawpush.cli.common import config_from_args
    from strawpush.core.push import PushSettings

    p = _parser(PushSettings)
    args = p.parse_args(["--distance", "0.5"])
    with pytest.raises(ConfigError, match=r"push.distance must be in \[0, 0.2\] m, got 0.5") as e:
        config_from_args(PushSettings, args)
    assert _flag_of(p, argparse.Namespace(), e.value.param) == "--distance"
    with pytest.raises(SystemExit):
        p.parse_args(["--distance", "[1,"])  # not a value at all: argparse's usage error
    assert "must be JSON" in capsys.readouterr().err


def test_set_applies_section_keys_once_each():
    from strawpush.cli.common import apply_settings
    from strawpush.core.delays import DelayConfig
    from strawpush.core.push import PushSettings

    cfgs = {"delay": DelayConfig(), "push": PushSettings()}
    out = apply_settings(cfgs, ["push.distance=0.08", "delay.sensing_frames=2"])
    assert out["push"].distance == 0.08 and out["delay"].sensing_frames == 2
    with pytest.raises(ConfigError, match="SECTION one of delay, push"):
        apply_settings(cfgs, ["pd.kp=3"])
    with pytest.raises(ConfigError, match="given twice"):
        apply_settings(cfgs, ["push.hold=1", "push.hold=2"])
    with pytest.raises(ConfigError, match="unknown key"):
        apply_settings(cfgs, ["push.speed=1"])
