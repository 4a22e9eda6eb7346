"""Numba kernels of the DeNOC recursions.

Every kernel takes contiguous float64 arrays laid out by :mod:`denoc.kernels.layout`, allocates
nothing, and is compiled once and cached on disk.  Input checking lives in the thin
wrappers of :mod:`denoc.robot`, not here.

Numba's disk cache is keyed on each kernel's own source file, yet a cached kernel contains the
code of every kernel it calls or inlines and the layout constants it imports: so the kernels are
decorated here, with the cache in a directory keyed on a digest of every file of this package
(:mod:`denoc.kernels.cache`), and an edit of any of them (a constant of
:mod:`denoc.kernels.layout` included) compiles afresh instead of loading a stale build.  The
compiler options shared by all kernels are :data:`kinematics.JIT`.
"""

from pathlib import Path

from .cache import keyed_cache

_HERE = Path(__file__).resolve().parent

with keyed_cache("kernels-", [_HERE], _HERE):
    from . import crba, entry, gravity, jacobian, kinematics, layout, rnea, spatial, udu  # noqa: F401
