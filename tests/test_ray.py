"""The Ray backend on a real local Ray head (loopback): results, retries after a killed worker,
and `strawpush generate push|clm --ray` writing the same dataset as a local run."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

ray = pytest.importorskip("ray")

from strawpush.cli import main as cli_main  # noqa: E402
from strawpush.collect.generate_push import GeneratorConfig, generate  # noqa: E402
from strawpush.core.errors import ConfigError  # noqa: E402
from strawpush.core.parallel import (  # noqa: E402
    ExecutionError,
    RunStats,
    run_tasks,
    start_local_ray,
)
from strawpush.data.schema import CLM_KEYS, PUSH_KEYS  # noqa: E402
from strawpush.data.store import Dataset  # noqa: E402
from strawpush.data.validate import validate  # noqa: E402

FAST = GeneratorConfig(seed=3, randomize_scene=True)  # as in test_generate_push
N_EPISODES = 8


@pytest.fixture(scope="module")
def ray_head():
    """A private 2-CPU Ray head on 127.0.0.1 for this module; its address; shut down after."""
    if ray.is_initialized():
        ray.shutdown()
    temp = tempfile.mkdtemp(prefix="sp-ray-", dir="/tmp")  # short: Ray's socket paths
    # the workers import this test module to run its tasks: put tests/ on their path
    old = os.environ.get("PYTHONPATH")
    here = str(Path(__file__).resolve().parent)
    os.environ["PYTHONPATH"] = os.pathsep.join([here, *([old] if old else [])])
    try:
        start_local_ray(ray, 2, _temp_dir=temp, log_to_driver=False)
    finally:
        if old is None:
            os.environ.pop("PYTHONPATH")
        else:
            os.environ["PYTHONPATH"] = old
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()
        shutil.rmtree(temp, ignore_errors=True)


@pytest.fixture(scope="module")
def local_ref(tmp_path_factory):
    """The reference: the same episodes generated locally in this process."""
    out = tmp_path_factory.mktemp("local") / "push"
    generate(out, N_EPISODES, FAST, workers=1, progress=False)
    return Dataset.open(out)


def _assert_same_episodes(ds: Dataset, ref: Dataset, n: int) -> None:
    assert sorted(ds.done()) == list(range(n))
    for i in range(n):
        a, meta_a = ds.read_item(i)
        b, meta_b = ref.read_item(i)
        for k in (k for k, key in PUSH_KEYS.items() if not key.clock):  # a clock's differ
            np.testing.assert_array_equal(a[k], b[k], err_msg=f"episode {i} key {k}")
        assert meta_a == meta_b, f"episode {i} attributes"


# --- tasks run by the Ray workers (top-level, so that they pickle by reference) -------------
_STATE: dict[str, int] = {}


def _set_offset(k: int) -> None:
    _STATE["offset"] = k


def _square_plus(x: int) -> tuple[int, int, int]:
    return x, x * x + _STATE.get("offset", 0), os.getpid()


def _die_once(job: tuple[int, str]) -> tuple[int, int]:
    """Item 2 kills its own worker process the first time it runs (a flag file says so)."""
    x, flag_dir = job
    if x == 2:
        try:
            fd = os.open(os.path.join(flag_dir, "died"), os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            pass
        else:
            os.close(fd)
            os.kill(os.getpid(), signal.SIGKILL)
    return x, os.getpid()


def _always_die(x: int) -> int:
    os.kill(os.getpid(), signal.SIGKILL)
    return x


def _refuse_3(job: tuple[int, str]) -> int:
    x, log = job
    with open(log, "a") as f:
        f.write(f"{x}\n")
    if x == 3:
        raise ConfigError("item 3 is refused (test)")
    return x


# --- run_tasks on Ray -----------------------------------------------------------------------
def test_ray_yields_every_result_once_from_initialised_workers(ray_head):
    st = RunStats()
    out = list(
        run_tasks(
            _square_plus,
            range(20),
            backend="ray",
            initializer=_set_offset,
            initargs=(5,),
            stats=st,
        )
    )
    assert sorted(r[0] for r in out) == list(range(20))
    assert all(r[1] == r[0] ** 2 + 5 for r in out), "the initializer ran in every worker"
    assert os.getpid() not in {r[2] for r in out}
    assert st.backend == "ray" and st.slots == 2 and st.tasks == 20
    assert st.overhead_ms < 1000
    assert ray.is_initialized(), "a Ray session the caller started is left running"


def test_a_killed_worker_is_retried_and_its_task_done_once(ray_head, tmp_path):
    jobs = [(x, str(tmp_path)) for x in range(6)]
    out = list(run_tasks(_die_once, jobs, backend="ray"))
    assert (tmp_path / "died").exists(), "the worker of item 2 was killed"
    assert sorted(r[0] for r in out) == list(range(6))


def test_a_task_whose_workers_keep_dying_fails_clearly(ray_head):
    with pytest.raises(ExecutionError, match=r"worker died 2 time\(s\).*re-run to resume"):
        list(run_tasks(_always_die, [7], backend="ray", max_retries=1))


def test_an_exception_in_fn_is_raised_as_it_was_and_not_retried(ray_head, tmp_path):
    log = tmp_path / "calls.txt"
    with pytest.raises(ConfigError, match="item 3 is refused"):
        list(run_tasks(_refuse_3, [(x, str(log)) for x in range(6)], backend="ray", workers=1))
    calls = log.read_text().split()
    assert calls.count("3") == 1


# --- generate on Ray ------------------------------------------------------------------------
def _ancestors(pid: int) -> set[int]:
    out = set()
    while pid > 1:
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            break
        pid = int(stat.rsplit(")", 1)[1].split()[1])
        out.add(pid)
    return out


def _busy_ray_worker() -> int | None:
    """PID of one of *this* test's Ray workers that is running a task right now."""
    me = os.getpid()
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes()
        except OSError:
            continue
        if cmd.startswith(b"ray::_ray_task") and me in _ancestors(int(d.name)):
            return int(d.name)
    return None


