"""The plant of engine ``twin``: MuJoCo's adapter under the plug-in's name."""

from backends.mujoco_backend import MujocoPlant


class TwinPlant(MujocoPlant):
    name = "twin"
    engine_name = "TwinJoCo"
