"""The stepper of engine ``twin``: MuJoCo's stepper under the plug-in's name, without MuJoCo's
compiled driver (a third-party engine runs on the native loop's Python driver); and one that is
not a Stepper at all."""

from backends.mujoco_native import MujocoSim


class TwinStepper(MujocoSim):
    engine = "twin"
    compiled_driver = ""


class NotAStepper:
    engine = "twin_bad"
