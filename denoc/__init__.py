"""denoc: recursive dynamics of serial robots by the decoupled natural orthogonal complement.

    robot = denoc.load_robot("kuka_kr5_arc")
    qdd = robot.forward_dynamics(q, qd, tau)

See docs/dynamics.md for conventions, signs, units and the paper equation of each function.
"""

from .errors import RobotFileError
from .lazy import lazy_getattr

#: public name -> its module, imported on first use (denoc/lazy.py): a command refusing a bad
#: file never pays for numba and the kernels
__getattr__ = lazy_getattr(
    __name__,
    {
        "DHRow": ".model",
        "Joint": ".model",
        "JointLimits": ".model",
        "Link": ".model",
        "RobotModel": ".model",
        "from_dh": ".model",
        "Robot": ".robot",
        "builtin_robots": ".robot",
        "load_robot": ".robot",
    },
)

__all__ = [
    "DHRow",
    "Joint",
    "JointLimits",
    "Link",
    "Robot",
    "RobotFileError",
    "RobotModel",
    "builtin_robots",
    "from_dh",
    "load_robot",
]
__version__ = "0.1.0"
