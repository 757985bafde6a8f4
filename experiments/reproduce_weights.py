"""Reproduce the shipped CLM, TFM and location-predictor weights from nothing, with one command.

    python experiments/reproduce_weights.py WORK [--workers 2] [--tfm-minutes 32] [--install]

Runs, each step resumable (re-running the command continues where it stopped; a finished step
is not redone):

1. ``strawpush generate push --out WORK/ds430 --workers 2 --delay lab`` - the 430-episode
   pushing set on the default (shear, dense-dot) finger, recorded under the ``lab`` loop;
2. ``strawpush generate clm --out WORK/clm_big ...`` - the scaled-up calibration set;
3. ``strawpush train clm`` on both (:data:`CLM_TRAIN`), then the dead-unit pruning export
   (:func:`strawpush.models.clm.export_pruned`) to ``WORK/clm_base.pt``;
4. ``strawpush train tfm`` on the pushing set with the CLM-consistency loss read by that CLM
   (:data:`TFM_TRAIN`), stopping before an epoch would end past ``--tfm-minutes``, then the
   float32 export to ``WORK/tfm_default.pt``;
5. the fine-tuning sets (:data:`FT_SETS`): the calibration set again under randomised cameras,
   200 pushes under randomised cameras and 200 with large wrist turns (residuals up to 1 rad/s
   in every episode, half of them clusters);
6. ``strawpush train clm --init WORK/clm_base.pt`` on all five sets (:data:`CLM_FINETUNE`),
   then the pruning export over all five to ``WORK/clm_default.pt``;
7. ``strawpush train locpred`` on the pushing set read by that CLM, exported in float32 to
   ``WORK/locpred_default.pt``;

and writes ``WORK/reproduce.json`` (every command, its wall time, the machine). ``--install``
copies the three files over ``src/strawpush/models/weights/`` (their ``.json`` records are
written by hand: the commands, the figures of ``strawpush evaluate``).
docs/models.md gives the commands the shipped weights were trained with and their timings.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

CLM_SET = [
    "--locations", "19", "--spacing", "2.5",
    "--faces", "-60", "-40", "-20", "0", "20", "40", "60",
    "--penetrations", "1", "1.5", "2", "2.5", "3",
    "--random-angles", "10", "--stiffness-range", "50", "75",
]  # fmt: skip
#: the CLM's training run: every in-contact push frame, calibration samples 4x per epoch, each
#: push frame labelled with its own row (what the shipped CLM saw: its set predates the
#: tactile_lag record; trained on the images' moments the same recipe overfit, docs/models.md)
CLM_TRAIN = [
    "--epochs", "24", "--patience", "8", "--set", "push_stride=1", "--set", "clm_repeat=4",
    "--set", 'push_labels="frame"',
]  # fmt: skip
#: the TFM's: L1 + 0.1 x the CLM reading's error at t+4, t+7, t+10, lr 1e-3, cosine over 8
#: epochs (the time budget usually stops it earlier)
TFM_TRAIN = [
    "--lr", "1e-3", "--epochs", "8", "--patience", "3",
    "--set", "clm_loss_weight=0.1", "--set", "clm_loss_steps=[3,6,9]",
]  # fmt: skip
#: the fine-tune of the base CLM: 3 epochs at lr 3e-4, images with 1 grey level of noise
CLM_FINETUNE = [
    "--epochs", "3", "--patience", "8", "--lr", "3e-4", "--set", "noise_grey=1.0",
    "--set", "push_stride=1", "--set", "clm_repeat=4", "--set", 'push_labels="frame"',
]  # fmt: skip
#: its extra sets: (folder, generate arguments)
FT_SETS = [
    ("clm_rand", ["clm", *CLM_SET, "--camera", "randomized"]),
    ("ds_rand", ["push", "--episodes", "200", "--seed", "5", "--delay", "lab",
                 "--camera", "randomized"]),
    ("ds_turn", ["push", "--episodes", "200", "--seed", "13", "--delay", "lab",
                 "--residual-max", "1.0", "--residual-fraction", "1.0",
                 "--cluster-fraction", "0.5"]),
]  # fmt: skip
WEIGHTS = Path(__file__).resolve().parents[1] / "src" / "strawpush" / "models" / "weights"


def _run(cmd: list[str], log: list[dict]) -> None:
    print("$ " + " ".join(cmd), flush=True)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    log.append({"command": " ".join(cmd), "seconds": round(time.perf_counter() - t0, 1)})


def _export_pruned(run: Path, data: list[str], dst: Path, log: list[dict]) -> None:
    from strawpush.models.clm import export_pruned  # loads torch

    t0 = time.perf_counter()
    if not dst.exists():
        export_pruned(run, [Path(d) for d in data], dst)
    log.append({"command": f"export_pruned({run.name}) -> {dst.name}",
                "seconds": round(time.perf_counter() - t0, 1)})  # fmt: skip


def _hidden(ckpt: Path) -> str:
    from strawpush.models.checkpoints import read_checkpoint  # loads torch

    return json.dumps(read_checkpoint(ckpt, "clm")["config"]["hidden"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("work", type=Path, help="working folder (datasets, runs, weights)")
    ap.add_argument("--workers", type=int, default=2, help="processes generating the datasets")
    ap.add_argument("--threads", type=int, default=None, help="torch threads while training")
    ap.add_argument("--tfm-minutes", type=float, default=32.0, help="the TFM's time budget")
    ap.add_argument("--install", action="store_true", help="copy the weights into the package")
    args = ap.parse_args()
    work = args.work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    exe = shutil.which("strawpush", path=str(Path(sys.executable).parent)) or "strawpush"
    sp = [exe]
    threads = [] if args.threads is None else ["--threads", str(args.threads)]
    log: list[dict] = []
    t0 = time.perf_counter()
    _run([*sp, "generate", "push", "--out", str(work / "ds430"), "--workers",
          str(args.workers), "--delay", "lab", "--no-progress"], log)  # fmt: skip
    _run([*sp, "generate", "clm", "--out", str(work / "clm_big"), *CLM_SET], log)
    data = [str(work / "clm_big"), str(work / "ds430")]
    _run([*sp, "train", "clm", "--data", *data, "--out", str(work / "runs" / "clm"),
          *CLM_TRAIN, *threads, "--no-progress"], log)  # fmt: skip
    _export_pruned(work / "runs" / "clm", data, work / "clm_base.pt", log)
    clm = json.dumps(str(work / "clm_base.pt"))
    _run([*sp, "train", "tfm", "--data", str(work / "ds430"), "--out", str(work / "runs" / "tfm"),
          *TFM_TRAIN, "--set", f"clm={clm}", "--max-minutes", str(args.tfm_minutes),
          *threads, "--no-progress"], log)  # fmt: skip
    from strawpush.models.checkpoints import export_checkpoint  # loads torch

    export_checkpoint(work / "runs" / "tfm", work / "tfm_default.pt", "tfm", half=False)
    for name, gen in FT_SETS:
        _run([*sp, "generate", gen[0], "--out", str(work / name), *gen[1:], "--workers",
              str(args.workers), "--no-progress"], log)  # fmt: skip
    data = [str(work / d) for d in ("clm_big", "clm_rand", "ds430", "ds_rand", "ds_turn")]
    _run([*sp, "train", "clm", "--data", *data, "--out", str(work / "runs" / "clm_ft"),
          "--init", str(work / "clm_base.pt"), "--set", f"hidden={_hidden(work / 'clm_base.pt')}",
          *CLM_FINETUNE, *threads, "--no-progress"], log)  # fmt: skip
    _export_pruned(work / "runs" / "clm_ft", data, work / "clm_default.pt", log)
    clm = json.dumps(str(work / "clm_default.pt"))
    _run([*sp, "train", "locpred", "--data", str(work / "ds430"), "--out",
          str(work / "runs" / "locpred"), "--set", f"clm={clm}", *threads, "--no-progress"],
         log)  # fmt: skip
    export_checkpoint(work / "runs" / "locpred", work / "locpred_default.pt", "locpred", half=False)
    summary = {
        "steps": log,
        "total_seconds": round(time.perf_counter() - t0, 1),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs",
    }
    (work / "reproduce.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary, indent=1))
    if args.install:
        for name in ("clm_default.pt", "tfm_default.pt", "locpred_default.pt"):
            shutil.copy2(work / name, WEIGHTS / name)
        print(f"installed into {WEIGHTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
