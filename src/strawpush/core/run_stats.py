"""What both backends of :func:`strawpush.core.parallel.run_tasks` share: the timing of a run
(:class:`RunStats`, filled from :func:`timed` results); their error is
:class:`~strawpush.core.errors.ExecutionError`."""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

__all__ = ["RunStats", "timed", "worker_id"]


@dataclass
class RunStats:
    """Timing of one :func:`run_tasks` call, filled in as results arrive.

    backend / slots: the backend and how many tasks can run at once.
    tasks: results received. wall_s: from the call's first result request to the last result [s].
    startup_s: from that request to the start of the first task [s] (pool or cluster start,
        worker imports, initializer).
    busy_s: time spent inside ``fn``, summed over tasks [s].
    overhead_ms: scheduling overhead per task [ms]: the mean idle gap in a worker process between
        the end of one of its tasks and the start of its next (returning the result, the parent
        taking it and handing out the next item). Start-up and the idle tail at the end, when
        fewer items than workers remain, are not in it.
    """

    backend: str = ""
    slots: int = 0
    tasks: int = 0
    wall_s: float = 0.0
    startup_s: float = 0.0
    busy_s: float = 0.0
    _t0: float = field(default=0.0, repr=False)
    _first_start: float | None = field(default=None, repr=False)
    _last: dict[str, float] = field(default_factory=dict, repr=False)
    _gaps: list[float] = field(default_factory=list, repr=False)

    @property
    def overhead_ms(self) -> float:
        return 1000.0 * sum(self._gaps) / len(self._gaps) if self._gaps else 0.0

    def _begin(self, backend: str, slots: int) -> None:
        self.backend, self.slots = backend, slots
        self._t0 = time.time()

    def _add(self, worker: str, start: float, end: float) -> None:
        self.tasks += 1
        self.busy_s += end - start
        if self._first_start is None or start < self._first_start:
            self._first_start = start
            self.startup_s = max(0.0, start - self._t0)
        prev = self._last.get(worker)
        if prev is not None and start >= prev:
            self._gaps.append(start - prev)
        self._last[worker] = max(end, prev or end)
        self.wall_s = time.time() - self._t0

    def summary(self) -> str:
        rate = self.tasks / self.wall_s if self.wall_s > 0 else 0.0
        return (
            f"{self.tasks} tasks in {self.wall_s:.1f} s ({rate:.2f}/s) on "
            f"{self.slots} {self.backend} slot(s); start-up {self.startup_s:.1f} s, "
            f"scheduling overhead {self.overhead_ms:.1f} ms per task"
        )


def worker_id() -> str:
    """``host:pid`` of this worker process (RunStats tells the workers apart by it)."""
    return f"{socket.gethostname()}:{os.getpid()}"


def timed(fn: Callable[[Any], Any], item: Any) -> tuple[Any, str, float, float]:
    """``(fn(item), worker id, start, end)``: what a worker returns for :meth:`RunStats._add`."""
    t0 = time.time()
    r = fn(item)
    return r, worker_id(), t0, time.time()
