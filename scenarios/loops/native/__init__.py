"""The loop ``native``: each engine steps itself (docs/native.md).

Backends ``mujoco-native``, ``pybullet-native``: the engine's own time stepping
(:mod:`.mujoco_sim`, :mod:`.pybullet_sim`), the law kernel of the other loops sampled at
``[control] rate_hz`` (each engine step when the scenario's controller is continuous) with its
torque held between samples, q, qd, the end-effector pose and Jacobian, the gravity torque
and (engine contact) the sensed force read from the engine.  :func:`run_native` is the
driver, the same for every engine.
"""

from __future__ import annotations

from ._driver import run_native

__all__ = ["run_native"]
