"""Where numba caches the compiled loop: a directory keyed on the sources it is built from.

numba keys a cached function on its own source file only, but the compiled loop inlines the
DeNOC kernels (denoc/kernels/*.py): after a kernel edit, a stale cache would run the old kernels
on the new array layout.  So the loop's modules are decorated while ``numba.config.CACHE_DIR``
points at ``<base>/compiled-<digest>``, the digest of the kernel sources and of this package;
an edit of either selects a fresh directory (and the stale ones are removed).  ``<base>`` is
``NUMBA_CACHE_DIR`` when set, else this package's ``__pycache__``, else the system temporary
directory when that is not writable.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

_HERE = Path(__file__).resolve().parent
PREFIX = "compiled-"


def source_digest() -> str:
    """16 hex digits of SHA-256 over the kernel sources and this package's sources."""
    import denoc.kernels

    kdir = Path(denoc.kernels.__file__).resolve().parent
    h = hashlib.sha256()
    for d in (kdir, _HERE):
        for p in sorted(d.glob("*.py")):
            h.update(p.name.encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _writable(d: Path) -> bool:
    try:
        d.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=d):
            pass
        return True
    except OSError:
        return False


def cache_dir() -> Path:
    """The directory the compiled loop's numba cache goes to (created)."""
    from numba.core import config

    digest = source_digest()
    bases = [Path(config.CACHE_DIR)] if config.CACHE_DIR else []
    bases += [_HERE / "__pycache__", Path(tempfile.gettempdir()) / "denoc-bench-numba"]
    for base in bases:
        d = base / f"{PREFIX}{digest}"
        if _writable(d):
            for old in base.glob(f"{PREFIX}*"):
                if old != d and old.is_dir():
                    shutil.rmtree(old, ignore_errors=True)
            return d
    raise OSError("no writable directory for the numba cache of scenarios.compiled")


@contextlib.contextmanager
def keyed_cache() -> Iterator[Path]:
    """Decorate numba functions inside this context to cache them in :func:`cache_dir`."""
    from numba.core import config

    d = cache_dir()
    old = config.CACHE_DIR
    config.CACHE_DIR = os.fspath(d)
    try:
        yield d
    finally:
        config.CACHE_DIR = old
