"""Where the runs of a matrix execute: local worker processes (default) or a Dask cluster.

An executor takes a list of :class:`RunTask` and yields ``(task, outcome)`` pairs in completion
order.  An *outcome* is the dict returned by :func:`execute_task`: ``record`` (a
:class:`reports.runs.record.RunRecord`) and ``csv`` (the trajectory as text, or None);
whatever goes wrong outside the run itself (a worker process that crashed, a run past its hard
wall limit, a lost Dask worker) is turned into an error outcome by :func:`failure_outcome`, so a
single bad run never stops the matrix.

Only picklable, top-level things cross the process boundary: the task (a frozen dataclass of
strings and numbers) going out, the outcome (the record, a dataclass of JSON-able values, and
the trajectory as CSV text) coming back.  The parent writes the files, so a remote Dask cluster
needs no shared disk.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import re
import socket
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from datetime import UTC, datetime

from reports.runs.record import RunRecord

#: seconds a worker may take beyond the run's own wall limit before it is killed: it covers the
#: start of a fresh worker process (imports, numba's cached kernels) and the CSV transfer.
HARD_LIMIT_GRACE_S = 60.0


@dataclass(frozen=True)
class RunTask:
    """One (scenario, backend label) run; ``engine`` and ``loop`` are the label's.

    ``source`` is what :func:`scenarios.load_scenario` accepts (a library name or a file path);
    ``wall_limit_s`` (s) is passed to :func:`scenarios.run_scenario` (None: the scenario's own);
    ``hard_limit_s`` (s) is when the executor gives up on the worker and kills it.
    """

    scenario: str
    source: str
    backend: str
    slug: str
    wall_limit_s: float | None
    hard_limit_s: float
    robot: str = ""
    controller: str = ""
    fingerprint: str = ""
    engine: str = ""
    loop: str = ""
    #: ``--set`` overrides, (KEY, VALUE text) pairs (scenarios.format.overrides), applied in order
    overrides: tuple[tuple[str, str], ...] = ()


Outcome = dict
Worker = Callable[[RunTask], Outcome]


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def base_record(task: RunTask) -> RunRecord:
    """The record fields known before the run: what ran, where and when."""
    return RunRecord(
        scenario=task.scenario,
        backend=task.backend,
        engine=task.engine,
        loop=task.loop,
        source=task.source,
        slug=task.slug,
        robot=task.robot,
        controller=task.controller,
        fingerprint=task.fingerprint,
        host=socket.gethostname(),
        pid=os.getpid(),
        started=_now(),
    )


#: the reason of a run whose worker process died begins so
CRASH_REASON = "worker process crashed"
#: ... and holds this when the worker was killed from outside (SIGKILL, the OOM killer, an exit
#: code, an unknown cause): a failure of the bench, not the run's result; a resume reruns it.
#: A worker dead of SIGSEGV, SIGBUS, SIGILL, SIGFPE or SIGABRT crashed *in the run* (an engine's
#: fault): that is the run's result, kept like an engine error.
KILLED_MARK = "killed from outside"
_ENGINE_SIGNALS = {"SIGSEGV", "SIGBUS", "SIGILL", "SIGFPE", "SIGABRT"}


def is_bench_failure(status: str, reason: str) -> bool:
    """Whether a record's status and reason say the bench, not the run, failed: a worker killed
    from outside, a lost Dask worker."""
    reason = str(reason)
    if status != "error":
        return False
    return (reason.startswith(CRASH_REASON) and KILLED_MARK in reason) or reason.startswith(
        "dask: "
    )


def crash_reason(exitcodes: list[int | None], detail: str) -> str:
    """The reason of a run whose worker died, from the exit codes of the pool's dead processes
    (a negative code is a signal; -SIGTERM is the pool's own clean-up of the survivors)."""
    import signal as _signal

    names = []
    for code in exitcodes:
        if code is None or code == -_signal.SIGTERM or code == 0:
            continue
        try:
            names.append(_signal.Signals(-code).name if code < 0 else f"exit code {code}")
        except ValueError:
            names.append(f"signal {-code}")
    engine = [n for n in names if n in _ENGINE_SIGNALS]
    if engine:
        return f"{CRASH_REASON} ({engine[0]} in the run: the engine may have segfaulted; {detail})"
    how = names[0] if names else "an unknown cause"
    return (
        f"{CRASH_REASON} ({KILLED_MARK} by {how}: a failure of the bench, not of the run; "
        f"a resume runs it again; {detail})"
    )


def failure_outcome(task: RunTask, reason: str) -> Outcome:
    """An error outcome for a run that produced no result (crash, timeout, lost worker)."""
    rec = base_record(task)
    rec.status, rec.reason, rec.finished = "error", reason, _now()
    return {"record": rec, "csv": None}


def execute_task(task: RunTask) -> Outcome:
    """Run one scenario on one backend; never raises for a failing engine or scenario.

    Returns ``{"record": RunRecord, "csv": str | None}``: the record holds status, reason, stats
    (s, counts, N, as :func:`scenarios.run_scenario` gives them), warnings and the scenario's
    paper numbers; ``csv`` is the trajectory as CSV text (floats written round-trip exact).
    """
    rec = base_record(task)
    t0 = time.perf_counter()
    try:
        from scenarios import run_scenario
        from scenarios.format.overrides import from_pairs, load_with_overrides, overrides_dict

        ovs = from_pairs(task.overrides)
        rec.overrides = overrides_dict(ovs)
        sc = load_with_overrides(task.source, ovs)
        rec.robot = str(getattr(sc, "robot", task.robot))
        rec.controller = str(getattr(sc, "controller", task.controller))
        rec.paper = dict(getattr(sc, "paper", {}) or {})
        rec.duration = getattr(sc, "duration", None)
        _warm_up(task, sc)
        res = run_scenario(sc, task.backend, wall_limit_s=task.wall_limit_s)
    except Exception as exc:  # any failure of the engine or the scenario is this run's result
        rec.status, rec.reason = "error", f"{type(exc).__name__}: {exc}"
        rec.traceback = traceback.format_exc(limit=20)
        rec.finished = _now()
        rec.stats = {"wall_s": time.perf_counter() - t0}
        return {"record": rec, "csv": None}
    rec.engine_version = str(res.engine_version or "")
    rec.status = str(res.status)
    rec.reason = str(res.reason or "")
    rec.stats = {k: _jsonable(v) for k, v in dict(res.stats).items()}
    rec.warnings = [str(w) for w in (res.warnings or [])]
    rec.events = [[float(te), str(what)] for te, what in (getattr(res, "events", None) or [])]
    # the loop's own traceback of a run that ended in error (an engine raising inside it)
    rec.traceback = str(getattr(res, "traceback", "") or "") if rec.status == "error" else ""
    rec.finished = _now()
    traj = res.trajectory
    csv = None
    if traj is not None and len(traj):
        csv = traj.to_csv(index=False)
    return {"record": rec, "csv": csv}


_WARMED: set[tuple[str, str]] = set()


def _warm_up(task: RunTask, sc) -> None:
    """Run a few output samples of the same scenario on the same backend once per process, so
    that the timed run's cpu_s excludes one-time costs (numba loading or compiling its kernels,
    an engine's first model build).  Its result is discarded; a failure here is left for the
    real run to report."""
    key = (task.source, task.backend)
    if key in _WARMED:
        return
    _WARMED.add(key)
    try:
        from scenarios import run_scenario
        from scenarios.format.overrides import from_pairs, load_with_overrides

        dt = float(getattr(sc, "dt_out", 1e-3) or 1e-3)
        short = min(float(sc.duration), 2.0 * dt)
        pairs = (*task.overrides, ("duration", repr(short)))
        run_scenario(
            load_with_overrides(task.source, from_pairs(pairs)), task.backend, wall_limit_s=30
        )
    except Exception:  # the real run reports whatever is wrong
        pass


def _jsonable(v):
    try:
        import numpy as np

        if isinstance(v, np.generic):
            return v.item()
    except ImportError:  # pragma: no cover - numpy is a core dependency
        pass
    return v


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
        pending: deque[RunTask] = deque(tasks)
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
                        outcome = failure_outcome(
                            task, crash_reason(codes, f"BrokenProcessPool: {exc}")
                        )
                    except Exception as exc:  # e.g. an outcome that cannot be unpickled
                        outcome = failure_outcome(task, f"{type(exc).__name__}: {exc}")
                    yield task, outcome
                if broken:
                    # every other task in flight shares the broken pool's fate
                    for task, _, _ in inflight.values():
                        solo.append(task)
                    inflight.clear()
                    self._kill_pool()
                    continue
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


#: schemes of a Dask scheduler address (distributed.comm's registry)
DASK_SCHEMES = ("tcp", "tls", "ws", "wss", "inproc", "ucx")
_HOST_PORT = re.compile(r"^(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+)(?::(?P<port>\d{1,5}))?/?$")


def validate_dask_address(address: str) -> tuple[str, str, int | None]:
    """(scheme, host, port) of a scheduler address such as ``tcp://host:8786`` or
    ``host:8786`` (``inproc://...`` and ``ucx://...`` are passed through with port None);
    ConnectionError with one line when it is not one (checked before any connection:
    distributed itself retries a malformed address until its timeout)."""
    hint = "expected SCHEME://HOST:PORT, e.g. tcp://127.0.0.1:8786"
    text = address.strip()
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if not re.fullmatch(r"[a-z]+", scheme) or not rest or re.search(r"\s", rest):
        raise ConnectionError(f"{address!r} is not a scheduler address ({hint})")
    if scheme not in DASK_SCHEMES:
        raise ConnectionError(
            f"{address!r}: unknown scheme {scheme!r} (known: {', '.join(DASK_SCHEMES)}; {hint})"
        )
    if scheme in ("inproc", "ucx"):
        return scheme, rest, None
    m = _HOST_PORT.match(rest)
    if m is None:
        raise ConnectionError(f"{address!r} is not a scheduler address ({hint})")
    port = int(m["port"]) if m["port"] else None
    if port is not None and not 0 < port < 65536:
        raise ConnectionError(f"{address!r}: port {port} out of range ({hint})")
    if scheme in ("tcp", "tls") and port is None:
        raise ConnectionError(f"{address!r}: no port ({hint})")
    return scheme, m["host"].strip("[]"), port


def _probe_tcp(host: str, port: int, timeout_s: float) -> None:
    """A plain TCP connection to the scheduler: a refused or unroutable address fails here at
    once and cleanly, instead of inside distributed's retry loop."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        raise ConnectionError(f"nothing answers at {host}:{port} ({exc.strerror or exc})") from None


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


class DaskExecutor(Executor):
    """Sends the runs to an existing Dask distributed cluster through a ``dask.distributed.Client``.

    The workers need this package installed (they import :func:`execute_task`); they send back
    the CSV text, so no shared file system is needed.  A worker that dies is retried by Dask up to
    its ``allowed-failures`` and then reported as ``KilledWorker``, which is recorded as the run's
    error.  The hard wall limit is timed from when the scheduler reports the task processing; a
    late task is cancelled and recorded as timed out (a thread cannot be killed: the run's own
    wall limit stops it on the worker).
    """

    def __init__(
        self,
        address: str,
        *,
        worker: Worker = execute_task,
        connect_timeout_s: float = 10.0,
        poll_s: float = 0.5,
    ) -> None:
        scheme, host, port = validate_dask_address(address)
        if scheme in ("tcp", "tls") and port is not None:
            try:
                _probe_tcp(host, port, connect_timeout_s)
            except ConnectionError as exc:
                raise ConnectionError(
                    f"cannot reach the Dask scheduler at '{address}': {exc}"
                ) from None
        from distributed import Client

        self.address = address
        self.worker = worker
        self.poll_s = poll_s
        try:
            self.client = Client(address, timeout=f"{connect_timeout_s}s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConnectionError(
                f"cannot reach the Dask scheduler at '{address}': {exc}"
            ) from None
        self.description = f"Dask cluster at {address}"

    def run(self, tasks: Iterable[RunTask]) -> Iterator[tuple[RunTask, Outcome]]:
        tasks = list(tasks)
        futs = {}
        for t in tasks:
            key = f"denoc-run-{t.slug}-{t.backend}-{os.urandom(4).hex()}"
            futs[self.client.submit(self.worker, t, key=key, pure=False)] = t
        started: dict[str, float] = {}
        remaining = set(futs)
        try:
            while remaining:
                done = [f for f in remaining if f.done()]
                if not done:
                    time.sleep(self.poll_s)
                for fut in done:
                    remaining.discard(fut)
                    task = futs[fut]
                    try:
                        outcome = fut.result()
                    except Exception as exc:  # KilledWorker, a lost connection, ...
                        outcome = failure_outcome(task, f"dask: {type(exc).__name__}: {exc}")
                    yield task, outcome
                if not remaining:
                    break
                now = time.monotonic()
                try:
                    processing = self.client.processing()
                except Exception:  # the scheduler being busy is no reason to stop
                    processing = {}
                for keys in processing.values():
                    for k in keys:
                        started.setdefault(str(k), now)
                for fut in list(remaining):
                    task = futs[fut]
                    s = started.get(str(fut.key))
                    if s is not None and now - s > task.hard_limit_s:
                        remaining.discard(fut)
                        fut.cancel()
                        yield (
                            task,
                            failure_outcome(
                                task,
                                f"timeout: no result after {task.hard_limit_s:.0f} s wall on the "
                                "Dask worker; task cancelled",
                            ),
                        )
        finally:
            for fut in remaining:
                fut.cancel()

    def close(self) -> None:
        self.client.close()
