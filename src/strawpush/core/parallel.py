"""Run one function over many items in parallel: in local processes or as Ray tasks.

``run_tasks(fn, items, *, backend="local", workers=None, address=None, initializer=None,
initargs=(), max_retries=3, stats=None)`` yields ``fn(item)`` for every item, in the order the
tasks finish (tag results with the item's index if the order matters), each at most once; it
is what ``generate push|clm``, ``bench`` and ``sweep`` fan out with (docs/scale.md).

* ``fn``, ``initializer``, the items, ``initargs`` and the results must be picklable (top-level
  functions of an importable module, plain data); ``initializer(*initargs)`` runs once per
  worker process before its first task. Keep results small: large outputs are files the task
  writes itself, atomically.
* ``backend="local"``: a ``spawn`` pool of ``workers`` processes (default 1: everything in this
  process, in item order). The workers ignore Ctrl-C (the parent terminates the pool); a worker
  that dies raises :class:`ExecutionError` within ~1 s, its task not re-run.
* ``backend="ray"``: one task per item (``num_cpus=1``) on the cluster at ``address``
  (``host:port``, ``"auto"``, ``ray://host:10001``; None: ``$RAY_ADDRESS``, else a private Ray
  on loopback with ``workers`` CPUs). A Ray already initialised here is used as it is; Ray is
  shut down only if this call started it. ``workers`` caps the tasks at once (default: the
  cluster's CPUs). A task whose worker dies is re-run up to ``max_retries`` times, so ``fn``
  must be idempotent; an exception ``fn`` raises is raised here as it was.
* Bad arguments raise :class:`ConfigError`; a missing ``ray``, an unreachable cluster, a dead
  local worker or a task out of retries :class:`ExecutionError` (checked at the call; the pool
  or cluster starts at the first result). Closing the generator early (``break``, an error,
  Ctrl-C) terminates the pool or cancels the pending Ray tasks.
* ``stats``: a :class:`RunStats` filled in as results arrive (:mod:`strawpush.core.run_stats`).
"""

from __future__ import annotations

import contextlib
import functools
import multiprocessing as mp
import os
import signal
import socket
import time
import uuid
from collections.abc import Callable, Generator, Iterable, Iterator
from typing import Any, TypeVar

from strawpush.core.config import check_int
from strawpush.core.errors import ConfigError, ExecutionError
from strawpush.core.run_stats import RunStats, timed

__all__ = [
    "BACKENDS",
    "RAY_INSTALL_HINT",
    "ExecutionError",
    "RunStats",
    "available_cores",
    "check_backend",
    "import_ray",
    "run_tasks",
    "start_local_ray",
]

BACKENDS = ("local", "ray")
RAY_INSTALL_HINT = "pip install 'strawpush[ray]' (or: pip install 'ray>=2.9')"
#: How often a local pool's parent checks, while waiting, that no worker process died [s].
_POLL_S = 1.0
#: Object store of a Ray started in-process: task results are small (files carry the data).
_LOCAL_RAY_OBJECT_STORE = 256 * 2**20

T = TypeVar("T")
R = TypeVar("R")


def _local_init(initializer: Callable[..., Any] | None, initargs: tuple) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if initializer is not None:
        initializer(*initargs)


