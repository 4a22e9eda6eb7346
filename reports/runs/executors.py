"""Where the runs of a matrix execute: the :class:`Executor` interface, this process
(:class:`InProcessExecutor`) and a pool of local worker processes (:class:`LocalExecutor`, the
default); a Dask cluster is :mod:`reports.runs.dask_executor`.

An executor takes an iterable of :class:`~reports.runs.task.RunTask` (drawn from as workers
free up, so it may be a generator) and yields ``(task, outcome)``
pairs in completion order (outcomes: :mod:`reports.runs.task`).  Only picklable, top-level
things cross the process boundary: the task going out, the outcome (the record, a dataclass of
JSON-able values, and the trajectory as CSV text) coming back.  The parent writes the files, so
a remote Dask cluster needs no shared disk.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import time
from collections import deque
from collections.abc import Iterable, Iterator
from concurrent.futures.process import BrokenProcessPool

from reports.runs.task import (
    Outcome,
    RunTask,
    Worker,
    crash_reason,
    failure_outcome,
    system_exit_reason,
)
from reports.runs.worker import execute_task


class Executor:
    """Interface: ``run(tasks)`` yields ``(task, outcome)`` as runs finish."""

    description = "executor"

    def run(self, tasks: Iterable[RunTask]) -> Iterator[tuple[RunTask, Outcome]]:
        raise NotImplementedError

    def close(self) -> None:  # noqa: B027 - optional hook
        pass


class InProcessExecutor(Executor):
    """Runs each task in this process, one after the other (``denoc-bench run``): no isolation
    from a crashing engine and no hard limit beyond the run's own wall limit."""

    description = "this process"

    def __init__(self, worker: Worker = execute_task) -> None:
        self.worker = worker

    def run(self, tasks: Iterable[RunTask]) -> Iterator[tuple[RunTask, Outcome]]:
        for task in tasks:
            yield task, self.worker(task)


