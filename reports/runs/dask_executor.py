"""Runs of a matrix or a sweep on an existing Dask distributed cluster (``--dask-scheduler``):
the scheduler address checked before any connection, and :class:`DaskExecutor`.
"""

from __future__ import annotations

import os
import re
import socket
import time
from collections.abc import Iterable, Iterator

from reports.runs.executors import Executor
from reports.runs.task import Outcome, RunTask, Worker, failure_outcome
from reports.runs.worker import execute_task

#: the fewest tasks kept submitted to the cluster at once (DaskExecutor._window)
MIN_WINDOW = 64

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


#: (environment variable, default) of the seconds the connection to the scheduler and its
#: handshake may take (docs/reliability.md)
TIMEOUT = ("DENOC_DASK_TIMEOUT_S", 10)
#: the largest handshake a Dask scheduler sends (it sends ~100 bytes: compression, python,
#: pickle-protocol); a length announced above it is not a scheduler's
MAX_HANDSHAKE_BYTES = 64 << 10


def _read_exactly(sock: socket.socket, n: int) -> bytes:
    buf = b""
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError(f"the connection closed after {len(buf)} of {n} bytes")
        buf += chunk
    return buf


def _probe_tcp(host: str, port: int, timeout_s: float) -> None:
    """A plain TCP connection to the scheduler, and its handshake read and checked, before
    distributed's client is let near it: a refused or unroutable address fails here at once; a
    server that accepts and never answers fails after ``timeout_s``; one whose reply is not a
    Dask scheduler's handshake (random bytes, HTTP) is refused before anything is allocated
    from what it announced (distributed's comm reads a length and allocates it: 3 EiB)."""
    import struct

    try:
        sock = socket.create_connection((host, port), timeout=timeout_s)
    except OSError as exc:
        raise ConnectionError(f"nothing answers at {host}:{port} ({exc.strerror or exc})") from None
    with sock:
        sock.settimeout(timeout_s)
        try:
            (nbytes,) = struct.unpack("<Q", _read_exactly(sock, 8))
            if not 16 <= nbytes <= MAX_HANDSHAKE_BYTES:
                raise ValueError(f"its first message announces {nbytes} bytes")
            payload = _read_exactly(sock, nbytes)
            (nframes,) = struct.unpack("<Q", payload[:8])
            if not 1 <= nframes <= 16 or b"pickle-protocol" not in payload:
                raise ValueError("its first message is not a Dask handshake")
        except TimeoutError:
            raise ConnectionError(
                f"{host}:{port} accepted the connection but sent no Dask handshake within "
                f"{timeout_s:g} s (raise the wait with the environment variable {TIMEOUT[0]})"
            ) from None
        except (ValueError, struct.error) as exc:
            raise ConnectionError(
                f"{host}:{port} is not a Dask scheduler: {exc} (a scheduler sends a ~100-byte "
                "handshake)"
            ) from None
        except OSError as exc:
            raise ConnectionError(
                f"{host}:{port} closed the connection before a Dask handshake "
                f"({exc.strerror or exc})"
            ) from None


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
        connect_timeout_s: float | None = None,
        poll_s: float = 0.5,
    ) -> None:
        if connect_timeout_s is None:
            from denoc.limits import limit

            connect_timeout_s = float(limit(TIMEOUT))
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

    def _window(self) -> int:
        """Tasks kept submitted at once: four per worker thread (none idle between two polls),
        at least :data:`MIN_WINDOW`; the rest of the iterable is drawn as tasks finish."""
        try:
            threads = sum(self.client.nthreads().values())
        except Exception:  # the scheduler being busy is no reason to stop
            threads = 0
        return max(MIN_WINDOW, 4 * threads)

    def run(self, tasks: Iterable[RunTask]) -> Iterator[tuple[RunTask, Outcome]]:
        rest = iter(tasks)
        window = self._window()
        futs: dict = {}  # the futures submitted and not yet reported

        def top_up() -> None:
            while len(futs) < window:
                t = next(rest, None)
                if t is None:
                    return
                key = f"denoc-run-{t.slug}-{t.backend}-{os.urandom(4).hex()}"
                futs[self.client.submit(self.worker, t, key=key, pure=False)] = t

        started: dict[str, float] = {}
        top_up()
        try:
            while futs:
                done = [f for f in futs if f.done()]
                if not done:
                    time.sleep(self.poll_s)
                for fut in done:
                    task = futs.pop(fut)
                    started.pop(str(fut.key), None)
                    try:
                        outcome = fut.result()
                    except Exception as exc:  # KilledWorker, a lost connection, ...
                        outcome = failure_outcome(task, f"dask: {type(exc).__name__}: {exc}")
                    top_up()  # before the caller's work on the result, as LocalExecutor does
                    yield task, outcome
                if not futs:
                    break
                now = time.monotonic()
                try:
                    processing = self.client.processing()
                except Exception:  # the scheduler being busy is no reason to stop
                    processing = {}
                for keys in processing.values():
                    for k in keys:
                        started.setdefault(str(k), now)
                for fut in list(futs):
                    task = futs[fut]
                    s = started.get(str(fut.key))
                    if s is not None and now - s > task.hard_limit_s:
                        del futs[fut]
                        fut.cancel()
                        top_up()
                        yield (
                            task,
                            failure_outcome(
                                task,
                                f"timeout: no result after {task.hard_limit_s:.0f} s wall on the "
                                "Dask worker; task cancelled",
                            ),
                        )
        finally:
            for fut in futs:
                fut.cancel()

    def close(self) -> None:
        self.client.close()
