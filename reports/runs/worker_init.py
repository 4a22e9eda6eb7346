"""What every local worker process does first: die with the matrix that started it.

A pool worker outlives a parent killed by SIGKILL (no ``finally`` runs in the parent), and with it
the multiprocessing resource tracker, which waits for the workers' end of its pipe.  Two guards:

* Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, the kernel's own signal when the parent dies.  It
  is bound to the *thread* that started the worker; the pool starts its workers from the
  thread that submits (the matrix's main thread), which lives as long as the parent.
* Everywhere: a daemon thread polling ``os.getppid()`` each second; when the parent is gone the
  worker is re-parented (to init or a sub-reaper) and kills itself.  A numba kernel holding the
  GIL delays it, which is why the kernel's signal comes first.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1
#: seconds between two looks at the parent pid
WATCH_S = 1.0


def _pdeathsig() -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch(parent: int) -> None:
    while True:
        time.sleep(WATCH_S)
        if os.getppid() != parent:
            os.kill(os.getpid(), signal.SIGKILL)


def die_with_parent(parent: int) -> None:
    """Pool initializer: ``parent`` is the pid of the process that made the pool."""
    # SIGINT (Ctrl-C in the terminal reaches the whole process group) is the parent's to handle:
    # it kills the workers itself; SIGTERM keeps its default (die)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _pdeathsig()
    if os.getppid() != parent:  # the parent died before this line: PDEATHSIG came too late
        os.kill(os.getpid(), signal.SIGKILL)
    threading.Thread(target=_watch, args=(parent,), daemon=True, name="die-with-parent").start()
