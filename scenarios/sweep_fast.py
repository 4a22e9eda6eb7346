"""The sweep's fast path on the compiled loop: pack the scenario once, vary the packed gains.

A sweep over controller gains runs thousands of variants of one scenario that differ only in
a few gain entries.  Loading and checking the scenario file (~2 ms) and packing it (~0.3 ms)
for each would cost a fair share of a ~8 ms compiled run, so :class:`PackedGains` packs the
base scenario once with :func:`scenarios.compiled.pack_scenario` and looks up, by name, where
each swept gain entry lies in the packed float array F (:func:`scenarios.compiled.gain_slot`,
which reads the compiled loop's layout table).  It then requires each slot to hold exactly
the scenario's value of that entry; where one does not (a packing that would derive other
numbers from a gain), :attr:`PackedGains.exact` is False and :meth:`PackedGains.problem`
packs each variant in full (no file check, still no parse).

Each variant is then run by :func:`scenarios.compiled.run_compiled` on copies of the packed
arrays with those entries set (the loop writes counters and scratch into I and S; its
``packed`` argument is the one hook this needs), so its RunResult and stats are built exactly
as every compiled run's.
"""

from __future__ import annotations

import copy


class PackedGains:
    """The base scenario ``sc`` packed once, and the F slot of each swept gain entry.

    ``entries``: the (gain name, i, j) entries the sweep sets (a scalar gain key sets every
    diagonal entry (i, i); ``KEY[i]`` one)."""

    def __init__(self, sc, entries: list[tuple[str, int, int]]) -> None:
        from .compiled import gain_slot, pack_scenario

        self.sc = sc
        self.base, self.y0, self.states, self.method, self.warnings = pack_scenario(sc)
        self.slots: dict[tuple[str, int, int], int] = {}
        I0, F0 = self.base[0], self.base[1]
        for name, i, j in entries:
            self.slots[(name, i, j)] = gain_slot(sc, I0, name, i, j)
        # the slots hold the scenario's gains as they are (a one-to-one copy): else pack fully
        self.exact = all(
            F0[k] == float(sc.gains[name][i, j]) for (name, i, j), k in self.slots.items()
        )

    @staticmethod
    def _with(sc, values: dict[tuple[str, int, int], float]):
        """A shallow copy of ``sc`` with the gain entries set (the gains dict copied)."""
        new = copy.copy(sc)
        new.gains = {k: v.copy() for k, v in sc.gains.items()}
        for (name, i, j), v in values.items():
            new.gains[name][i, j] = v
        return new

    def problem(self, values: dict[tuple[str, int, int], float]) -> tuple:
        """The packed problem ``(I, F, S, ENDS, TOUT)`` of the variant, arrays the run may
        write into copied."""
        if not self.exact:
            from .compiled import pack_scenario

            prob = pack_scenario(self._with(self.sc, values))[0]
            return prob
        I, F, S, ends, tout = self.base
        F = F.copy()
        for key, v in values.items():
            F[self.slots[key]] = v
        return (I.copy(), F, S.copy(), ends, tout)

    def run(self, values: dict[tuple[str, int, int], float], wall_limit_s: float | None = None):
        """Run the variant: :func:`scenarios.compiled.run_compiled` on its packed problem (a
        RunResult; never raises for divergence or an error in the loop)."""
        from .compiled import run_compiled

        packed = (self.problem(values), self.y0, self.states, self.method, list(self.warnings))
        return run_compiled(self._with(self.sc, values), wall_limit_s=wall_limit_s, packed=packed)
