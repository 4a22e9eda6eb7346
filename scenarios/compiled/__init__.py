"""The compiled closed loop: whole scenarios in numba (the ``denoc-compiled`` backend).

    from scenarios import load_scenario, run_scenario
    res = run_scenario(load_scenario("kuka-hybrid"), "denoc-compiled")

The controller (any law with a kernel: the four library laws, a plug-in's), contact, event
location, sampling and the integrators (ports of scipy's RK45, RK23, DOP853 and Radau) all run
inside one numba function, on the DeNOC kernels of the ``denoc`` backend and the kernels of
scenarios/kernels that the shared loop calls too.  It produces the same trajectory table and
stats as the shared loop (scenarios/loops/shared.py); the design, the method mapping and the
measured agreement and speed are in docs/compiled.md.

A law without a kernel (a Python-only plug-in) cannot be compiled: such a run ends with status
"skipped" and a reason naming the law and what to add; it is not silently run otherwise.
"""

from __future__ import annotations

from pathlib import Path

import denoc.kernels  # the kernels keep their own cache: import (decorate) them first
from denoc.kernels.cache import keyed_cache

from ..kernels.jit import KERNELS_DIR  # (scenarios.kernels decorates its own first)

# keyed on the sources of every kernel the loop inlines (DeNOC's, scenarios/kernels, the
# library laws of scenarios/controllers: _lawcall calls them directly) and its own
with keyed_cache(
    "compiled-",
    [
        Path(denoc.kernels.__file__).resolve().parent,
        Path(denoc.kernels.__file__).resolve().parent.parent,  # denoc/geometry.py's rpy_into
        KERNELS_DIR,
        Path(__file__).resolve().parent.parent / "controllers",
        Path(__file__).resolve().parent,
    ],
    Path(__file__).resolve().parent,
):
    # every module with a numba function, decorated here (keyed cache; the digest globs this
    # directory, so a new module counts too).  The integrators and the driver (_common, _rk,
    # _radau, _numjac, _dense, _driver) are generic: they compile into _robot.drive_robot, the
    # one cached entry
    from . import _common, _dense, _driver, _lawcall, _loop, _numjac, _radau, _rk, _robot  # noqa: F401

from . import _layout as layout  # the packed arrays' one table (LAYOUT) and its helpers
from ._common import M_DOP853, M_RADAU, M_RK23, M_RK45, METHOD_NAMES, TOP, options, workspace
from ._driver import (
    R_CHATTER,
    R_RUNAWAY,
    RET_DONE,
    RET_PAUSED,
    RET_STOPPED,
    counters,
    drive,
    events,
    plan,
)
from ._lawcall import law_code
from ._loop import contact_stage, packed_law, task_stage, torque_stage
from ._radau import RADAU
from ._rk import tableau
from ._robot import drive_robot, scratch, views
from ._run import METHOD_MAP, Run, Unsupported, gain_slot, pack_scenario, run_compiled, warm_up
from ._views import view

# Public for the code outside this package (the sweep, the tests): the scenario-level entry
# points, the layout, and the generic integrators and driver that tests/compiled_linear.py
# drives on a system of its own (docs/compiled.md, "Testing a solver on its own").
__all__ = [
    "METHOD_MAP",
    "Run",
    "Unsupported",
    "gain_slot",
    "law_code",
    "layout",
    "pack_scenario",
    "run_compiled",
    "warm_up",
    # the closed loop's stages, the law call and the scratch of a run, for another compiled
    # loop on the same packing (MuJoCo's native driver, scenarios/loops/native/_mjlean.py)
    "contact_stage",
    "packed_law",
    "scratch",
    "task_stage",
    "torque_stage",
    "views",
    # the cached entry (its numba cache is what tests inspect) and the view intrinsic
    "drive_robot",
    "view",
    # generic integrators and driver
    "M_DOP853",
    "M_RADAU",
    "M_RK23",
    "M_RK45",
    "METHOD_NAMES",
    "RADAU",
    "RET_DONE",
    "RET_PAUSED",
    "RET_STOPPED",
    "R_CHATTER",
    "R_RUNAWAY",
    "TOP",
    "counters",
    "drive",
    "events",
    "options",
    "plan",
    "tableau",
    "workspace",
]
