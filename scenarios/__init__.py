"""Force-control scenarios: a moving plane against the end-effector (Udai & Saha 2018, sec. 5-6).

from scenarios import load_scenario, run_scenario
res = run_scenario(load_scenario("rp-stiffness"), "denoc")
"""

from scenarios.format.library import list_scenarios, scenario_path
from scenarios.format.schema import Scenario, load_scenario

from .controllers import list_controllers, load_controller
from .errors import ScenarioError
from .loops import run_scenario
from .result import RunResult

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
