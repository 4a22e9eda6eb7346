"""How the compiled loop calls a law kernel: a library law's directly, any other law through
its two addresses.

    flags = call_law(code, c_addr, jit_addr, t, contact, q, qd, z, X, Ja, K, rows, sigma_min,
                     W, iw, tau, zdot)

``code`` is the law's index in :func:`scenarios.controllers.library_kernels` (the law modules of
scenarios/controllers/ itself, by module name), or -1.  A library law is called as a
compile-time constant, so LLVM inlines it into the right-hand side; any other law (a plug-in's
kernel, a law in a directory appended to the package's path) is called through a first-class
function value rebuilt from its addresses (:func:`law_at`), so one build of the loop serves
every law.  The indirect call costs ~35 ns and cannot be inlined; on the RP the library laws'
direct calls make a right-hand side ~15% cheaper (docs/compiled.md, "Speed").

The dispatch is *generated* at compile time from the library's list (an ``if code == i`` chain,
below): adding a law module adds a branch, with no edit here.  The loop's numba cache is keyed
on scenarios/controllers/*.py (scenarios/compiled/__init__.py), so a cached loop always has the
branches of the laws on disk.
"""

from __future__ import annotations

from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic, overload, register_jitable

from ..kernels.law import LAW_SIG

_FT = types.FunctionType(LAW_SIG)

#: the law kernel's arguments after the three that select it (scenarios/kernels/law.py)
_ARGS = "t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot"


@intrinsic
def law_at(typingctx, c_addr, jit_addr):
    """The law kernel as a first-class function (LAW_SIG) from its two addresses (int64): the
    C wrapper and the numba-ABI entry (numba.experimental.function_type's
    ``_get_wrapper_address`` / ``_get_jit_address``), which numba calls directly."""

    def codegen(context, builder, sig, args):
        fn = cgutils.create_struct_proxy(_FT)(context, builder)
        vp = context.get_value_type(types.voidptr)
        fn.c_addr = builder.inttoptr(args[0], vp)
        fn.py_addr = cgutils.get_null_value(vp)
        fn.jit_addr = builder.inttoptr(args[1], vp)
        return fn._getvalue()

    return _FT(types.int64, types.int64), codegen


@njit(_nrt=False)
def _by_address(c_addr, jit_addr, t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot):  # fmt: skip  # noqa: E501
    """The indirect call, kept out of the caller's body (its frame stays small)."""
    return law_at(c_addr, jit_addr)(t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot)  # fmt: skip  # noqa: E501


def call_law(code, c_addr, jit_addr, t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot):  # fmt: skip  # noqa: E501
    """The law kernel's flags and outputs (module docstring); numba only."""
    raise NotImplementedError("call_law runs inside numba only")


def law_code(kernel) -> int:
    """``kernel``'s index among the library laws' kernels, or -1 (called by address)."""
    from ..controllers import library_kernels

    for i, (_, k) in enumerate(library_kernels()):
        if k is kernel:
            return i
    return -1


@overload(call_law, jit_options={"_nrt": False}, inline="always")  # into the loop: no call
def _call_law(code, c_addr, jit_addr, t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot):  # fmt: skip  # noqa: E501
    from ..controllers import library_kernels

    kernels = [k for _, k in library_kernels()]
    lines = [f"def impl(code, c_addr, jit_addr, {_ARGS}):"]
    for i in range(len(kernels)):
        lines += [f"    if code == {i}:", f"        return K{i}({_ARGS})"]
    lines.append(f"    return _by_address(c_addr, jit_addr, {_ARGS})")
    # the kernels' Python functions, compiled into the loop: a cached kernel's build is object
    # code, which LLVM can call but not inline
    scope = {f"K{i}": register_jitable(_nrt=False)(k.py_func) for i, k in enumerate(kernels)}
    scope["_by_address"] = _by_address
    exec("\n".join(lines), scope)  # noqa: S102  (source built above from the library's list)
    return scope["impl"]
