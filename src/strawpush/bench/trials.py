"""The trials of a benchmark: which ones to run, where each one's file is, and the text forms of
the tables and controllers to run them for.

A trial is ``(table, scene, trajectory, zone, controller, trial)``; its record is written to
``OUT/trials/<table>_<scene>_<trajectory>_zone<z>_<controller>_<trial>.json`` as soon as it
finishes, which is what lets a benchmark (or a sweep's point) resume.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from strawpush.bench.experiments import TABLES, Case, TrialSpec
from strawpush.control.registry import controller_entry
from strawpush.core.errors import ConfigError

__all__ = [
    "TrialItem",
    "controller_list",
    "item_spec",
    "table_list",
    "trial_items",
    "trial_path",
]

#: ``(table, scene, trajectory, zone, controller, trial)``: one trial, as plain (picklable) data
TrialItem = tuple[str, str, str, int, str, int]


def table_list(s: str) -> list[str]:
    """``"I,II"`` -> ``["I", "II"]``; ConfigError unless a non-empty comma list of I, II, III."""
    ts = [x.strip().upper() for x in s.split(",") if x.strip()]
    if not ts or any(t not in TABLES for t in ts):
        raise ConfigError(f"tables must be a comma list of I, II, III; got {s!r}", param="tables")
    return ts


def controller_list(s: str) -> list[str]:
    """``"open_loop,pd,my_lab.ctrl:Mine"`` -> the names, each once; ConfigError for an empty
    list or a name :func:`~strawpush.control.registry.controller_entry` cannot resolve."""
    names = list(dict.fromkeys(x.strip() for x in s.split(",") if x.strip()))
    if not names:
        raise ConfigError(
            f"controllers must be a comma list of names; got {s!r}", param="controllers"
        )
    for n in names:
        controller_entry(n)
    return names


def trial_path(out: Path, spec: TrialSpec) -> Path:
    """The file of one finished trial in the benchmark folder ``out``."""
    c = spec.case
    ctrl = spec.controller.replace(":", "-")  # module:Class names: no ':' in file names
    name = f"{c.table}_{c.scene}_{c.trajectory}_zone{c.zone}_{ctrl}_{spec.trial}.json"
    return out / "trials" / name


def trial_items(
    cases: Sequence[Case], controllers: Sequence[str], trials: int, tables: Sequence[str]
) -> list[TrialItem]:
    """``(table, scene, trajectory, zone, controller, trial)`` of every trial to run, once
    each: Table II's linear pushes are Table I's when both tables are asked for."""
    items: list[TrialItem] = []
    seen: set[TrialItem] = set()
    for c in cases:
        shared = c.table == "II" and c.trajectory == "linear" and "I" in tables
        table = "I" if shared else c.table
        for ctrl in controllers:
            for i in range(trials):
                it = (table, c.scene, c.trajectory, c.zone, ctrl, i)
                if it not in seen:
                    seen.add(it)
                    items.append(it)
    return items


def item_spec(item: TrialItem) -> TrialSpec:
    """The :class:`TrialSpec` of a trial item."""
    table, scene, traj, zone, ctrl, trial = item
    return TrialSpec(Case(table, scene, traj, zone), ctrl, trial)
