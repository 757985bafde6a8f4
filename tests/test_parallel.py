"""strawpush.core.parallel, local backend: results, initializer, errors, statistics, missing Ray."""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import signal
import socket
import sys
import time

import pytest

from strawpush.cli import main as cli_main
from strawpush.cli.common import add_parallel_arguments, backend_of
from strawpush.core.errors import ConfigError, StrawpushError
from strawpush.core.parallel import ExecutionError, RunStats, check_backend, run_tasks

_OFFSET: dict[str, int] = {}


def _set_offset(k: int) -> None:
    _OFFSET["k"] = k


def _square_plus(x: int) -> tuple[int, int, int]:
    return x, x * x + _OFFSET.get("k", 0), os.getpid()


def _fail_on_3(x: int) -> int:
    if x == 3:
        raise ConfigError("item 3 is refused (test)")
    return x


def test_one_worker_runs_in_this_process_in_order():
    st = RunStats()
    out = list(
        run_tasks(_square_plus, range(5), initializer=_set_offset, initargs=(100,), stats=st)
    )
    assert [r[0] for r in out] == [0, 1, 2, 3, 4]
    assert [r[1] for r in out] == [100, 101, 104, 109, 116]
    assert {r[2] for r in out} == {os.getpid()}
    assert st.tasks == 5 and st.slots == 1 and st.backend == "local"
    assert st.busy_s >= 0 and st.wall_s >= st.startup_s >= 0


def test_process_pool_gives_every_result_once_from_initialised_workers():
    _OFFSET.clear()
    st = RunStats()
    out = list(
        run_tasks(
            _square_plus, range(12), workers=2, initializer=_set_offset, initargs=(7,), stats=st
        )
    )
    assert sorted(r[0] for r in out) == list(range(12))
    assert all(r[1] == r[0] ** 2 + 7 for r in out), "the initializer ran in every worker"
    pids = {r[2] for r in out}
    assert os.getpid() not in pids and 1 <= len(pids) <= 2
    assert st.tasks == 12 and st.slots == 2
    assert "k" not in _OFFSET, "the initializer did not run in the parent"
    assert not mp.active_children()


@pytest.mark.parametrize("workers", [1, 2])
def test_an_exception_in_fn_reaches_the_caller_as_it_was(workers):
    with pytest.raises(ConfigError, match="item 3 is refused"):
        list(run_tasks(_fail_on_3, range(6), workers=workers))
    assert not mp.active_children(), "the pool is terminated on an error"


def _die_on_2(job: tuple[int, str]) -> int:
    x, flag = job
    if x == 2:
        open(flag, "w").close()
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.05)
    return x


def test_a_killed_pool_worker_is_an_error_not_a_hang(tmp_path):
    flag = str(tmp_path / "died")
    t0 = time.perf_counter()
    got = []
    with pytest.raises(ExecutionError, match=r"local worker process died .* re-run to resume"):
        for r in run_tasks(_die_on_2, [(x, flag) for x in range(8)], workers=2):
            got.append(r)
    assert os.path.exists(flag) and 2 not in got
    assert time.perf_counter() - t0 < 30
    assert not mp.active_children(), "the pool is terminated"


def test_stopping_early_terminates_the_pool():
    gen = run_tasks(_square_plus, range(50), workers=2)
    first = next(gen)
    assert first[0] in range(50)
    gen.close()
    assert not mp.active_children()


def test_no_items_start_nothing():
    st = RunStats()
    assert list(run_tasks(_square_plus, [], workers=2, stats=st)) == []
    assert st.tasks == 0 and not mp.active_children()


def test_overhead_is_the_mean_gap_between_tasks_of_one_worker():
    st = RunStats()
    st._begin("local", 2)
    t = st._t0
    st._add("a", t + 1.0, t + 2.0)
    st._add("b", t + 0.5, t + 2.5)
    st._add("a", t + 2.010, t + 3.0)  # 10 ms after a's first task
    st._add("b", t + 2.530, t + 3.5)  # 30 ms after b's first task
    assert st.tasks == 4
    assert st.overhead_ms == pytest.approx(20.0, abs=1e-3)
    assert st.startup_s == pytest.approx(0.5, abs=1e-6)
    assert st.busy_s == pytest.approx(1.0 + 2.0 + 0.99 + 0.97)
    assert "20.0 ms per task" in st.summary()


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"backend": "dask"}, "backend must be one of ['local', 'ray']"),
        ({"workers": 0}, "workers must be in [1, 2147483647], got 0"),
        ({"workers": 1.5}, "workers must be an integer, got 1.5"),
        ({"max_retries": -1}, "max_retries must be in [0, 2147483647], got -1"),
    ],
)
def test_bad_arguments_are_refused_at_the_call(kwargs, needle):
    with pytest.raises(ConfigError) as e:
        run_tasks(_square_plus, range(3), **kwargs)
    assert needle in str(e.value)
    assert "--" not in str(e.value)  # the library names its parameter, the CLI adds the flag
    assert e.value.param == next(iter(kwargs))


def test_missing_ray_says_how_to_install_it(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(ExecutionError, match=r"pip install 'strawpush\[ray\]'"):
        check_backend("ray")
    with pytest.raises(StrawpushError, match="not installed"):
        run_tasks(_square_plus, range(3), backend="ray")
    out = tmp_path / "never"
    for what, extra in (("push", ["--episodes", "1"]), ("clm", ["--locations", "1"])):
        rc = cli_main(["generate", what, "--out", str(out), *extra, "--ray"])
        err = capsys.readouterr().err
        assert rc == 2, what
        assert "ray package" in err and "pip install 'strawpush[ray]'" in err, err
        assert "Traceback" not in err
        assert not out.exists(), "nothing is created before the backend is checked"


def test_ray_argument_parsing():
    p = argparse.ArgumentParser()
    add_parallel_arguments(p)
    assert backend_of(p.parse_args([])) == ("local", None)
    assert backend_of(p.parse_args(["--ray"])) == ("ray", None)
    assert backend_of(p.parse_args(["--ray", "10.0.0.1:6379"])) == ("ray", "10.0.0.1:6379")
    assert backend_of(argparse.Namespace()) == ("local", None)


def test_an_unreachable_cluster_fails_fast_and_clearly(tmp_path, capsys):
    ray = pytest.importorskip("ray")
    if ray.is_initialized():
        pytest.skip("a Ray session is already running in this process (it would be used)")
    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.perf_counter()
    argv = ["generate", "push", "--out", str(tmp_path / "x"), "--episodes", "1", "--no-progress"]
    rc = cli_main([*argv, "--ray", f"127.0.0.1:{port}"])
    err = capsys.readouterr().err
    assert rc == 2 and "cannot reach the Ray cluster" in err and "ray start --head" in err
    assert "Traceback" not in err and time.perf_counter() - t0 < 30
