"""denoc: recursive dynamics of serial robots by the decoupled natural orthogonal complement.

    robot = denoc.load_robot("kuka_kr5_arc")
    qdd = robot.forward_dynamics(q, qd, tau)

See docs/dynamics.md for conventions, signs, units and the paper equation of each function.
"""

import importlib

from .errors import RobotFileError

#: public name -> its module: imported on first use (PEP 562), so that a command refusing a bad
#: file never pays for numba and the kernels (~1 CPU-s of start-up; docs/reliability.md)
_LAZY = {
    "DHRow": "model",
    "Joint": "model",
    "Link": "model",
    "RobotModel": "model",
    "from_dh": "model",
    "Robot": "robot",
    "builtin_robots": "robot",
    "load_robot": "robot",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "DHRow",
    "Joint",
    "Link",
    "Robot",
    "RobotFileError",
    "RobotModel",
    "builtin_robots",
    "from_dh",
    "load_robot",
]
__version__ = "0.1.0"