def available_cores() -> int:
    """The CPU cores this process may run on (its affinity; every core off Linux)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def check_backend(backend: str, workers: int | None = None, max_retries: int = 3) -> None:
    """Raise ConfigError / ExecutionError now for arguments :func:`run_tasks` would refuse."""
    if backend not in BACKENDS:
        raise ConfigError(
            f"backend must be one of {list(BACKENDS)}, got {backend!r}", param="backend"
        )
    if workers is not None:
        check_int("workers", workers, 1, 2**31 - 1)
    check_int("max_retries", max_retries, 0, 2**31 - 1)
    if backend == "ray":
        import_ray()


def run_tasks(
    fn: Callable[[T], R],
    items: Iterable[T],
    *,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    initializer: Callable[..., Any] | None = None,
    initargs: tuple = (),
    max_retries: int = 3,
    stats: RunStats | None = None,
) -> Generator[R, None, None]:
    """Yield ``fn(item)`` for every item as the tasks complete; see the module docstring."""
    check_backend(backend, workers, max_retries)
    todo = list(items)
    st = stats if stats is not None else RunStats()
    if backend == "local":
        return _run_local(fn, todo, workers or 1, initializer, tuple(initargs), st)
    return _run_ray(fn, todo, workers, address, initializer, tuple(initargs), max_retries, st)


def _run_local(
    fn: Callable[[T], R],
    todo: list[T],
    workers: int,
    initializer: Callable[..., Any] | None,
    initargs: tuple,
    st: RunStats,
) -> Generator[R, None, None]:
    if not todo:
        return
    if workers == 1:
        st._begin("local", 1)
        if initializer is not None:
            initializer(*initargs)
        for item in todo:
            r, wid, t0, t1 = timed(fn, item)
            st._add(wid, t0, t1)
            yield r
        return
    n = min(workers, len(todo))
    st._begin("local", n)
    ctx = mp.get_context("spawn")
    before = {p.pid for p in mp.active_children()}
    pool = ctx.Pool(n, initializer=_local_init, initargs=(initializer, initargs))
    procs = [p for p in mp.active_children() if p.pid not in before]  # the pool's workers
    finished = False
    try:
        results = pool.imap_unordered(functools.partial(timed, fn), todo)
        while True:
            try:
                r, wid, t0, t1 = results.next(timeout=_POLL_S)
            except StopIteration:
                break
            except mp.TimeoutError:
                # A pool whose worker was killed waits forever for that task: say so instead.
                dead = [p for p in procs if p.exitcode is not None]
                if dead:
                    raise ExecutionError(
                        f"a local worker process died (pid {dead[0].pid}, exit code "
                        f"{dead[0].exitcode}: killed or out of memory); its task is lost and the "
                        "pool stopped; results already yielded are kept - re-run to resume (a "
                        "Ray backend re-runs such a task by itself)"
                    ) from None
                continue
            st._add(wid, t0, t1)
            yield r
        finished = True
    finally:
        if finished:
            pool.close()
        else:  # an error, Ctrl-C or the caller stopped early: do not wait for running tasks
            pool.terminate()
        pool.join()


# --- the Ray backend ---------------------------------------------------------------------------
_RAY_RUN: str | None = None


def _ray_task(run_id: str, spec: tuple, item: Any) -> tuple[Any, str, float, float]:
    """The Ray task: initialise this worker process once per run, then call ``fn(item)``."""
    global _RAY_RUN
    fn, initializer, initargs = spec
    if _RAY_RUN != run_id:
        if initializer is not None:
            initializer(*initargs)
        _RAY_RUN = run_id
    return timed(fn, item)


def import_ray() -> Any:
    """The ``ray`` module; ExecutionError saying how to install it when it is missing."""
    try:
        import ray  # an optional extra: only the Ray backend needs it
    except ImportError:
        raise ExecutionError(
            f"the Ray backend needs the ray package, which is not installed; install it "
            f"with: {RAY_INSTALL_HINT}"
        ) from None
    return ray


@contextlib.contextmanager
def _loopback_only(ray: Any) -> Iterator[None]:
    """While starting a private Ray: bind its processes to 127.0.0.1, not the network interface.

    Ray resolves even ``127.0.0.1`` to the machine's network address unless it is in its
    single-host mode (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, read at import and inherited by
    the processes it starts), so set both the variable and the imported constant, then restore.
    """
    var = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
    old_env = os.environ.get(var)
    consts: Any = getattr(getattr(ray, "_private", None), "ray_constants", None)
    old_const = getattr(consts, "ENABLE_RAY_CLUSTER", None)
    os.environ[var] = "0"
    if old_const is not None:
        consts.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        if old_env is None:
            os.environ.pop(var, None)
        else:
            os.environ[var] = old_env
        if old_const is not None:
            consts.ENABLE_RAY_CLUSTER = old_const


def start_local_ray(ray: Any, num_cpus: int | None, **kwargs: Any) -> None:
    """Start a private Ray in this process, on loopback (``kwargs`` go to ``ray.init``)."""
    with _loopback_only(ray):
        ray.init(
            address="local",
            num_cpus=num_cpus,
            include_dashboard=False,
            object_store_memory=kwargs.pop("object_store_memory", _LOCAL_RAY_OBJECT_STORE),
            _node_ip_address="127.0.0.1",
            **kwargs,
        )


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """Fail fast on a ``HOST:PORT`` nobody listens on (Ray itself retries for minutes)."""
    if "://" in address or ":" not in address:  # ray://..., "auto", "local": Ray resolves them
        return
    host, _, port = address.rpartition(":")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except (OSError, ValueError) as e:
        raise ExecutionError(
            f"cannot reach the Ray cluster at {address!r} ({e}); start its head with "
            "`ray start --head --port PORT` and pass HOST:PORT as printed there (or the address "
            "'auto' on a node of the cluster), or give no address to start a private local Ray"
        ) from None


def _is_loopback(address: str) -> bool:
    host = address.rsplit(":", 1)[0].strip("[]") if ":" in address else address
    return host == "localhost" or host == "::1" or host.startswith("127.")


def _connect_ray(ray: Any, address: str | None, workers: int | None) -> bool:
    """Make sure Ray is initialised; True if this call did it (and must shut it down)."""
    if ray.is_initialized():
        return False
    target = address or os.environ.get("RAY_ADDRESS") or None
    if target:
        _check_reachable(target)
    try:
        if target and _is_loopback(target):  # a single-host cluster: join it on loopback too
            with _loopback_only(ray):
                ray.init(address=target)
        elif target:
            ray.init(address=target)
        else:
            start_local_ray(ray, workers)
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as e:
        where = f"the Ray cluster at {target!r}" if target else "a local Ray instance"
        raise ExecutionError(
            f"could not connect to {where}: {e}; start one with `ray start --head` and pass its "
            "address (HOST:PORT, or 'auto' on a node of the cluster), or give no address to "
            "start a private local Ray"
        ) from None
    return True


def _died(ray: Any) -> tuple[type[BaseException], ...]:
    """Ray's exceptions for a task whose worker process or node went away."""
    ex = ray.exceptions
    names = ("WorkerCrashedError", "NodeDiedError", "OutOfMemoryError", "TaskCancelledError")
    return tuple(getattr(ex, n) for n in names if hasattr(ex, n))


