"""The one-off warm-up of the loops a command is about to run (a numba compile), announced."""

from __future__ import annotations

from collections.abc import Iterable

from rich.console import Console


def warm_up_loops(con: Console, labels: Iterable[str]) -> None:
    """Run the warm-up of every loop among the backend ``labels`` once, before any run
    (:attr:`scenarios.loops.LoopSpec.warm_up`: the compiled loop's numba compile or cache load).

    On a cold cache that takes about a minute: the matrix's workers would otherwise all spend
    it at the same time (against each run's hard limit), and a user should be told rather than
    wait in silence.  The runs' cpu_s and wall_s never include it.  A failure is left for the
    runs to report.
    """
    from scenarios.loops import parse_label, warm_up

    def announce(message: str, fn):
        with con.status(message):
            return fn()

    labels = list(dict.fromkeys(labels))
    for loop, seconds in warm_up(labels, announce).items():
        if seconds >= 5.0:
            which = [lab for lab in labels if (b := parse_label(lab)) and b.loop == loop]
            con.print(
                f"compiled the {', '.join(which)} loop in {seconds:.0f} s (cached for later "
                "runs; kept out of every timing)",
                markup=False,
            )
