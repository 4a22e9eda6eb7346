"""The in-house DeNOC library as a plant."""

from __future__ import annotations

import denoc
from denoc.model import RobotModel
from denoc.robot import Robot

from .base import Plant


class DenocPlant(Plant):
    name = "denoc"
    engine = "denoc"
    engine_version = denoc.__version__

    def __init__(self, model: RobotModel) -> None:
        super().__init__(model)
        self.robot = Robot(model)

    def native_calls(self, q, qd, tau) -> dict:
        """denoc.Robot's own methods (its public API; see Plant.native_calls)."""
        r = self.robot
        q, qd, tau = self._state_copies(q, qd, tau)
        return {
            "forward_dynamics": lambda: r.forward_dynamics(q, qd, tau),
            "mass_matrix": lambda: r.mass_matrix(q),
            "bias_forces": lambda: r.bias_forces(q, qd),
            "jacobian": lambda: r.jacobian(q),
        }

    def forward_dynamics(self, q, qd, tau):
        return self.robot.forward_dynamics(q, qd, tau)

    def mass_matrix(self, q):
        return self.robot.mass_matrix(q)

    def bias_forces(self, q, qd):
        return self.robot.bias_forces(q, qd)

    def gravity_torques(self, q):
        return self.robot.gravity_torques(q)

    def ee_pose(self, q):
        return self.robot.ee_pose(q)

    def jacobian(self, q):
        return self.robot.jacobian(q)
