"""Lazy attributes of a package (PEP 562): a name is imported from its module on first use.

``denoc`` and ``scenarios`` export their API this way, so that importing the package (for its
error class, say) does not import numba and the kernels: a command refusing a bad file never
pays for them (~1 CPU-s of start-up; docs/reliability.md, G27).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_getattr(package: str, names: dict[str, str]) -> Callable[[str], object]:
    """A module ``__getattr__`` for ``package`` that imports ``names[name]`` (a module path,
    absolute or relative to ``package``) on first use and returns its attribute ``name``."""

    def __getattr__(name: str) -> object:
        if name in names:
            return getattr(importlib.import_module(names[name], package), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
