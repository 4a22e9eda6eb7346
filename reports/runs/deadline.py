"""The wall-clock limit of a run, enforced from outside the loop: a SIGALRM timer.

A loop checks its own wall limit between steps; a plug-in law that blocks inside one call
(``time.sleep(3600)``, a wait on a socket) never returns to that check.  :func:`wall_alarm`
arms an interval timer for the run's limit plus :data:`GRACE_S`; when it fires, the handler
raises :class:`WallLimitExceeded` in the run's thread, which interrupts a sleep or a blocking
call (PEP 475 retries a system call only when the handler returns) and ends the run as an error
naming the law (the law's call wraps it, scenarios/controllers/base.py).  Code inside a C
extension that holds the GIL is not interrupted: the executor's hard limit kills its worker.

Signals are delivered to the main thread only: in another thread (a Dask worker's) the timer
is not armed, and the hard limit remains.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
from collections.abc import Iterator

#: seconds past the run's own wall limit before the alarm fires (the loop's own check, between
#: steps, ends an ordinary run first)
GRACE_S = 1.0


class WallLimitExceeded(Exception):
    """A run still busy past its wall limit plus GRACE_S (raised by the alarm)."""


@contextlib.contextmanager
def wall_alarm(limit_s: float | None, what: str = "the run") -> Iterator[None]:
    """Within the block, raise WallLimitExceeded ``limit_s + GRACE_S`` seconds from now (no-op
    for no limit, an infinite one, or outside the main thread); the previous handler and timer
    are restored after it."""
    if (
        limit_s is None
        or not math.isfinite(limit_s)
        or limit_s <= 0
        or threading.current_thread() is not threading.main_thread()
        or not hasattr(signal, "setitimer")
    ):
        yield
        return
    seconds = float(limit_s) + GRACE_S

    def _fire(signum, frame):
        raise WallLimitExceeded(
            f"wall-clock limit {limit_s:g} s exceeded: {what} was still busy after "
            f"{seconds:g} s (blocked inside one call?)"
        )

    previous = signal.signal(signal.SIGALRM, _fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
