"""The law-kernel contract (defined in :mod:`scenarios.kernels.law`, whose docstring gives every
argument's shape and units) and the decorator of a law kernel.

    from scenarios.controllers.kernel import LAW_SIG, law_kernel, X_POSE, ...

    @law_kernel
    def my_kernel(t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot):
        ...
        return 0
"""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
from numba import njit

from ..kernels.jit import JIT, KERNELS_DIR
from ..kernels.law import (
    FLAG_DAMPED,
    IW_LEN,
    LAW_SIG,
    NX,
    W_ROWS,
    X_POSE,
    X_POSE_D,
    X_RATE,
    X_RATE_D,
    X_WRENCH_D,
    X_WS,
    X_WS_RATE,
)

__all__ = [
    "FLAG_DAMPED",
    "IW_LEN",
    "LAW_SIG",
    "NX",
    "W_ROWS",
    "X_POSE",
    "X_POSE_D",
    "X_RATE",
    "X_RATE_D",
    "X_WRENCH_D",
    "X_WS",
    "X_WS_RATE",
    "gain_index",
    "law_kernel",
    "pack_gains",
]


def law_kernel(fn):
    """Compile ``fn`` as a law kernel: ``njit(LAW_SIG, cache=True, _nrt=False)``.

    The disk cache is keyed on the sources of scenarios/kernels too (denoc/kernels/cache.py),
    which a kernel inlines: an edit there never loads a stale build.
    """
    from denoc.kernels.cache import keyed_cache

    home = Path(inspect.getfile(fn)).resolve().parent
    with keyed_cache("laws-", [KERNELS_DIR], home):
        return njit(LAW_SIG, **JIT)(fn)


def gain_index(gains: dict, name: str) -> int:
    """The index of gain ``name`` in ``K`` (declaration order of ``gains``)."""
    return list(gains).index(name)


def pack_gains(gains: dict, K: dict[str, np.ndarray], m: int, n: int) -> np.ndarray:
    """K (ng, d, d), d = max(m, n, 1): the gain matrices of ``gains`` (declaration order),
    each in the top-left corner."""
    d = max(m, n, 1)
    out = np.zeros((len(gains), d, d))
    for k, name in enumerate(gains):
        g = np.asarray(K[name], dtype=float)
        out[k, : g.shape[0], : g.shape[1]] = g
    return out