def _first_line(e: BaseException) -> str:
    lines = [ln for ln in str(e).splitlines() if ln.strip()]
    return lines[0] if lines else ""


def _result(ray: Any, ref: Any, index: int, item: Any, max_retries: int) -> tuple:
    """``(result, worker id, start, end)`` of a finished task; fn's own exception re-raised as it
    was raised in the worker, a task whose workers kept dying as ExecutionError."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as e:  # fn raised: re-raise it as it was
        cause = getattr(e, "cause", None)
        if isinstance(cause, BaseException):
            raise cause from None
        raise
    except _died(ray) as e:
        raise ExecutionError(
            f"task {index} (item {item!r}) could not be completed: its worker died "
            f"{max_retries + 1} time(s) (killed, out of memory, or its node was "
            f"lost): {type(e).__name__}: {_first_line(e)}; results already yielded "
            "are kept - re-run to resume"
        ) from None
    except ray.exceptions.RayError as e:
        raise ExecutionError(
            f"task {index} (item {item!r}) failed in Ray: {type(e).__name__}: "
            f"{_first_line(e)} (the function and the items must be importable on "
            "every node: top-level objects of a module installed there)"
        ) from None


def _run_ray(
    fn: Callable[[T], R],
    todo: list[T],
    workers: int | None,
    address: str | None,
    initializer: Callable[..., Any] | None,
    initargs: tuple,
    max_retries: int,
    st: RunStats,
) -> Generator[R, None, None]:
    """The Ray backend of :func:`strawpush.core.parallel.run_tasks` (see its docstring)."""
    if not todo:
        return
    ray = import_ray()
    t_request = time.time()
    started = _connect_ray(ray, address, workers)
    pending: dict[Any, tuple[int, T]] = {}
    try:
        cpus = int(ray.cluster_resources().get("CPU", 0))
        if cpus < 1:
            raise ExecutionError(
                "the Ray cluster has no CPUs to run tasks on; add worker nodes with "
                "`ray start --address HEAD:PORT`"
            )
        slots = min(workers or cpus, cpus, len(todo))
        st._begin("ray", slots)
        st._t0 = t_request  # start-up includes connecting to / starting the cluster
        window = 2 * slots
        remote = ray.remote(num_cpus=1, max_retries=max_retries, retry_exceptions=False)(_ray_task)
        spec = ray.put((fn, initializer, initargs))
        run_id = uuid.uuid4().hex
        queue = iter(enumerate(todo))

        def submit() -> None:
            while len(pending) < window:
                nxt = next(queue, None)
                if nxt is None:
                    return
                pending[remote.remote(run_id, spec, nxt[1])] = nxt

        submit()
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                index, item = pending.pop(ref)
                r, wid, t0, t1 = _result(ray, ref, index, item, max_retries)
                st._add(wid, t0, t1)
                yield r
            submit()
    finally:
        for ref in pending:  # an error, Ctrl-C or the caller stopped early
            try:
                ray.cancel(ref, force=True)
            except Exception:  # best effort: the task may have finished meanwhile
                pass
        if started:
            ray.shutdown()
