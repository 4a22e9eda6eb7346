"""The compiled closed loop: whole scenarios in numba (the ``denoc-compiled`` backend).

    from scenarios import load_scenario, run_scenario
    res = run_scenario(load_scenario("kuka-hybrid"), "denoc-compiled")

Controller (the four library laws), contact, event location, sampling and the integrators
(ports of scipy's RK45, RK23, DOP853 and Radau) all run inside one numba function, on the DeNOC
kernels of the ``denoc`` backend.  It produces the same trajectory table and stats as the
shared loop (scenarios/loops/shared.py); the design, the method mapping and the measured agreement
and speed are in docs/compiled.md.

A plug-in controller (a dotted path in ``[controller] law``) cannot be compiled: such a run
ends with status "error" and a reason naming the controller, it is not silently run otherwise.
"""

from __future__ import annotations

from pathlib import Path

import denoc.kernels  # the kernels keep their own cache: import (decorate) them first
from denoc.kernels._cache import keyed_cache

# keyed on the kernels' sources too: the loop inlines them
with keyed_cache(
    "compiled-",
    [Path(denoc.kernels.__file__).resolve().parent, Path(__file__).resolve().parent],
    Path(__file__).resolve().parent,
):
    from . import _driver, _linalg, _loop, _solvers  # noqa: F401  (decorated here: keyed cache)

from ._run import METHOD_MAP, Run, Unsupported, pack_linear, pack_scenario, run_compiled, warm_up

__all__ = [
    "METHOD_MAP",
    "Run",
    "Unsupported",
    "pack_linear",
    "pack_scenario",
    "run_compiled",
    "warm_up",
]