class LocalExecutor(Executor):
    """Runs in a :class:`concurrent.futures.ProcessPoolExecutor` of ``jobs`` processes.

    At most ``jobs`` tasks are in flight, so a task starts when it is submitted and its hard wall
    limit can be timed from then.  A worker that dies (a segfault in an engine) breaks the pool:
    every task in flight then fails with BrokenProcessPool.  When only one task was in flight it
    is the culprit and is recorded as crashed; otherwise the suspects are run again one at a time
    in a fresh pool, so that only the culprit is recorded and the innocent ones finish.  A task
    past its hard limit is recorded as timed out, the pool's processes are killed (the only way to
    stop a run stuck inside C code) and the other tasks in flight are resubmitted.
    """

    def __init__(
        self,
        jobs: int = 1,
        *,
        worker: Worker = execute_task,
        mp_context: str = "spawn",
        poll_s: float = 0.2,
    ) -> None:
        if jobs < 1:
            raise ValueError(f"jobs must be >= 1, got {jobs}")
        self.jobs = jobs
        self.worker = worker
        # spawn, not fork: the parent may hold threads (numba, rich) that fork would copy mid-lock
        self.ctx = multiprocessing.get_context(mp_context)
        self.poll_s = poll_s
        self.description = f"{jobs} local process{'es' if jobs > 1 else ''}"
        self._pool: cf.ProcessPoolExecutor | None = None

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        from reports.runs.worker_init import (
            die_with_parent,  # workers die with this process (kill -9)
        )

        return cf.ProcessPoolExecutor(
            max_workers=self.jobs,
            mp_context=self.ctx,
            initializer=die_with_parent,
            initargs=(os.getpid(),),
        )

    def _submit(self, task: RunTask) -> cf.Future:
        """Submit to the pool, replacing a pool that broke while idle (a worker killed from
        outside between two runs): no task of it was running, so none is to blame."""
        try:
            return self._pool.submit(self.worker, task)
        except BrokenProcessPool:
            self._kill_pool()
            self._pool = self._new_pool()
            return self._pool.submit(self.worker, task)

    def _kill_pool(self) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        # ProcessPoolExecutor has no public way to stop a running worker before Python 3.14
        # (terminate_workers); its process table is the documented-by-source fallback.
        procs = list(getattr(pool, "_processes", {}).values())
        for p in procs:
            if p.is_alive():
                p.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            p.join(timeout=5)

    def run(self, tasks: Iterable[RunTask]) -> Iterator[tuple[RunTask, Outcome]]:
        pending = Pending(tasks)
        solo: deque[RunTask] = deque()  # suspects of a crash: run alone to find the culprit
        inflight: dict[cf.Future, tuple[RunTask, float, bool]] = {}
        try:
            while pending or solo or inflight:
                if self._pool is None:
                    self._pool = self._new_pool()
                if solo:
                    if not inflight:
                        t = solo.popleft()
                        inflight[self._submit(t)] = (t, time.monotonic(), True)
                else:
                    while pending and len(inflight) < self.jobs:
                        t = pending.popleft()
                        inflight[self._submit(t)] = (t, time.monotonic(), False)
                    # a lone task is its own culprit only if nothing else shares the pool
                    if len(inflight) == 1:
                        (f1,) = inflight
                        t1, s1, _ = inflight[f1]
                        inflight[f1] = (t1, s1, True)
                done, _ = cf.wait(inflight, timeout=self.poll_s, return_when=cf.FIRST_COMPLETED)
                broken = False
                ready: list[tuple[RunTask, Outcome]] = []
                for fut in done:
                    task, _, alone = inflight.pop(fut)
                    try:
                        outcome = fut.result()
                    except BrokenProcessPool as exc:
                        broken = True
                        if not alone:
                            solo.append(task)
                            continue
                        codes = _exit_codes(self._pool)
                        law = str(getattr(task, "controller", ""))
                        outcome = failure_outcome(
                            task, crash_reason(codes, f"BrokenProcessPool: {exc}", law)
                        )
                    except SystemExit as exc:  # sys.exit in the run, outside a law's call
                        outcome = failure_outcome(task, system_exit_reason(exc, task))
                    except Exception as exc:  # e.g. an outcome that cannot be unpickled
                        outcome = failure_outcome(task, f"{type(exc).__name__}: {exc}")
                    ready.append((task, outcome))
                if broken:
                    # every other task in flight shares the broken pool's fate
                    for task, _, _ in inflight.values():
                        solo.append(task)
                    inflight.clear()
                    self._kill_pool()
                    yield from ready
                    continue
                # the freed workers get their next tasks before the results go to the caller:
                # its work on a result (the record, the verdict of the run's line) must not
                # leave a worker idle
                while not solo and pending and len(inflight) < self.jobs:
                    t = pending.popleft()
                    inflight[self._submit(t)] = (t, time.monotonic(), False)
                yield from ready
                now = time.monotonic()
                late = [f for f, (t, s, _) in inflight.items() if now - s > t.hard_limit_s]
                if late:
                    for fut in late:
                        task, _, _ = inflight.pop(fut)
                        yield (
                            task,
                            failure_outcome(
                                task,
                                f"timeout: no result after {task.hard_limit_s:.0f} s wall; "
                                "worker process killed",
                            ),
                        )
                    for _, (task, _, _) in inflight.items():
                        pending.appendleft(task)  # innocent: run again in the fresh pool
                    inflight.clear()
                    self._kill_pool()
        finally:
            if inflight:
                self._kill_pool()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class Pending:
    """The tasks not yet submitted: those put back (a crash's innocents, a late task's
    neighbours) first, then the caller's iterable, drawn only as a worker frees up, so a
    sweep's chunks are made as they are needed, never all at once."""

    def __init__(self, tasks: Iterable[RunTask]) -> None:
        self._back: deque[RunTask] = deque()
        self._rest = iter(tasks)
        self._next: list[RunTask] = []  # one task drawn ahead by a truth test

    def __bool__(self) -> bool:
        if self._back or self._next:
            return True
        for t in self._rest:
            self._next.append(t)
            return True
        return False

    def popleft(self) -> RunTask:
        if self._back:
            return self._back.popleft()
        if self._next:
            return self._next.pop()
        return next(self._rest)

    def appendleft(self, task: RunTask) -> None:
        self._back.appendleft(task)


def _exit_codes(pool, wait_s: float = 5.0) -> list[int | None]:
    """Exit codes of a broken pool's processes.  The pool's manager thread terminates and reaps
    them while the future's error is already visible here; reading before it has reaped the dead
    one can find no code yet, so wait (briefly) until every process has one."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    deadline = time.monotonic() + wait_s
    while True:
        codes = [p.exitcode for p in procs]
        if all(c is not None for c in codes) or time.monotonic() > deadline:
            return codes
        time.sleep(0.05)
