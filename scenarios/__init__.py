"""Force-control scenarios: a moving plane against the end-effector (Udai & Saha 2018, sec. 5-6).

from scenarios import load_scenario, run_scenario
res = run_scenario(load_scenario("rp-stiffness"), "denoc")
"""

from denoc.lazy import lazy_getattr

from .errors import ScenarioError

#: public name -> its module, imported on first use (denoc/lazy.py): importing the package (for
#: ScenarioError, say) does not import the laws and numba
__getattr__ = lazy_getattr(
    __name__,
    {
        "RunResult": "scenarios.result",
        "Scenario": "scenarios.format.schema",
        "list_controllers": "scenarios.controllers",
        "list_scenarios": "scenarios.format.library",
        "load_controller": "scenarios.controllers",
        "load_scenario": "scenarios.format.schema",
        "run_scenario": "scenarios.loops",
        "scenario_path": "scenarios.format.library",
    },
)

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
