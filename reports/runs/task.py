"""A run of the matrix as it crosses a process boundary: the task going out, the outcome coming
back, and the words of an outcome that is a failure of the bench rather than of the run.

A :class:`RunTask` is a frozen dataclass of strings and numbers (picklable, top-level); an
*outcome* is the dict that :func:`reports.runs.worker.execute_task` returns: ``record`` (a
:class:`reports.runs.record.RunRecord`) and ``csv`` (the trajectory as text, or None).  Whatever
goes wrong outside the run itself (a worker process that crashed, a run past its hard wall
limit, a lost Dask worker) is turned into an error outcome by :func:`failure_outcome`, so a
single bad run never stops the matrix; :func:`crash_reason` words a crash and
:func:`is_bench_failure` reads those words back (a resume runs such a run again).
"""

from __future__ import annotations

import os
import socket
from collections.abc import Callable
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


def utc_now() -> str:
    """The current UTC time, ISO 8601 to the second (a record's started and finished)."""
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
        started=utc_now(),
    )


#: the reason of a run whose worker process died begins so
CRASH_REASON = "worker process crashed"
#: ... and holds this when the worker was killed from outside (SIGKILL, the OOM killer, an
#: exit code other than 0, an unknown cause): a failure of the bench, not the run's result; a
#: resume reruns it.  A worker dead of SIGSEGV, SIGBUS, SIGILL, SIGFPE or SIGABRT crashed *in
#: the run* (an engine's fault), and one that exited 0 mid-run (a pool worker never does by
#: itself: os._exit(0) in a plug-in law) ended the run itself: those are the run's result,
#: kept like an engine error.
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


def crash_reason(exitcodes: list[int | None], detail: str, law: str = "") -> str:
    """The reason of a run whose worker died, from the exit codes of the pool's dead processes
    (a negative code is a signal; -SIGTERM is the pool's own clean-up of the survivors);
    ``law``, the run's control law, is named when the run ended its own process."""
    import signal as _signal

    names, exits = [], []
    for code in exitcodes:
        if code is None or code == -_signal.SIGTERM:
            continue
        if code == 0:  # a pool worker never exits 0 mid-task: os._exit(0) in the run's code
            exits.append(code)
            continue
        try:
            names.append(_signal.Signals(-code).name if code < 0 else f"exit code {code}")
        except ValueError:
            names.append(f"signal {-code}")
    engine = [n for n in names if n in _ENGINE_SIGNALS]
    if engine:
        return f"{CRASH_REASON} ({engine[0]} in the run: the engine may have segfaulted; {detail})"
    if exits and not names:
        return (
            f"{CRASH_REASON} (it ended itself by exit code {exits[0]} in the run: the law"
            f"{f' {law!r}' if law else ''} or the engine ended the process, e.g. os._exit(0); "
            f"{detail})"
        )
    how = names[0] if names else "an unknown cause"
    return (
        f"{CRASH_REASON} ({KILLED_MARK} by {how}: a failure of the bench, not of the run; "
        f"a resume runs it again; {detail})"
    )


def failure_outcome(task: RunTask, reason: str) -> Outcome:
    """An error outcome for a run that produced no result (crash, timeout, lost worker)."""
    rec = base_record(task)
    rec.status, rec.reason, rec.finished = "error", reason, utc_now()
    return {"record": rec, "csv": None}


def system_exit_reason(exc: BaseException, task) -> str:
    """The reason of a run that raised SystemExit (``sys.exit`` in a plug-in's code outside the
    law's call, which names itself): its code and the run's law."""
    law = str(getattr(task, "controller", "") or "")
    code = getattr(exc, "code", None)
    return (
        f"SystemExit: the run called sys.exit({code!r})"
        + (f" (law {law!r})" if law else "")
        + "; a run may not end the process"
    )
