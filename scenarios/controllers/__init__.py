"""The control laws: one module each, behind :class:`~scenarios.controllers.base.Controller`.

``load_controller("stiffness")`` looks a law up in :data:`REGISTRY`;
``load_controller("mypkg.mylaw:MyLaw")`` (or ``"mypkg.mylaw.MyLaw"``) imports a user's law
without editing this package.  :func:`register` adds one to the registry at run time.
"""

from __future__ import annotations

import importlib

from ..errors import ScenarioError
from .base import ControlInput, Controller, ControlSetup, Gain

#: law name -> "module:Class"
REGISTRY: dict[str, str] = {
    "stiffness": "scenarios.controllers.stiffness:StiffnessController",
    "impedance": "scenarios.controllers.impedance:ImpedanceController",
    "admittance": "scenarios.controllers.admittance:AdmittanceController",
    "hybrid": "scenarios.controllers.hybrid:HybridController",
}


def register(name: str, target: str | type[Controller]) -> None:
    """Add a law under ``name``: a Controller subclass or its "module:Class" path."""
    if isinstance(target, type):
        target = f"{target.__module__}:{target.__qualname__}"
    REGISTRY[name] = target


def _import(path: str, source: str, field: str) -> type[Controller]:
    mod_name, sep, cls_name = path.partition(":")
    if not sep:
        mod_name, _, cls_name = path.rpartition(".")
    if not mod_name or not cls_name:
        raise ScenarioError(
            source,
            field,
            f"unknown controller '{path}'; known: {', '.join(REGISTRY)}, or a "
            "dotted path 'package.module:ClassName'",
        )
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as exc:
        raise ScenarioError(
            source,
            field,
            f"unknown controller '{path}': cannot import {mod_name}: {exc}; "
            f"known: {', '.join(REGISTRY)}",
        ) from None
    cls = getattr(mod, cls_name, None)
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ScenarioError(
            source, field, f"'{path}' is not a subclass of scenarios.controllers.Controller"
        )
    return cls


def load_controller(
    name_or_dotted_path: str, *, source: str = "<controller>", field: str = "controller.law"
) -> type[Controller]:
    """The Controller class for a registry name or a dotted path; ScenarioError if unknown."""
    key = str(name_or_dotted_path)
    if key in REGISTRY:
        return _import(REGISTRY[key], source, field)
    return _import(key, source, field)


def list_controllers() -> list[dict]:
    """One record per registered law: name, module, description."""
    out = []
    for name, path in REGISTRY.items():
        cls = load_controller(name)
        out.append({"name": name, "module": path, "description": cls.description})
    return out


__all__ = [
    "REGISTRY",
    "ControlInput",
    "ControlSetup",
    "Controller",
    "Gain",
    "list_controllers",
    "load_controller",
    "register",
]
