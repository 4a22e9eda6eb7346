"""Numba kernels of the DeNOC recursions.

Every kernel takes contiguous float64 arrays laid out by :mod:`denoc.kernels.layout`, allocates
nothing, and is compiled once and cached on disk.  Input checking lives in the thin
wrappers of :mod:`denoc.robot`, not here.

Numba's disk cache is keyed on each kernel's own source file, yet a cached kernel contains the
code of every kernel it calls or inlines: after changing any file here (a constant of
:mod:`denoc.kernels.layout` included), delete ``denoc/kernels/__pycache__`` (installed users
never do).  The compiler options shared by all kernels are :data:`kinematics.JIT`.
"""
