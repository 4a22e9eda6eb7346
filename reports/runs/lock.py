"""One writer per output directory: ``DIR/.denoc-bench.lock``, holding the holder's pid.

``matrix`` and ``run`` take the lock before planning and keep it to the end; a second one on the
same DIR is refused (exit 2) with the holder's pid and command.  The lock is an advisory
``flock`` on the file, which the kernel drops when its holder dies, however it dies (kill -9
included): a lock file left by a dead process is *stale* and is taken over, with a note.  The
file itself is left in DIR (removing it would let a third process lock a file another already
has open); its content is informational.

``flock`` works between processes of one machine; on a network file system shared by several
machines it may not (docs/reliability.md).
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path

from reports.errors import UserError

LOCK_NAME = ".denoc-bench.lock"


class DirLock:
    """``with DirLock(out, "matrix"):`` holds DIR's lock; UserError when another process holds
    it.  ``stale`` is the previous holder's description when a stale lock was taken over."""

    def __init__(self, out: str | Path, command: str) -> None:
        self.path = Path(out) / LOCK_NAME
        self.command = command
        self.stale: str | None = None
        self._fd: int | None = None

    def acquire(self) -> DirLock:
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            raise UserError(f"--out {self.path.parent}: cannot create the lock file {self.path} "
                            f"({exc.strerror})") from None  # fmt: skip
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _describe(_read(fd))
            os.close(fd)
            raise UserError(
                f"--out {self.path.parent} is in use by another denoc-bench ({holder}); "
                f"wait for it to finish or use another --out (lock file {self.path})"
            ) from None
        previous = _read(fd)
        if previous and previous.get("pid") not in (None, os.getpid()):
            self.stale = _describe(previous)
        info = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "command": self.command,
            "argv": sys.argv[1:],
            "since": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            try:
                os.ftruncate(self._fd, 0)  # an empty lock file: nobody holds it
            except OSError:
                pass
            os.close(self._fd)  # closing drops the flock
            self._fd = None

    def __enter__(self) -> DirLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _read(fd: int) -> dict:
    try:
        data = json.loads(os.pread(fd, 4096, 0).decode("utf-8", "replace") or "{}")
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _describe(info: dict) -> str:
    if not info:
        return "pid unknown"
    cmd = info.get("command", "?")
    return f"pid {info.get('pid', '?')} on {info.get('host', '?')}, `denoc-bench {cmd}`"
