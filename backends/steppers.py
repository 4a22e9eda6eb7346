"""The built-in engines' steppers, declared: their class data (backends/stepper.py) without
importing the engines; each implementation (``implementation``) imports its engine when a
stepper is opened.  docs/native.md gives the reasons for each default."""

from __future__ import annotations

from .stepper import Setting, Stepper


class MujocoStepper(Stepper):
    """MuJoCo's ``mj_step`` with its own timestep and integrator."""

    engine = "mujoco"
    integrators = ("implicitfast", "Euler", "RK4")
    default_dt = 1e-4
    compiled_driver = "scenarios.loops.native.mujoco_lean:run_lean"
    implementation = "backends.mujoco_native:MujocoSim"


class PybulletStepper(Stepper):
    """PyBullet's ``stepSimulation`` with its time step and sub-steps."""

    engine = "pybullet"
    integrators = ("semi-implicit Euler",)
    settings = {"substeps": Setting("count", 1, doc="Bullet sub-steps per engine step")}
    default_dt = 1e-4
    implementation = "backends.pybullet_native:PybulletSim"


class DrakeStepper(Stepper):
    """Drake's Simulator on a MultibodyPlant: its error-controlled integrators or its discrete
    plant."""

    engine = "drake"
    integrators = ("runge_kutta3", "radau3", "implicit_euler", "discrete")
    settings = {
        "accuracy": Setting(
            "number", 1e-6, doc="target accuracy of the error-controlled integrators"
        ),
        # the continuous integrators ignore it, as "discrete" ignores accuracy
        "discrete_solver": Setting(
            "choice", "sap", ("sap", "tamsi"), doc="the discrete plant's contact solver"
        ),
    }
    default_dt = 1e-4
    implementation = "backends.drake_native:DrakeSim"


#: the built-in steppers by engine
BUILT_IN = {c.engine: c for c in (MujocoStepper, PybulletStepper, DrakeStepper)}
