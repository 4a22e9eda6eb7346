"""scenarios.compiled._views.view: a C-contiguous view by pointer, checked against numpy's own
reshape of the same memory (the independent reference) on 1, 2 and 3 dimensions."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError

from scenarios.compiled import view


@njit(_nrt=False)
def _write_views(R, off, a, b, c):
    v1 = view(R, off, a)
    v2 = view(R, off, (a, b))
    v3 = view(R, off, (a, b, c))
    for i in range(a):
        v1[i] += 1.0
        for j in range(b):
            v2[i, j] += 10.0
            for k in range(c):
                v3[i, j, k] += 100.0
    return v2.shape[0], v2.shape[1], v2.strides[0], v2.strides[1], v3.strides[0]


@pytest.mark.parametrize("shape", [(2, 3, 4), (1, 1, 1), (3, 5, 2)])
def test_views_are_the_memory_numpy_reshapes(shape):
    a, b, c = shape
    R = np.zeros((9, 12))
    off = 13  # not on a row boundary: a view starts at any element
    got = _write_views(R, off, a, b, c)
    assert got == (a, b, 8 * b, 8, 8 * b * c)
    flat = np.zeros(R.size)
    flat[off : off + a] += 1.0
    flat[off : off + a * b].reshape(a, b)[:] += 10.0
    flat[off : off + a * b * c].reshape(a, b, c)[:] += 100.0
    assert np.array_equal(R.reshape(-1), flat)  # exactly these elements, nothing else


@njit(_nrt=False)
def _first(R, off):
    return view(R, off, (2, 2))[0, 0]


def test_a_non_contiguous_array_is_refused_at_compile_time():
    R = np.arange(48.0).reshape(4, 12)
    assert _first(R, 5) == 5.0
    with pytest.raises(TypingError):
        _first(R[:, :6], 0)  # 'A' layout: its flat memory is not its elements
