"""The checks every dynamics-engine adapter passes, written once for
tests/test_backends/test_backend_*.py.

References: the dense numpy DeNOC reference of tests/conftest.py (armature and damping,
gravity by eq 45 of Udai & Saha 2018) and two physical identities of the equation of motion
M(q) qdd + h(q, qd) + g(q) + D qd = tau: joint damping D enters the forward dynamics only
(never h), and armature adds diag(armature) to M and nothing else.

An engine's test module runs them by subclassing :class:`EngineChecks` with its engine name
and defining a module fixture ``damped`` (``damped_robot(ENGINE)``), which its own
engine-specific tests (sign conventions, what the engine is given) use too::

    @pytest.fixture(scope="module")
    def damped():
        return damped_robot("mujoco")

    class TestMujocoChecks(EngineChecks):
        engine = "mujoco"

The ``rng`` fixture and ``rel`` (the normwise relative error) are tests/conftest.py's.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import numpy as np
import pytest
from conftest import DenseReference, random_state, rel

from backends import make_plant
from denoc.generate import random_robot
from denoc.model import PRISMATIC, REVOLUTE, RobotModel

# 2-joint closed forms against a double-precision engine: only rounding separates them
RP_RTOL = 1e-13
# dense reference (explicit 6n matrices, LU solve) against an engine on a 7-joint robot
DENSE_RTOL = 1e-12

#: arguments of forward_dynamics every plant refuses, and the message it gives (7 joints)
BAD_INPUTS = [
    ((np.zeros(3), np.zeros(7), np.zeros(7)), r"q must have shape \(7,\)"),
    ((np.zeros(7), np.zeros(8), np.zeros(7)), r"qd must have shape"),
    ((np.zeros(7), np.zeros(7), [np.nan] * 7), "non-finite value in tau"),
    ((np.zeros(7), np.zeros(7), [np.inf] * 7), "non-finite value in tau"),
    ((["a"] * 7, np.zeros(7), np.zeros(7)), "q must be 7 numbers"),
]
BAD_INPUT_IDS = ["q-shape", "qd-shape", "tau-nan", "tau-inf", "q-not-numbers"]


class Damped(NamedTuple):
    """A 7-joint robot with armature and damping on every joint, one engine's plant of it,
    and its dense reference."""

    model: RobotModel
    plant: Any
    ref: DenseReference


def damped_robot(engine: str) -> Damped:
    """random_robot(7, 11) with armature and damping, revolute and prismatic joints."""
    model = random_robot(7, 11, armature=True, damping=True)
    assert all(j.armature > 0 and j.damping > 0 for j in model.joints)
    assert {j.type for j in model.joints} == {REVOLUTE, PRISMATIC}
    return Damped(model, make_plant(engine, model), DenseReference(model))


def with_joints(model: RobotModel, **fields: float) -> RobotModel:
    """``model`` with the named joint fields (damping, armature) set on every joint."""
    return dataclasses.replace(
        model, joints=tuple(dataclasses.replace(j, **fields) for j in model.joints)
    )


class EngineChecks:
    """The engine-independent tests, inherited by one ``Test<Engine>Checks`` class per engine
    (not collected itself: its name does not start with ``Test``)."""

    engine: str

    def test_against_dense_reference(self, damped: Damped, rng: np.random.Generator) -> None:
        """M, h, g (eq 45) and forward dynamics against the dense reference at 10 states."""
        model, plant, ref = damped
        for _ in range(10):
            q, qd = random_state(model, rng)
            tau = rng.normal(size=model.dof)
            assert rel(plant.mass_matrix(q), ref.mass_matrix(q)) < DENSE_RTOL
            assert rel(plant.bias_forces(q, qd), ref.bias_forces(q, qd)) < DENSE_RTOL
            assert rel(plant.gravity_torques(q), ref.gravity_eq45(q)) < DENSE_RTOL
            fd = plant.forward_dynamics(q, qd, tau)
            assert rel(fd, ref.forward_dynamics(q, qd, tau)) < DENSE_RTOL

    def test_damping_only_in_forward_dynamics(
        self, damped: Damped, rng: np.random.Generator
    ) -> None:
        """h excludes damping (bit-identical to the undamped robot's); M qdd + h + g + D qd =
        tau holds for the returned qdd, at 5 states; and the damping is really applied there
        (without it the acceleration differs)."""
        model, plant, _ = damped
        undamped = make_plant(self.engine, with_joints(model, damping=0.0))
        D = np.array([j.damping for j in model.joints])
        for _ in range(5):
            q, qd = random_state(model, rng)
            tau = rng.normal(size=model.dof)
            np.testing.assert_array_equal(plant.bias_forces(q, qd), undamped.bias_forces(q, qd))
            qdd = plant.forward_dynamics(q, qd, tau)
            residual = (
                plant.mass_matrix(q) @ qdd
                + plant.bias_forces(q, qd)
                + plant.gravity_torques(q)
                + D * qd
                - tau
            )
            # rounding level, relative to max(|tau|, 1)
            assert np.max(np.abs(residual)) < 1e-12 * max(np.max(np.abs(tau)), 1.0)
            assert rel(undamped.forward_dynamics(q, qd, tau), qdd) > 1e-6

    def test_armature_only_on_the_diagonal(self, damped: Damped, rng: np.random.Generator) -> None:
        """M minus the armature-free robot's M is diag(armature), to 1e-14 absolute."""
        model, plant, _ = damped
        bare = make_plant(self.engine, with_joints(model, armature=0.0))
        q, _ = random_state(model, rng)
        diff = plant.mass_matrix(q) - bare.mass_matrix(q)
        np.testing.assert_allclose(diff, np.diag([j.armature for j in model.joints]), atol=1e-14)

    def test_mass_matrix_symmetric_and_fresh(
        self, damped: Damped, rng: np.random.Generator
    ) -> None:
        """M is exactly symmetric, and a returned array is the caller's to modify."""
        model, plant, _ = damped
        q, _ = random_state(model, rng)
        M = plant.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        M[0, 0] = -1.0
        assert plant.mass_matrix(q)[0, 0] > 0

    def test_bias_forces_leave_gravity_alone(
        self, damped: Damped, rng: np.random.Generator
    ) -> None:
        """g after a bias_forces call (which an adapter may compute with gravity switched
        off) is bit-identical to g before it."""
        model, plant, _ = damped
        q, qd = random_state(model, rng)
        g1 = plant.gravity_torques(q)
        plant.bias_forces(q, qd)
        np.testing.assert_array_equal(plant.gravity_torques(q), g1)

    @pytest.mark.parametrize(("args", "match"), BAD_INPUTS, ids=BAD_INPUT_IDS)
    def test_bad_input(self, damped: Damped, args: tuple, match: str) -> None:
        with pytest.raises(ValueError, match=match):
            damped.plant.forward_dynamics(*args)
