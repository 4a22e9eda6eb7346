"""What a scenario will do, found by running it: init-scenario's predictions.

The contact time and the settling printed by ``denoc-bench init-scenario`` come from the run
itself, on the ``denoc`` backend through the shared loop: the same robot model, plane, law,
gains and integrator the user's ``denoc-bench run`` then uses (docs/scenarios.md,
"init-scenario"), not from a reduced model that the run could contradict.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from .loops import run_scenario
from .metrics import trajectory_metrics

#: the backend the prediction runs on: the in-house model, the loop every engine shares
BACKEND = "denoc"


@dataclass
class Preview:
    """A scenario's run, summed up (s, N; NaN where it did not happen)."""

    backend: str
    status: str
    reason: str
    contact_t: float
    onsets: int
    settling_time: float
    final_force: float
    peak_force: float
    stable: bool
    cpu_s: float
    warnings: list[str] = field(default_factory=list)

    @property
    def settled_at(self) -> float:
        """The time (s) from which the force stays in the 2 % band (NaN: never)."""
        return self.contact_t + self.settling_time


def preview(sc) -> Preview:
    """Run ``sc`` (a loaded :class:`scenarios.Scenario`) on :data:`BACKEND` and sum it up."""
    t0 = time.process_time()
    res = run_scenario(sc, BACKEND)
    cpu = time.process_time() - t0
    st = res.stats
    nan = math.nan
    m = (
        trajectory_metrics(res.trajectory, sc, st.get("contact_t", nan), res.status)
        if len(res.trajectory)
        else {"settling_time": nan, "stable": False}
    )
    return Preview(
        backend=BACKEND,
        status=res.status,
        reason=res.reason,
        contact_t=float(st.get("contact_t", nan)),
        onsets=sum(1 for _, what in res.events if what == "contact onset"),
        settling_time=float(m["settling_time"]),
        final_force=float(st.get("final_force", nan)),
        peak_force=float(st.get("peak_force", nan)),
        stable=bool(m["stable"]),
        cpu_s=cpu,
        warnings=list(res.warnings),
    )
