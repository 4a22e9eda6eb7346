"""The one place the compiled loop uses a private name of numba: a compiled function's two
addresses, from ``numba.experimental.function_type``.

Why it cannot be avoided: the loop calls a plug-in's law kernel through a first-class function
value it rebuilds from two machine addresses (``_lawcall.law_at``), so that one cached build of
the loop serves every law and no Python object crosses into numba per call (passing the
dispatcher itself as an argument costs ~0.1 ms per call for numba's conversion, and a dispatcher
bound as a value switches off the loop's disk cache: docs/compiled.md).  numba computes exactly
these two addresses when it passes a jitted function as a first-class value, in
``_get_wrapper_address`` (the C wrapper) and ``_get_jit_address`` (the numba-ABI entry), and
has no public function that returns them: ``cfunc``'s ``.address`` is the C wrapper of a
separately compiled ``cfunc`` only, not the numba-ABI entry of an ``@njit`` kernel.

Checked on numba 0.68.1 (the version installed); ``tests/test_compiled.py`` runs a library law
through these addresses and requires the run bit for bit the one of its direct call, so a numba
that changes either function fails there, not silently.  Nothing else in the package imports
from numba.experimental.function_type.
"""

from __future__ import annotations


def kernel_addresses(kernel, sig) -> tuple[int, int]:
    """(C-wrapper address, numba-ABI address) of the numba function ``kernel`` compiled for
    the signature ``sig`` (compiled here if it is not yet)."""
    from numba.core.dispatcher import Dispatcher
    from numba.experimental.function_type import _get_jit_address, _get_wrapper_address

    if not isinstance(kernel, Dispatcher):
        raise TypeError(f"a law kernel must be a numba function (@law_kernel), got {kernel!r}")
    kernel.get_compile_result(sig)  # compiles a lazy @njit for the signature
    return int(_get_wrapper_address(kernel, sig)), int(_get_jit_address(kernel, sig))
