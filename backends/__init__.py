"""One plant interface over several dynamics engines.

from backends import make_plant, available_backends
plant = make_plant("mujoco", robot_model)
"""

from .base import Plant, UnsupportedModel
from .registry import (
    BACKENDS,
    BackendUnavailable,
    available_backends,
    available_engines,
    backend_status,
    is_engine,
    make_plant,
)

__all__ = [
    "BACKENDS",
    "BackendUnavailable",
    "Plant",
    "UnsupportedModel",
    "available_backends",
    "available_engines",
    "backend_status",
    "is_engine",
    "make_plant",
]
