"""``strawpush sweep``: grid or random search over controller gains and scene parameters.

Each point of the search is a benchmark configuration (one controller's settings and the scene
settings); every point runs the same seeded trials (tables, zones, trials, seed), all points'
trials run by the benchmark's trial runner in one pool (:func:`strawpush.bench.run.run_trials`:
local processes or Ray). Points' trials are written to ``OUT/points/<i>/trials/`` as a
benchmark's are (so a sweep resumes like a benchmark), and ``OUT/sweep.json`` /
``OUT/sweep.md`` rank the points by the objective (the mean over cases of a ground-truth metric,
lower is better).

The points (:func:`sweep_points`): ``grids`` ``NAME=v1,v2,...`` (full product of all grids) or
``n_random`` points drawn from ``ranges`` ``NAME=lo:hi`` (uniform; ``lo:hi:log`` log-uniform).
NAME is ``CTRL.KEY`` for the swept controller's settings (``pd.kp``) or ``scene.KEY`` for
TaskOptions fields (``scene.membrane_stiffness``); ``fixed`` ``NAME=JSON`` sets one value for
every point; ``couple`` ``pd.kd=pd.kp*0.125`` derives a setting from another (a product with a
constant). On the command line: ``--grid``, ``--random N``, ``--range``, ``--fix``, ``--couple``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from strawpush.bench.experiments import BenchConfig, cases_for, check_controllers
from strawpush.bench.report import METRICS, aggregate, md_table, result_key
from strawpush.bench.run import run_trials, trial_items, warn_conditions
from strawpush.core.config import check_int, parse_assignment, parse_value
from strawpush.core.errors import ConfigError
from strawpush.core.files import make_dir, plain, read_json, write_atomic, write_json_atomic

__all__ = ["MAX_POINTS", "OBJECTIVES", "run_sweep", "sweep_points", "sweep_table"]

#: what a sweep may rank by: a benchmark metric (the mean of its ground truth, gt_*)
OBJECTIVES = (*(k for k, _, _ in METRICS), "compute_ms_median")

#: the most points a sweep may have (a grid's full product, or n_random)
MAX_POINTS = 10_000


def _values(spec: str) -> tuple[str, list[Any]]:
    name, eq, vals = spec.partition("=")
    if not eq or not name.strip():
        raise ConfigError(f"grids take NAME=v1,v2,..., got {spec!r}", param="grids")
    out = [parse_value(v, spec, "grids") for v in vals.split(",") if v.strip()]
    if not out:
        raise ConfigError(f"grid {spec!r}: no values", param="grids")
    return name.strip(), out


def _once(names: Sequence[str], param: str) -> None:
    """A ConfigError when a parameter is swept twice (the later values would silently win)."""
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(f"{param}: {', '.join(twice)} given more than once", param=param)


def _range(spec: str) -> tuple[str, float, float, bool]:
    try:
        name, r = spec.split("=", 1)
        parts = r.split(":")
        lo, hi = float(parts[0]), float(parts[1])
        log = len(parts) > 2 and parts[2] == "log"
    except (ValueError, IndexError):
        raise ConfigError(
            f"ranges take NAME=lo:hi or NAME=lo:hi:log, got {spec!r}", param="ranges"
        ) from None
    if not lo < hi or (log and lo <= 0):
        raise ConfigError(f"range {spec!r}: need lo < hi (and lo > 0 for log)", param="ranges")
    return name.strip(), lo, hi, log


def sweep_points(
    grids: Sequence[str] = (),
    ranges: Sequence[str] = (),
    n_random: int = 0,
    fixed: Sequence[str] = (),
    couple: Sequence[str] = (),
    seed: int = 0,
) -> list[dict[str, Any]]:
    """The points (dicts NAME -> value) of a grid or random search."""
    if grids and n_random:
        raise ConfigError("give grids or n_random, not both", param="n_random")
    pts: list[dict[str, Any]]
    check_int("n_random", n_random, 0, MAX_POINTS)
    if grids:
        named = [_values(g) for g in grids]
        _once([n for n, _ in named], "grids")
        size = math.prod(len(v) for _, v in named)
        if size > MAX_POINTS:
            raise ConfigError(
                f"the grids make {size} points; a sweep has at most {MAX_POINTS}", param="grids"
            )
        pts = [
            dict(zip([n for n, _ in named], combo, strict=True))
            for combo in itertools.product(*[v for _, v in named])
        ]
    elif n_random:
        if not ranges:
            raise ConfigError("n_random needs at least one range NAME=lo:hi", param="ranges")
        rng = np.random.default_rng(seed)
        rs = [_range(r) for r in ranges]
        _once([r[0] for r in rs], "ranges")
        pts = []
        for _ in range(n_random):
            p = {}
            for name, lo, hi, log in rs:
                u = rng.uniform(np.log(lo), np.log(hi)) if log else rng.uniform(lo, hi)
                p[name] = float(np.exp(u) if log else u)
            pts.append(p)
    else:
        raise ConfigError(
            "give grids NAME=v1,v2,... or n_random points with ranges NAME=lo:hi", param="grids"
        )
    for f in fixed:
        name, value = parse_assignment(f, "fixed", "NAME=VALUE")
        for p in pts:
            p[name] = value
    for c in couple:
        try:
            lhs, rhs = c.split("=", 1)
            src, k = rhs.split("*", 1)
            factor = float(k)
        except ValueError:
            raise ConfigError(
                f"couple takes NAME=OTHER*FACTOR, got {c!r}", param="couple"
            ) from None
        for p in pts:
            if src.strip() not in p:
                raise ConfigError(
                    f"couple {c!r}: {src.strip()!r} is not a swept parameter", param="couple"
                )
            p[lhs.strip()] = p[src.strip()] * factor
    return pts


def _point_configs(
    points: Sequence[dict[str, Any]], controller: str, base: BenchConfig
) -> list[BenchConfig]:
    """Every point's configuration (``base`` for ``controller`` alone, with the point's
    values), each checked (scene values in their ranges, controller settings, weights) before
    any trial runs; an error names the point."""
    one = base.replace(controllers={controller: dict(base.controllers.get(controller, {}))})
    cfgs = []
    for i, p in enumerate(points):
        try:
            c = one.with_settings(p)
            check_controllers(c)
        except ConfigError as e:
            raise ConfigError(f"sweep point {i} {plain(p)}: {e}", param="points") from None
        cfgs.append(c)
    return cfgs


def _rank(
    points: Sequence[dict[str, Any]], recs: Sequence[list[dict]], objective: str
) -> list[dict]:
    """Per point: the objective (mean over cases), per case, slips and action; best first."""
    results: list[dict[str, Any]] = []
    key = result_key("gt", objective)
    slips, action = result_key("gt", "slip_instances"), result_key("gt", "action_integral_rad")
    for i, (p, point_recs) in enumerate(zip(points, recs, strict=True)):
        rows = aggregate(point_recs)
        results.append(
            {
                "point": i,
                "params": p,
                "objective": float(np.mean([r[key] for r in rows])),
                "per_case": {r["case"]: r[key] for r in rows},
                "slips": float(np.mean([r[slips] for r in rows])),
                "action_integral": float(np.mean([r[action] for r in rows])),
            }
        )
    results.sort(key=lambda r: r["objective"])
    return results


def sweep_table(res: dict) -> str:
    """The ranking of a finished sweep (:func:`run_sweep`'s result) as a Markdown table."""
    results, objective = res["points"], res["objective"]
    # the parameters in the order of the first point's
    names = list(next(r["params"] for r in results if r["point"] == 0)) if results else []
    case_keys = list(results[0]["per_case"]) if results else []
    head = ["rank", *names, f"mean {objective}", *(k.split("/", 1)[1] for k in case_keys)]
    return md_table(
        [*head, "slips", "action [rad]"],
        (
            [str(rank), *(_fmt(r["params"][n]) for n in names), f"{r['objective']:.3f}"]
            + [f"{r['per_case'][k]:.2f}" for k in case_keys]
            + [f"{r['slips']:.2f}", f"{r['action_integral']:.3f}"]
            for rank, r in enumerate(results, 1)
        ),
    )


def run_sweep(
    out: Path,
    controller: str,
    points: Sequence[dict[str, Any]],
    base: BenchConfig,
    tables: Sequence[str] = ("I",),
    zones: Sequence[int] = (1, 2, 3),
    objective: str = "max_displacement_mm",
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    progress: bool = True,
) -> dict:
    """Run (or resume) the sweep over ``points`` into ``out``; returns the ranking (also in
    ``OUT/sweep.json``, and as a table in ``OUT/sweep.md`` and on stdout); an ``objective`` not
    in :data:`OBJECTIVES` is refused before any trial runs."""
    if objective not in OBJECTIVES:
        raise ConfigError(
            f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}",
            param="objective",
        )
    out = Path(out)
    cfgs = _point_configs(points, controller, base)
    prev = out / "sweep_points.json"
    make_dir(out, "out")
    ident = plain([c.to_dict() for c in cfgs])
    if prev.exists() and read_json(prev, "delete it or use a new output folder") != ident:
        raise ConfigError(f"{out} holds another sweep; use a new output folder", param="out")
    write_json_atomic(prev, ident)
    cases = cases_for(tables, zones)
    warn_conditions(cfgs, cases)  # once for the sweep, not per point
    specs = trial_items(cases, [controller], base.trials, tables)
    recs = run_trials(
        [(out / "points" / str(i), c, specs) for i, c in enumerate(cfgs)],
        progress,
        "sweep trials",
        backend=backend,
        workers=workers,
        address=address,
    )
    res = {
        "controller": controller,
        "objective": objective,
        "tables": list(tables),
        "zones": list(zones),
        "trials": base.trials,
        "seed": base.seed,
        "points": _rank(points, recs, objective),
    }
    write_json_atomic(out / "sweep.json", res)
    table = sweep_table(res)
    write_atomic(out / "sweep.md", table + "\n")
    print(table)
    return res


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, (int, float)) else str(v)
