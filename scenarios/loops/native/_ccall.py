"""Calls from numba into a C library through function addresses passed at run time.

The lean MuJoCo driver (:mod:`._mjlean`) calls MuJoCo's C API (``mj_step``, ``mj_forward``,
``mj_jacSite``, ...) from inside its compiled loop.  numba can call a ``ctypes`` function it
finds as a global, but it then bakes the address into the machine code and cannot cache the
function on disk (a fresh compile per process: seconds per run).  These intrinsics take the
address as an ``int64`` argument instead, so the loop is compiled once and cached like the
compiled loop (scenarios/compiled/); the caller looks the addresses up with :func:`address`.

Every intrinsic is one C signature, named by its argument kinds: ``p`` a pointer (an int64
address), ``i`` a C int (int32).  MuJoCo's functions here return void.
"""

from __future__ import annotations

import ctypes

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

_I8P = ir.IntType(8).as_pointer()
_I32 = ir.IntType(32)


def _caller(kinds: str):
    """An intrinsic ``f(fn, *args)``: call the void C function at address ``fn`` (int64) with
    ``args`` of the kinds given (``p``: int64 address passed as a pointer, ``i``: int64 passed as
    a C int)."""
    llty = [_I8P if k == "p" else _I32 for k in kinds]

    def typer(typingctx, fn, *args):
        def codegen(context, builder, sig, llargs):
            fnty = ir.FunctionType(ir.VoidType(), llty)
            f = builder.inttoptr(llargs[0], fnty.as_pointer())
            conv = []
            for k, v in zip(kinds, llargs[1:], strict=True):
                conv.append(builder.inttoptr(v, _I8P) if k == "p" else builder.trunc(v, _I32))
            builder.call(f, conv)
            return context.get_dummy_value()

        return types.void(types.int64, *([types.int64] * len(kinds))), codegen

    return typer


@intrinsic
def call_pp(typingctx, fn, a, b):
    """fn(void* a, void* b): mj_step, mj_forward, mj_kinematics, mj_comPos, mj_comVel."""
    return _caller("pp")(typingctx, fn, a, b)


@intrinsic
def call_ppppi(typingctx, fn, a, b, c, d, e):
    """fn(void*, void*, void*, void*, int): mj_jacSite(m, d, jacp, jacr, site)."""
    return _caller("ppppi")(typingctx, fn, a, b, c, d, e)


@intrinsic
def call_ppip(typingctx, fn, a, b, c, d):
    """fn(void*, void*, int, void*): mj_rne(m, d, flg_acc, result)."""
    return _caller("ppip")(typingctx, fn, a, b, c, d)


@intrinsic
def call_ip(typingctx, fn, a, b):
    """fn(int, void*): clock_gettime(clock, timespec*)."""
    return _caller("ip")(typingctx, fn, a, b)


def address(lib: ctypes.CDLL, name: str) -> int:
    """The address (int) of the C function ``name`` of ``lib``."""
    return int(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value)
