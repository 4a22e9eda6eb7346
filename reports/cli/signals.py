"""SIGTERM handled like Ctrl-C: the command unwinds (workers killed, files closed), exit 143.

Python's default for SIGTERM is to die on the spot, which leaves a matrix's pool workers running
and skips every ``finally``.  :func:`terminate_like_interrupt` makes it raise
:class:`Terminated` (a KeyboardInterrupt, so every handler of Ctrl-C applies) in the main thread.
"""

from __future__ import annotations

import signal


class Terminated(KeyboardInterrupt):
    """Raised in the main thread by SIGTERM."""


def _raise(signum, frame) -> None:
    # once: a second SIGTERM during the unwinding kills at once (the default)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    raise Terminated()


def terminate_like_interrupt() -> None:
    signal.signal(signal.SIGTERM, _raise)
