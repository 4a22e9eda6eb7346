"""One plant interface over several dynamics engines.

from backends import make_plant, available_engines
plant = make_plant("mujoco", robot_model)

The registry holds engines only; how a scenario is integrated on one (the shared loop, the
compiled loop) is :mod:`scenarios.loops`.
"""

from .base import Plant, UnsupportedModel
from .registry import (
    BACKENDS,
    ENTRY_POINT_GROUP,
    STEPPER_GROUP,
    BackendUnavailable,
    EngineSpec,
    available_backends,
    available_engines,
    backend_status,
    engine_specs,
    engine_version,
    make_plant,
    native_engines,
    stepper_class,
    unavailable_reason,
)
from .stepper import Setting, Stepper

__all__ = [
    "BACKENDS",
    "ENTRY_POINT_GROUP",
    "STEPPER_GROUP",
    "BackendUnavailable",
    "EngineSpec",
    "Plant",
    "Setting",
    "Stepper",
    "UnsupportedModel",
    "available_backends",
    "available_engines",
    "backend_status",
    "engine_specs",
    "engine_version",
    "make_plant",
    "native_engines",
    "stepper_class",
    "unavailable_reason",
]
