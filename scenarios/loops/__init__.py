"""The loops a scenario can be integrated by, and ``run_scenario`` on a backend label.

A backend label is an engine name for the shared loop (``pinocchio``) and ``ENGINE-LOOP``
otherwise (``denoc-compiled``).
"""

from __future__ import annotations

from ..result import RunResult


def run_scenario(scenario, backend: str, *, wall_limit_s: float | None = None) -> RunResult:
    """Simulate ``scenario`` on ``backend`` (a label); never raises for engine errors or
    divergence.  ``denoc-compiled`` runs the whole loop in numba (scenarios.compiled,
    docs/compiled.md): the same trajectory columns and stats, ``plant_s`` NaN."""
    if backend == "denoc-compiled":
        from ..compiled import run_compiled

        return run_compiled(scenario, wall_limit_s=wall_limit_s)
    from .shared import run_shared

    return run_shared(scenario, backend, backend, wall_limit_s=wall_limit_s)