def test_generate_push_on_ray_survives_a_killed_worker_and_equals_local(
    ray_head, local_ref, tmp_path
):
    out = tmp_path / "ray"
    killed: dict[str, int] = {}
    stop = threading.Event()

    def killer() -> None:  # once an episode is done, SIGKILL a worker in the middle of one
        while not stop.is_set():
            done = len(list((out / "episodes").glob("*.h5"))) if out.exists() else 0
            pid = _busy_ray_worker() if done >= 1 else None
            if pid is not None:
                os.kill(pid, signal.SIGKILL)
                killed.update(pid=pid, done=done)
                return
            time.sleep(0.01)

    t = threading.Thread(target=killer, daemon=True)
    t.start()
    try:
        s = generate(out, N_EPISODES, FAST, backend="ray", progress=False)
    finally:
        stop.set()
        t.join(10)
    assert killed, "no busy Ray worker was found to kill"
    assert killed["done"] < N_EPISODES
    assert s["written"] == N_EPISODES and s["failed"] == [] and s["backend"] == "ray"
    assert s["workers"] == 2 and s["overhead_ms"] >= 0
    rep = validate(out)
    assert rep.ok, rep.problems
    assert rep.items == N_EPISODES and not list((out / "episodes").glob("*.tmp"))
    assert Dataset.open(out).failures() == []
    _assert_same_episodes(Dataset.open(out), local_ref, N_EPISODES)


def _cli(out: Path, address: str, episodes: int) -> list[str]:
    return [
        sys.executable, "-m", "strawpush.cli", "generate", "push", "--out", str(out),
        "--episodes", str(episodes), "--seed", "3", "--no-progress", "--ray", address,
    ]  # fmt: skip


def test_cli_driver_killed_mid_run_resumes_on_the_cluster(ray_head, local_ref, tmp_path):
    """`--ray ADDRESS` from another process; SIGKILL that driver, re-run, nothing lost/doubled."""
    out = tmp_path / "cli"
    cmd = _cli(out, ray_head, N_EPISODES)
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    ep_dir = out / "episodes"
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if ep_dir.exists() and len(list(ep_dir.glob("*.h5"))) >= 2:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(list(ep_dir.glob("*.h5")))
    assert 2 <= done_before < N_EPISODES
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"{N_EPISODES}/{N_EPISODES} episodes done" in r.stdout
    assert "Ray task slot(s)" in r.stdout and "ms per episode" in r.stdout
    assert validate(out).ok
    _assert_same_episodes(Dataset.open(out), local_ref, N_EPISODES)


def test_cli_generate_clm_on_ray_equals_local(ray_head, tmp_path, capsys):
    small = [
        "--locations", "2", "--spacing", "10", "--faces", "0", "--penetrations", "1", "2",
        "--samples-per-shard", "2", "--no-progress",
    ]  # fmt: skip
    a, b = tmp_path / "local", tmp_path / "ray"
    assert cli_main(["generate", "clm", "--out", str(a), *small]) == 0
    assert cli_main(["generate", "clm", "--out", str(b), *small, "--ray", ray_head]) == 0
    text = capsys.readouterr().out
    assert "4 new samples in 2 shards" in text and "Ray task slot(s)" in text
    da, db = Dataset.open(a), Dataset.open(b)
    assert sorted(db.done()) == sorted(da.done()) == [0, 1]
    for i in (0, 1):
        x, mx = da.read_item(i)
        y, my = db.read_item(i)
        for k in CLM_KEYS:
            np.testing.assert_array_equal(x[k], y[k], err_msg=k)
        assert mx == my
    # resuming on Ray with nothing left to do writes nothing
    mtimes = {p.name: p.stat().st_mtime_ns for p in db.item_paths()}
    assert cli_main(["generate", "clm", "--out", str(b), *small, "--ray", ray_head]) == 0
    assert {p.name: p.stat().st_mtime_ns for p in db.item_paths()} == mtimes


def test_bench_and_sweep_on_ray_equal_local(ray_head, tmp_path):
    """`strawpush bench --ray` / `sweep --ray`: the same trials and figures as in-process."""
    from strawpush.bench.experiments import BenchConfig
    from strawpush.bench.run import run_bench
    from strawpush.bench.sweep import run_sweep

    cfg = BenchConfig(controllers={"open_loop": {}}, trials=2)
    kw = {"tables": ["I"], "zones": [3], "progress": False, "quiet": True, "plots": False}
    local = run_bench(tmp_path / "local", cfg, **kw)
    remote = run_bench(tmp_path / "ray", cfg, backend="ray", address=ray_head, **kw)

    def physics(rows):  # everything but the timings, which differ run to run
        return [{k: v for k, v in r.items() if "compute_ms" not in k} for r in rows]

    assert physics(local["rows"]) == physics(remote["rows"])
    assert physics(t["gt"] for t in local["trials"]) == physics(t["gt"] for t in remote["trials"])
    base = BenchConfig(controllers={"pd": {}}, trials=1, seed=100)
    pts = [{"scene.membrane_stiffness": 60.0}]
    a = run_sweep(tmp_path / "sl", "pd", pts, base, ["I"], [3], progress=False)
    b = run_sweep(
        tmp_path / "sr",
        "pd",
        pts,
        base,
        ["I"],
        [3],
        backend="ray",
        address=ray_head,
        progress=False,
    )
    assert a["points"][0]["objective"] == b["points"][0]["objective"]
