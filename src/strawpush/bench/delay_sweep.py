"""``strawpush delay-sweep``: max displacement vs sensing delay for PD, d-FPC and the oracle.

For every sensing delay in ``delays`` (frames; ``compute_frames`` on top, 0 by default) the
benchmark's trials run with that loop delay (``strawpush bench --delay
sensing_frames=S,compute_frames=C``, one resumable folder per point under ``out``) for Table
I's zones 1-3 and one circular case (Table II, zone 3). Controllers: PD (shipped gains), d-FPC
and ``oracle_dfpc`` (privileged, sim only: the d-FPC law on the simulator's true future) with
the same gains, on the first two frames after the action takes effect
(``kp = [5, 5, 0 ...]``, ``kd = [0.625, 0.625, 0 ...]``: the largest window that d-FPC's
10-frame horizon still covers at an 8-frame delay), and open loop (no feedback: run once, at
delay 0). :func:`run_delay_sweep` writes the figure (PNG) and returns the Markdown table.

    strawpush delay-sweep --delays 0:8 --trials 2 --out out/latency_sweep
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from strawpush.bench.experiments import BenchConfig, Case
from strawpush.bench.report import controller_label, figure, md_table, result_key, save_figure
from strawpush.bench.run import run_bench
from strawpush.control.registry import controller_entry
from strawpush.core.config import check_int
from strawpush.core.delays import MAX_DELAY_FRAMES, DelayConfig
from strawpush.core.errors import ConfigError

__all__ = ["CASES", "CONTROLLERS", "GAINS", "parse_delays", "run_delay_sweep"]

CASES = [Case("I", "single", "linear", z) for z in (1, 2, 3)] + [
    Case("II", "single", "circular", 3)
]
GAINS = {"kp": [5.0, 5.0] + [0.0] * 8, "kd": [0.625, 0.625] + [0.0] * 8}
#: the default controllers; d-FPC and the oracle with :data:`GAINS`, others with their defaults
CONTROLLERS = ("pd", "dfpc", "oracle_dfpc")
_WITH_GAINS = ("dfpc", "oracle_dfpc")
#: the ground-truth max displacement's mean and std in a benchmark's rows
_MEAN, _STD = (
    result_key("gt", "max_displacement_mm"),
    result_key("gt", "max_displacement_mm", "std"),
)


def parse_delays(text: str) -> list[int]:
    """``"0:8"`` -> [0, 1, ..., 8]; ``"3"`` -> [3]; each within 0..MAX_DELAY_FRAMES."""
    lo, _, hi = text.partition(":")
    try:
        a, b = int(lo), int(hi or lo)
    except ValueError:
        raise ConfigError(
            f"delays must be LO:HI or one number of frames, got {text!r}", param="delays"
        ) from None
    for v in (a, b):
        check_int("delays", v, 0, MAX_DELAY_FRAMES)
    if b < a:
        raise ConfigError(f"delays must be LO:HI with LO <= HI, got {text!r}", param="delays")
    return list(range(a, b + 1))


def _run_point(
    out: Path,
    loop: DelayConfig,
    controllers: dict,
    trials: int,
    workers: int,
    cases: Sequence[Case],
) -> dict:
    cfg = BenchConfig(controllers=controllers, trials=trials, delay=loop)
    return run_bench(
        out / f"sensing{loop.sensing_frames}_compute{loop.compute_frames}",
        cfg,
        tables=sorted({case.table for case in cases}),
        cases=cases,
        workers=workers,
        progress=False,
        plots=False,
        quiet=True,
    )


def _table(
    res: dict[int, dict], base: dict, cases: Sequence[Case], controllers: Sequence[str]
) -> tuple[dict, str]:
    """{(case, controller): [(delay, mean, std)]} and the Markdown table of the sweep."""
    series: dict[tuple[str, str], list[tuple[int, float, float]]] = {}
    for s, r in sorted(res.items()):
        for row in r["rows"]:
            key = (row["case"], row["controller"])
            m, sd = row[_MEAN], row[_STD]
            series.setdefault(key, []).append((s, m, sd))
    ol = {row["case"]: row[_MEAN] for row in base["rows"]}
    ds = sorted(res)
    rows = []
    for case in [c.key for c in cases]:
        rows.append([case, controller_label("open_loop"), *(f"{ol[case]:.2f}" for _ in ds)])
        for ctrl in controllers:
            vals = {d: (m, sd) for d, m, sd in series.get((case, ctrl), [])}
            cells = [f"{vals[d][0]:.2f} ± {vals[d][1]:.2f}" if d in vals else "-" for d in ds]
            rows.append([case, controller_label(ctrl), *cells])
    return series, md_table(["case", "controller", *(str(d) for d in ds)], rows)


def _plot(
    path: Path,
    series: dict,
    base: dict,
    compute: int,
    trials: int,
    cases: Sequence[Case],
    controllers: Sequence[str],
) -> None:
    ol = {row["case"]: row[_MEAN] for row in base["rows"]}
    fig, axes = figure(1, len(cases), figsize=(4.0 * len(cases), 3.8), sharey=True, squeeze=False)
    axes = axes[0]
    for ax, case in zip(axes, [c.key for c in cases], strict=True):
        e = controller_entry("open_loop")
        ax.axhline(ol[case], color=e.color, ls=e.line, label=controller_label("open_loop"))
        for ctrl in controllers:
            pts = series.get((case, ctrl), [])
            if not pts:
                continue
            d, m, sd = (np.array(v) for v in zip(*pts, strict=True))
            e = controller_entry(ctrl)
            ax.errorbar(
                d, m, yerr=sd, color=e.color, ls=e.line, marker="o", ms=4, capsize=2,
                label=controller_label(ctrl),
            )  # fmt: skip
        ax.set_title(case.split("/", 1)[1].replace("/", " "))
        ax.set_xlabel("sensing delay [frames of 1/60 s]")
        ax.grid(alpha=0.3)
    # every line in view, the open-loop ones included (the axes share y)
    top = max([*ol.values(), *(m + sd for pts in series.values() for _, m, sd in pts)])
    axes[0].set_ylim(0.0, 1.08 * top)
    axes[0].set_ylabel("max displacement [mm] (ground truth)")
    handles, labels = axes[0].get_legend_handles_labels()  # below the plots: no line hidden
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=len(labels))
    fig.suptitle(
        f"Max stem displacement vs sensing delay (compute delay {compute} frames; "
        f"{trials} trials per point, mean ± std)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0.0, 0.08, 1.0, 1.0))
    save_figure(fig, path)


def run_delay_sweep(
    out: Path,
    delays: Sequence[int],
    img: Path,
    compute_frames: int = 0,
    trials: int = 2,
    workers: int = 1,
    cases: Sequence[Case] = tuple(CASES),
    controllers: Sequence[str] = CONTROLLERS,
    log=print,
) -> str:
    """Run the sweep (resumable: one benchmark folder per point under ``out``), write the figure
    to ``img`` and return the Markdown table of the numbers. ``controllers``: any names the
    registry resolves (a user's ``module:Class`` too); d-FPC and the oracle run with
    :data:`GAINS`, the others with their defaults."""
    c = compute_frames
    loops = {s: DelayConfig(sensing_frames=s, compute_frames=c) for s in delays}  # checked first
    base = _run_point(out, DelayConfig(), {"open_loop": {}}, trials, workers, cases)
    settings = {n: dict(GAINS) if n in _WITH_GAINS else {} for n in controllers}
    res = {}
    for s, loop in loops.items():
        res[s] = _run_point(out, loop, settings, trials, workers, cases)
        log(f"sensing delay {s} (+ compute {c}) frames: done")
    series, md = _table(res, base, cases, controllers)
    _plot(img, series, base, c, trials, cases, controllers)
    return md
