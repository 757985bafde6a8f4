"""When does prediction pay, and under which loop and camera? Table I for every predictor d-FPC
can run, under three loops and two cameras.

    python experiments/prediction_ablation.py OUT [--trials 3] [--seed 0] [--workers 2]
        [--loops ideal,lab,lab+compute_frames=4] [--cameras ideal,real] [--clm RUN] [--tfm RUN]

Predictors (each a controller of ``strawpush bench``): none (``pd``: PD on the current reading),
the newest reading held (d-FPC with ``dfpc.predictor=copy_last``), the TFM's frames read by the
CLM (``dfpc``, the paper's path), the location MLP (``dfpc.predictor=location``), the true future
frames read by the CLM (``oracle_frames``: a perfect TFM with this CLM) and the true future
locations (``oracle_dfpc``); the last two are privileged (sim only). Open loop is run for the
ratios.
Loops: ``ideal``, ``lab`` and ``lab`` with a 4-frame compute delay (about the paper's 55-60 ms
d-FPC step at 60 Hz); a loop is a delay spec of docs/delays.md with ``+`` in place of its
commas. d-FPC's default gains (kp 3 and kd 0.375 on each of the 5 frames after its action lands)
fit a loop delay of up to 5 frames in the 10-frame horizon; under a longer one the same sums are
spread evenly over the steps that still fit (untuned). Every point is a benchmark folder
``OUT/<loop>__<camera>`` (resumable; the two d-FPC variants in
``OUT/<loop>__<camera>__<predictor>``); the script prints the max displacement [mm, ground truth,
mean over the trials] per zone, each predictor's ratio to PD, and writes ``OUT/ablation.md``,
``OUT/ablation.json`` and ``OUT/ablation.png``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from strawpush.bench.report import figure, result_key, save_figure
from strawpush.control.dfpc import DFPCConfig
from strawpush.core.delays import delay_from

PREDICTORS = (
    ("pd", "none (PD)"),
    ("copy_last", "copy-last"),
    ("dfpc", "TFM + CLM (d-FPC)"),
    ("location", "location MLP"),
    ("oracle_frames", "true frames + CLM (privileged)"),
    ("oracle_dfpc", "true locations (privileged)"),
)
#: d-FPC with another ``dfpc.predictor``: its own benchmark folder beside the point's (the same
#: seeds, so its trials are paired with the others')
VARIANTS = ("copy_last", "location")


def _bench(out: Path, loop: str, camera: str, a: argparse.Namespace, names: str) -> dict:
    cmd = [sys.executable, "-m", "strawpush.cli", "bench", "--out", str(out), "--tables", "I",
           "--controllers", names, "--trials", str(a.trials), "--seed", str(a.seed),
           "--delay", loop.replace("+", ","), "--camera", camera, "--workers", str(a.workers),
           "--no-plots", "--no-progress"]  # fmt: skip
    for flag in ("clm", "tfm"):
        if getattr(a, flag):
            cmd += [f"--{flag}", getattr(a, flag)]
    d, cfg = delay_from(loop.replace("+", ",")).total_frames, DFPCConfig()
    n = min(5, cfg.horizon - d)
    if n < 5:  # the default gains' frames would pass the horizon: the same sums on n steps
        pad = [0.0] * (cfg.horizon - n)
        cmd += [f"--set=dfpc.kp={[sum(cfg.kp) / n] * n + pad}"]
        cmd += [f"--set=dfpc.kd={[sum(cfg.kd) / n] * n + pad}"]
    if names in VARIANTS:
        cmd[cmd.index("--controllers") + 1] = "dfpc"
        cmd += [f"--set=dfpc.predictor={names}"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return json.loads((out / "results.json").read_text())


def _point(out: Path, loop: str, camera: str, a: argparse.Namespace) -> dict[str, list[float]]:
    """Every predictor's zone means at one loop x camera point."""
    names = ",".join(["open_loop", *(c for c, _ in PREDICTORS if c not in VARIANTS)])
    m = _means(_bench(out, loop, camera, a, names))
    for v in VARIANTS:
        m[v] = _means(_bench(out.with_name(f"{out.name}__{v}"), loop, camera, a, v))["dfpc"]
    return m


def _means(res: dict) -> dict[str, list[float]]:
    """controller -> mean max displacement in zones 1, 2, 3."""
    by: dict[str, dict[int, float]] = {}
    for r in res["rows"]:
        by.setdefault(r["controller"], {})[r["zone"]] = r[result_key("gt", "max_displacement_mm")]
    return {c: [z[k] for k in (1, 2, 3)] for c, z in by.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--loops", default="ideal,lab,lab+compute_frames=4")
    ap.add_argument("--cameras", default="ideal,real")
    ap.add_argument("--clm", default=None, help="CLM weights (default: the shipped)")
    ap.add_argument("--tfm", default=None, help="TFM weights (default: the shipped)")
    a = ap.parse_args()
    points = [(lp, cam) for cam in a.cameras.split(",") for lp in a.loops.split(",")]
    table = {}
    for lp, cam in points:
        table[f"{lp}__{cam}"] = _point(a.out / f"{lp}__{cam}", lp, cam, a)
    lines = [
        f"Table I, {a.trials} trials per zone from seed {a.seed}; max stem displacement [mm, "
        "ground truth], zones 1 / 2 / 3; in brackets the mean over zones relative to PD.",
        "",
        "| loop | camera | open loop | " + " | ".join(lbl for _, lbl in PREDICTORS) + " |",
        "|---|---|---|" + "---|" * len(PREDICTORS),
    ]
    for lp, cam in points:
        m = table[f"{lp}__{cam}"]
        pd = sum(m["pd"]) / 3
        cells = [" / ".join(f"{v:.2f}" for v in m["open_loop"])]
        for c, _ in PREDICTORS:
            cells.append(" / ".join(f"{v:.2f}" for v in m[c]) + f" ({sum(m[c]) / 3 / pd:.2f})")
        lines.append(f"| {lp.replace('+', ',')} | {cam} | " + " | ".join(cells) + " |")
    md = "\n".join(lines) + "\n"
    (a.out / "ablation.md").write_text(md)
    (a.out / "ablation.json").write_text(json.dumps(table, indent=1))
    print(md)
    fig, axes = figure(1, len(a.cameras.split(",")), figsize=(11, 4.2), sharey=True, squeeze=False)
    loops = a.loops.split(",")
    for ax, cam in zip(axes[0], a.cameras.split(","), strict=True):
        for c, lbl in (("open_loop", "open loop"), *PREDICTORS):
            ys = [sum(table[f"{lp}__{cam}"][c]) / 3 for lp in loops]
            ax.plot(range(len(loops)), ys, marker="o", ls=":" if c == "open_loop" else "-",
                    label=lbl)  # fmt: skip
        ax.set_xticks(range(len(loops)), [lp.replace("+", ",\n") for lp in loops], fontsize=8)
        ax.set_title(f"camera {cam}", fontsize=10)
        ax.set_xlabel("loop delay profile")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("max stem displacement [mm], mean of zones 1-3")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8)
    fig.suptitle(f"Table I: which predictor pays, by loop and camera ({a.trials} trials per zone)",
                 fontsize=10)  # fmt: skip
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    save_figure(fig, a.out / "ablation.png")
    print(f"wrote {a.out / 'ablation.md'}, {a.out / 'ablation.json'}, {a.out / 'ablation.png'}")


if __name__ == "__main__":
    main()
