"""The loop ``native``: each engine steps itself (docs/native.md).

Backends ``ENGINE-native`` for every engine with a stepper (backends.stepper.Stepper, found
through the registry: MuJoCo, PyBullet, Drake and plug-ins): the engine's own time stepping and
contact, the law kernel of the other loops sampled at ``[control] rate_hz`` (each engine step
when the scenario's controller is continuous) with its torque held between samples, q, qd, the
end-effector pose and Jacobian, the gravity torque and (engine contact) the sensed force read
from the engine.  :func:`run_native` is the entry: the Python driver (``_driver``), the same for
every engine, or an engine's compiled driver (MuJoCo's: ``mujoco_lean``).
"""

from __future__ import annotations

from ._driver import run_native

__all__ = ["run_native"]
