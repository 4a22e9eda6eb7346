"""Registry of backends: each adapter is optional and imports its engine only when used."""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass

from denoc.model import RobotModel

from .base import Plant


class BackendUnavailable(RuntimeError):
    """The engine of a backend is not installed (the message names the extra to install)."""


@dataclass(frozen=True)
class BackendSpec:
    name: str
    module: str  # adapter module inside backends/
    cls: str
    engine_module: str | None  # the engine's import name; None for built-in
    extra: str | None  # pip extra that installs the engine
    #: another backend whose plant this one is: the same engine run through a different closed
    #: loop (denoc-compiled: the denoc kernels in scenarios/compiled); None for an engine
    plant_of: str | None = None


BACKENDS: dict[str, BackendSpec] = {
    s.name: s
    for s in (
        BackendSpec("denoc", "backends.denoc_backend", "DenocPlant", None, None),
        # the denoc plant; scenarios.run_scenario runs its whole closed loop compiled
        BackendSpec(
            "denoc-compiled", "backends.denoc_backend", "DenocPlant", None, None, plant_of="denoc"
        ),
        BackendSpec(
            "pinocchio", "backends.pinocchio_backend", "PinocchioPlant", "pinocchio", "pinocchio"
        ),
        BackendSpec("mujoco", "backends.mujoco_backend", "MujocoPlant", "mujoco", "mujoco"),
        BackendSpec(
            "pybullet", "backends.pybullet_backend", "PybulletPlant", "pybullet", "pybullet"
        ),
    )
}


def _engine_version(spec: BackendSpec) -> str | None:
    """The installed engine version, or None when the engine is missing."""
    if spec.engine_module is None:
        import denoc

        return denoc.__version__
    from importlib import metadata

    dist = {"pinocchio": "pin", "mujoco": "mujoco", "pybullet": "pybullet"}[spec.engine_module]
    try:
        found = importlib.util.find_spec(spec.engine_module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        return None
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "unknown"


def backend_status() -> list[dict]:
    """One record per backend: name, available, engine_version, extra."""
    out = []
    for spec in BACKENDS.values():
        v = _engine_version(spec)
        out.append(
            {
                "name": spec.name,
                "available": v is not None,
                "engine_version": v or "",
                "extra": spec.extra or "",
            }
        )
    return out


def available_backends() -> list[str]:
    return [r["name"] for r in backend_status() if r["available"]]


def is_engine(name: str) -> bool:
    """True for a backend with a plant of its own; False for one that reuses another's
    (``denoc-compiled``: the denoc plant in a compiled closed loop), so that per-call checks
    and benchmarks do not count the same plant twice."""
    return BACKENDS[name].plant_of is None


def available_engines() -> list[str]:
    """The available backends that are engines (:func:`is_engine`), in registry order."""
    return [b for b in available_backends() if is_engine(b)]


def make_plant(name: str, model: RobotModel) -> Plant:
    """Build backend ``name`` for ``model``.

    Raises KeyError for an unknown name and BackendUnavailable when its engine is missing.
    """
    if name not in BACKENDS:
        raise KeyError(f"unknown backend '{name}'; known: {', '.join(BACKENDS)}")
    spec = BACKENDS[name]
    if spec.engine_module is not None and _engine_version(spec) is None:
        raise BackendUnavailable(
            f"backend '{name}' needs the {spec.engine_module} engine: "
            f"pip install 'denoc-bench[{spec.extra}]'"
        )
    cls = getattr(importlib.import_module(spec.module), spec.cls)
    return cls(model)
