"""The one-off numba compile of the denoc-compiled loop, announced on the terminal."""

from __future__ import annotations

from rich.console import Console


def compile_loop(con: Console) -> None:
    """Compile (or load from numba's cache) the denoc-compiled loop once, before any run.

    On a cold cache that takes about a minute: the matrix's workers would otherwise all spend
    it at the same time (against each run's hard limit), and a user should be told rather than
    wait in silence.  The runs' cpu_s and wall_s never include it.  A failure is left for the
    runs to report.
    """
    from scenarios.compiled import warm_up

    try:
        with con.status("compiling the denoc-compiled loop (numba; cached after the first time)"):
            jit_s = warm_up()
    except Exception:  # each denoc-compiled run then records the compile error itself
        return
    if jit_s >= 5.0:
        con.print(
            f"compiled the denoc-compiled loop in {jit_s:.0f} s (cached for later runs; kept "
            "out of every timing)",
            markup=False,
        )
