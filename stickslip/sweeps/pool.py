"""The ``process`` engine: one point per task on a pool of worker processes.

Any scenario key and any method: each worker rebuilds the scenario from plain data
(:class:`~.point.ScenarioSpec`) and runs :func:`~.point.run_point`. With one worker
(``workers = 1``) the points run in the calling process, one after another.

Workers ignore SIGINT, so that Ctrl-C reaches only the sweep: it stops the pool at
once (the points in flight are lost, every completed one is already saved). A worker
that dies (a crash inside a library) fails the points it leaves unfinished; they are
recorded as failed with that message and run again by ``--retry-failed``.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from .engine import Emit, Engine
from .point import PointTask, failed_record, run_point


class ProcessEngine(Engine):
    name = "process"

    def __init__(self, workers: int = 1) -> None:
        super().__init__()
        self.workers = max(1, int(workers))
        self.note = (f"{self.workers} worker processes" if self.workers > 1
                     else "1 worker: in this process")

    def run(self, tasks: Sequence[PointTask], emit: Emit) -> None:
        if self.workers == 1 or len(tasks) <= 1:
            for task in tasks:
                emit(run_point(task, self.name))
            return

        def handle(args: tuple, record: Any, exc: BaseException | None) -> None:
            emit(record if exc is None else failed_record(args[0], exc, self.name, 0.0))

        run_pool(run_point, [(task, self.name) for task in tasks], self.workers, handle)


def run_pool(fn: Callable, calls: Sequence[tuple], workers: int,
             handle: Callable[[tuple, Any, BaseException | None], None]) -> None:
    """``fn(*args)`` for every ``args`` in ``calls`` on ``workers`` processes; as each one
    finishes, ``handle(args, result, None)`` or ``handle(args, None, exception)`` in the
    calling thread. Any exception out of ``handle`` (or Ctrl-C) stops the pool at once."""
    pool = ProcessPoolExecutor(max_workers=max(1, min(workers, len(calls))),
                               initializer=_ignore_sigint)
    try:
        futures: dict[Future, tuple] = {pool.submit(fn, *args): args for args in calls}
        order = {future: i for i, future in enumerate(futures)}
        pending = set(futures)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in sorted(done, key=order.__getitem__):
                try:
                    result, error = future.result(), None
                except Exception as exc:  # the worker died, or the result could not be sent
                    result, error = None, exc
                handle(futures[future], result, error)
    except BaseException:
        stop(pool)
        raise
    pool.shutdown()


def stop(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the workers now (Python 3.11 has no API for
    the latter: the executor's own process table)."""
    processes = getattr(pool, "_processes", None) or {}
    for process in list(processes.values()):
        process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
