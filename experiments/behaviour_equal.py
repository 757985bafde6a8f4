"""Does a restructure keep behaviour identical? Record the same runs before and after, compare.

    python experiments/behaviour_equal.py record OUT     # on the tree before (and again after)
    python experiments/behaviour_equal.py compare BEFORE AFTER

``record`` runs, into ``OUT``: Table I with open loop, PD and d-FPC, one trial each, in the
``lab`` and the ``ideal`` loop (``strawpush bench``), and a 4-episode ``strawpush generate push``
under the lab loop, with 2 workers. ``compare`` checks every trial field - metrics, the per-frame
series, options, delays - for equality, leaving out only what a clock measures (``wall_s`` and
the ``compute_ms_*`` metrics), and every array and attribute of every dataset episode, bit for
bit (the ``meta`` attribute without its timing keys; of the ``compute_ms`` array only its
shape). It prints each difference and exits 1 if there is one. To record the tree before a
change, check it out beside this one (``git worktree add ../before REV``) and run this script
there with ``PYTHONPATH=../before/src``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

_CLOCK = ("wall_s", "compute_ms_mean", "compute_ms_std", "compute_ms_median")
_META_CLOCK = ("compute_ms", "wall_s", "seconds", "created", "elapsed_s")


def _strawpush(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "strawpush.cli", *args], check=True)


def record(out: Path) -> None:
    for loop in ("lab", "ideal"):
        _strawpush(
            "bench", "--out", str(out / f"bench_{loop}"), "--tables", "I", "--trials", "1",
            "--controllers", "open_loop,pd,dfpc", "--delay", loop, "--workers", "2",
            "--no-plots", "--no-progress",
        )  # fmt: skip
    _strawpush(
        "generate", "push", "--out", str(out / "push4"), "--episodes", "4", "--workers", "2",
        "--delay", "lab", "--no-progress",
    )  # fmt: skip


def _drop_clock(x):
    if isinstance(x, dict):
        return {k: _drop_clock(v) for k, v in x.items() if k not in _CLOCK}
    if isinstance(x, list):
        return [_drop_clock(v) for v in x]
    return x


def _compare_trials(a: Path, b: Path) -> list[str]:
    bad = []
    names = sorted(p.name for p in (a / "trials").glob("*.json"))
    if names != sorted(p.name for p in (b / "trials").glob("*.json")):
        return [f"{a.name}: the trial files differ"]
    for n in names:
        ra = _drop_clock(json.loads((a / "trials" / n).read_text()))
        rb = _drop_clock(json.loads((b / "trials" / n).read_text()))
        for k in sorted(set(ra) | set(rb)):
            if ra.get(k) != rb.get(k):
                bad.append(f"{a.name}/{n}: field {k!r} differs")
    return bad


def _meta(attrs) -> dict:
    m = json.loads(attrs.get("meta", "{}"))
    return {k: v for k, v in m.items() if k not in _META_CLOCK}


def _compare_episodes(a: Path, b: Path) -> list[str]:
    bad = []
    files = sorted(p.relative_to(a) for p in a.rglob("*.h5"))
    if files != sorted(p.relative_to(b) for p in b.rglob("*.h5")):
        return [f"{a.name}: the episode files differ"]
    for f in files:
        with h5py.File(a / f) as fa, h5py.File(b / f) as fb:
            if sorted(fa) != sorted(fb):
                bad.append(f"{f}: the arrays differ ({sorted(fa)} vs {sorted(fb)})")
                continue
            for k in fa:
                x, y = fa[k][()], fb[k][()]
                if k in _META_CLOCK:  # compute_ms: a clock's reading, the frames must match
                    if x.shape != y.shape:
                        bad.append(f"{f}: array {k!r} has another shape")
                    continue
                nan = isinstance(x, np.ndarray) and x.dtype.kind in "fc"
                if not np.array_equal(x, y, equal_nan=nan):
                    bad.append(f"{f}: array {k!r} differs")
            if _meta(fa.attrs) != _meta(fb.attrs):
                bad.append(f"{f}: meta differs")
    return bad


def compare(a: Path, b: Path) -> int:
    bad = [*_compare_trials(a / "bench_lab", b / "bench_lab")]
    bad += _compare_trials(a / "bench_ideal", b / "bench_ideal")
    bad += _compare_episodes(a / "push4", b / "push4")
    n_trials = len(list((a / "bench_lab" / "trials").glob("*.json")))
    n_trials += len(list((a / "bench_ideal" / "trials").glob("*.json")))
    n_eps = len(list((a / "push4").rglob("*.h5")))
    for line in bad:
        print(line)
    verdict = "identical" if not bad else f"{len(bad)} difference(s)"
    print(f"{n_trials} trials and {n_eps} episodes compared: {verdict}")
    return 1 if bad else 0


def main() -> int:
    if len(sys.argv) == 3 and sys.argv[1] == "record":
        record(Path(sys.argv[2]))
        return 0
    if len(sys.argv) == 4 and sys.argv[1] == "compare":
        return compare(Path(sys.argv[2]), Path(sys.argv[3]))
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
