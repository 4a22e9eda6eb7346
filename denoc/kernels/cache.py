"""Where numba caches a package's kernels: a directory keyed on the sources they are built from.

numba keys a cached function on its own source file only, yet a cached function holds the code
of everything it calls or inlines and every constant it imports: after an edit of
``denoc/kernels/layout.py`` (or of any kernel a cached one inlines), numba would load a stale
build that reads the array with the old layout.  So a package decorates its numba functions
while ``numba.config.CACHE_DIR`` points at ``<base>/<prefix><digest>``, the digest of every
source the package's code depends on; an edit of any of them selects a fresh directory, and the
stale ones are removed.  ``<base>`` is ``NUMBA_CACHE_DIR`` when set, else the package's
``__pycache__``, else the system temporary directory when that is not writable.

Used by ``denoc.kernels`` (its own sources) and ``scenarios.compiled`` (its sources and the
kernels it inlines).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path


def source_digest(dirs: Sequence[Path]) -> str:
    """16 hex digits of SHA-256 over the ``*.py`` files of ``dirs`` (names and contents)."""
    h = hashlib.sha256()
    for d in dirs:
        for p in sorted(Path(d).glob("*.py")):
            h.update(p.name.encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _writable(d: Path) -> bool:
    try:
        d.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=d):
            pass  # creating and removing a file is the test
        return True
    except OSError:
        return False


def cache_dir(prefix: str, dirs: Sequence[Path], home: Path) -> Path:
    """The directory for the cache of the package at ``home`` built from ``dirs`` (created)."""
    from numba.core import config

    digest = source_digest(dirs)
    bases = [Path(config.CACHE_DIR)] if config.CACHE_DIR else []
    bases += [Path(home) / "__pycache__", Path(tempfile.gettempdir()) / "denoc-bench-numba"]
    for base in bases:
        d = base / f"{prefix}{digest}"
        if _writable(d):
            for old in base.glob(f"{prefix}*"):
                if old != d and old.is_dir():
                    shutil.rmtree(old, ignore_errors=True)
            return d
    raise OSError(f"no writable directory for the numba cache of {home}")


@contextlib.contextmanager
def keyed_cache(prefix: str, dirs: Sequence[Path], home: Path) -> Iterator[Path]:
    """Decorate numba functions inside this context to cache them in :func:`cache_dir`."""
    from numba.core import config

    d = cache_dir(prefix, dirs, home)
    old = config.CACHE_DIR
    config.CACHE_DIR = os.fspath(d)
    try:
        yield d
    finally:
        config.CACHE_DIR = old
