"""denoc: recursive dynamics of serial robots by the decoupled natural orthogonal complement.

    robot = denoc.load_robot("kuka_kr5_arc")
    qdd = robot.forward_dynamics(q, qd, tau)

See docs/dynamics.md for conventions, signs, units and the paper equation of each function.
"""

from .errors import RobotFileError
from .model import DHRow, Joint, JointLimits, Link, RobotModel, from_dh
from .robot import Robot, builtin_robots, load_robot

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
