"""Force-control scenarios: a moving plane against the end-effector (Udai & Saha 2018, sec. 5-6).

from scenarios import load_scenario, run_scenario
res = run_scenario(load_scenario("rp-stiffness"), "denoc")
"""

import importlib

from .errors import ScenarioError

#: public name -> its module, imported on first use (PEP 562): importing the package (for
#: ScenarioError, say) does not import the laws and numba (~1 CPU-s; docs/reliability.md)
_LAZY = {
    "RunResult": "scenarios.result",
    "Scenario": "scenarios.format.schema",
    "list_controllers": "scenarios.controllers",
    "list_scenarios": "scenarios.format.library",
    "load_controller": "scenarios.controllers",
    "load_scenario": "scenarios.format.schema",
    "run_scenario": "scenarios.loops",
    "scenario_path": "scenarios.format.library",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "RunResult",
    "Scenario",
    "ScenarioError",
    "list_controllers",
    "list_scenarios",
    "load_controller",
    "load_scenario",
    "run_scenario",
    "scenario_path",
]
