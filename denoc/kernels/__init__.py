"""Numba kernels of the DeNOC recursions.

Every kernel takes contiguous float64 arrays laid out by :mod:`denoc.kernels.layout`, allocates
nothing in its loops, and is compiled once and cached on disk.  Input checking lives in the thin
wrappers of :mod:`denoc.robot`, not here.

Numba's disk cache is keyed on each kernel's own source file: after changing a constant in
:mod:`denoc.kernels.layout`, delete ``denoc/kernels/__pycache__`` (installed users never do).
"""
