"""Registry of engines: each adapter is optional and imports its engine only when used.

The registry holds *engines* only (denoc, pinocchio, mujoco, pybullet, drake, and any plug-in):
a plant per engine.  How a scenario is integrated on an engine (the shared scipy loop, the compiled
loop, ...) is the other axis, :mod:`scenarios.loops`.

Third-party engines plug in without editing this package: a distribution that implements
:class:`backends.base.Plant` declares it under the entry-point group ``denoc_bench.engines``::

    [project.entry-points."denoc_bench.engines"]
    myengine = "my_package.plant:MyPlant"

The entry point's name is the engine's name; the class may carry ``engine_name`` (shown by
``denoc-bench list``; default: the distribution's name), ``engine_version`` (default: the
distribution's version) and ``tolerances`` (quantity -> relative tolerance of its agreement
with denoc for ``denoc-bench check``; default :data:`PLUGIN_RTOL` for every quantity).  A
plug-in whose import fails is listed as unavailable with the import error; it never breaks the
built-in engines.

An engine that steps itself joins the native loop (scenarios/loops/native/) with a
:class:`backends.stepper.Stepper`: the built-in ones are declared in :mod:`backends.steppers`, a
plug-in declares its class under the entry-point group ``denoc_bench.steppers``, named as its
engine::

    [project.entry-points."denoc_bench.steppers"]
    myengine = "my_package.stepper:MyStepper"
"""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass
from functools import cache
from importlib import metadata

from denoc.model import RobotModel

from .base import Plant

#: the entry-point group third-party engines register under
ENTRY_POINT_GROUP = "denoc_bench.engines"
#: the entry-point group third-party engines' steppers register under (native loop)
STEPPER_GROUP = "denoc_bench.steppers"
#: relative agreement tolerance of a plug-in engine with denoc, unless its class says otherwise
PLUGIN_RTOL = 1e-12


class BackendUnavailable(RuntimeError):
    """The engine of a backend is not installed (the message names the extra to install)."""


@dataclass(frozen=True)
class EngineSpec:
    """One engine: where its adapter lives and what installs it.

    ``module``/``cls``: the adapter class (imported only when a plant is made or, for a plug-in,
    when its availability is asked); ``engine_module``: the engine's import name (None: built
    in, or a plug-in, whose availability is its own import); ``extra``: the pip extra of this
    package that installs the engine (None for built-in engines and plug-ins); ``dist``: the
    distribution whose version is the engine's version; ``plugin``: True for an entry-point
    engine.
    """

    name: str
    module: str
    cls: str
    engine_module: str | None
    extra: str | None
    dist: str | None = None
    plugin: bool = False

    def install_hint(self) -> str:
        """What to do to make the engine available (one phrase)."""
        if self.plugin:
            return f"reinstall the plug-in distribution '{self.dist}'"
        return f"pip install 'denoc-bench[{self.extra}]'" if self.extra else ""


#: the built-in engines, in report order (the reference first)
BACKENDS: dict[str, EngineSpec] = {
    s.name: s
    for s in (
        EngineSpec("denoc", "backends.denoc_backend", "DenocPlant", None, None, "denoc-bench"),
        EngineSpec(
            "pinocchio",
            "backends.pinocchio_backend",
            "PinocchioPlant",
            "pinocchio",
            "pinocchio",
            "pin",
        ),
        EngineSpec(
            "mujoco", "backends.mujoco_backend", "MujocoPlant", "mujoco", "mujoco", "mujoco"
        ),
        EngineSpec(
            "pybullet",
            "backends.pybullet_backend",
            "PybulletPlant",
            "pybullet",
            "pybullet",
            "pybullet",
        ),
        EngineSpec("drake", "backends.drake_backend", "DrakePlant", "pydrake", "drake", "drake"),
    )
}


@cache
def _plugins() -> tuple[tuple[EngineSpec, str], ...]:
    """(spec, problem) of every entry point in :data:`ENTRY_POINT_GROUP`, once per process;
    ``problem`` is '' for a well-formed one, else why it cannot be used."""
    out = []
    try:
        eps = metadata.entry_points(group=ENTRY_POINT_GROUP)
    except Exception:  # a broken metadata directory must not break the built-in engines
        return ()
    seen: set[str] = set(BACKENDS)
    for ep in sorted(eps, key=lambda e: e.name):
        dist = ep.dist.name if getattr(ep, "dist", None) is not None else None
        module, _, attr = ep.value.partition(":")
        spec = EngineSpec(ep.name, module.strip(), attr.strip(), None, None, dist, plugin=True)
        problem = ""
        if not module.strip() or not attr.strip():
            problem = f"entry point value {ep.value!r} is not 'module:PlantClass'"
        elif ep.name in seen:
            problem = f"the name '{ep.name}' is taken by another engine"
        seen.add(ep.name)
        out.append((spec, problem))
    return tuple(out)


def engine_specs() -> dict[str, EngineSpec]:
    """Every engine: the built-in ones, then the plug-ins (name order)."""
    out = dict(BACKENDS)
    for spec, problem in _plugins():
        if not problem:
            out.setdefault(spec.name, spec)
    return out


@cache
def _plugin_class(spec: EngineSpec) -> type[Plant]:
    """The plug-in's Plant class; ImportError (with the reason) when it cannot be loaded."""
    try:
        cls = getattr(importlib.import_module(spec.module), spec.cls)
    except Exception as exc:  # any failure of a third-party import is "unavailable"
        raise ImportError(f"{type(exc).__name__}: {exc}") from None
    if not (isinstance(cls, type) and issubclass(cls, Plant)):
        raise ImportError(f"{spec.module}:{spec.cls} is not a backends.base.Plant subclass")
    _register_tolerances(spec, cls)
    return cls


def _register_tolerances(spec: EngineSpec, cls: type[Plant]) -> None:
    """Enter the plug-in's agreement tolerances in backends.tolerances.TOLERANCES (its own
    ``tolerances`` mapping, else :data:`PLUGIN_RTOL`), so that ``check`` compares it as it
    compares a built-in engine."""
    from .tolerances import ATOL, QUANTITIES, TOLERANCES, Tolerance

    if spec.name in TOLERANCES:
        return
    own = dict(getattr(cls, "tolerances", None) or {})
    TOLERANCES[spec.name] = {
        q: Tolerance(
            float(own.get(q, PLUGIN_RTOL)),
            ATOL,
            f"{spec.name}: {'declared by' if q in own else 'default of'} the plug-in "
            f"{spec.dist or spec.module}",
        )
        for q in QUANTITIES
    }


def _engine_version(spec: EngineSpec) -> tuple[str | None, str]:
    """(version, problem): the installed engine version or None, and why it is missing."""
    if spec.plugin:
        try:
            cls = _plugin_class(spec)
        except ImportError as exc:
            return None, f"plug-in import failed: {exc}"
        v = str(getattr(cls, "engine_version", "") or "")
        if not v and spec.dist:
            try:
                v = metadata.version(spec.dist)
            except metadata.PackageNotFoundError:
                v = "unknown"
        return v or "unknown", ""
    if spec.engine_module is None:
        import denoc

        return denoc.__version__, ""
    try:
        found = importlib.util.find_spec(spec.engine_module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        return None, f"the {spec.engine_module} engine is not installed"
    try:
        return metadata.version(spec.dist or spec.engine_module), ""
    except metadata.PackageNotFoundError:
        return "unknown", ""


def backend_status() -> list[dict]:
    """One record per engine: name, available, engine_version, extra, engine (the engine's own
    name), plugin (its distribution, '' for built-in ones) and error (why it is unavailable,
    '' when available).  Malformed plug-in entry points are listed too, as unavailable."""
    out = []
    for spec in engine_specs().values():
        v, problem = _engine_version(spec)
        engine = spec.name
        if spec.plugin and v is not None:
            engine = str(getattr(_plugin_class(spec), "engine_name", "") or spec.dist or engine)
        out.append(
            {
                "name": spec.name,
                "available": v is not None,
                "engine_version": v or "",
                "extra": spec.extra or "",
                "engine": engine,
                "plugin": spec.dist if spec.plugin else "",
                "error": "" if v is not None else f"{problem}; {spec.install_hint()}".strip("; "),
            }
        )
    for spec, problem in _plugins():
        if problem:
            out.append(
                {
                    "name": spec.name,
                    "available": False,
                    "engine_version": "",
                    "extra": "",
                    "engine": spec.name,
                    "plugin": spec.dist or "",
                    "error": problem,
                }
            )
    return out


def available_engines() -> list[str]:
    """The engines whose plant can be made here, in registry order."""
    return [r["name"] for r in backend_status() if r["available"]]


#: the same as :func:`available_engines` (the registry holds engines only)
available_backends = available_engines


def engine_version(name: str) -> str:
    """The installed version of engine ``name`` ('' when missing or unknown)."""
    spec = engine_specs().get(name)
    return (_engine_version(spec)[0] or "") if spec is not None else ""


def unavailable_reason(name: str) -> str:
    """Why engine ``name`` cannot be used here, with what to install ('' when it can)."""
    for r in backend_status():
        if r["name"] == name:
            return r["error"]
    return f"unknown engine '{name}'"


def make_plant(name: str, model: RobotModel) -> Plant:
    """Build engine ``name``'s plant for ``model``.

    Raises KeyError for an unknown name and BackendUnavailable when its engine is missing (or
    its plug-in does not import).
    """
    specs = engine_specs()
    if name not in specs:
        raise KeyError(f"unknown engine '{name}'; known: {', '.join(specs)}")
    spec = specs[name]
    if spec.plugin:
        try:
            cls = _plugin_class(spec)
        except ImportError as exc:
            raise BackendUnavailable(
                f"engine '{name}' is not available: its plug-in failed to import ({exc})"
            ) from None
        plant = cls(model)
        # the registry's name is the entry point's; the version that of the distribution
        if getattr(plant, "name", "") != name:
            plant.name = name
        if not getattr(plant, "engine", ""):
            plant.engine = str(getattr(cls, "engine_name", "") or spec.dist or name)
        if not getattr(plant, "engine_version", ""):
            plant.engine_version = _engine_version(spec)[0] or ""
        return plant
    if spec.engine_module is not None and _engine_version(spec)[0] is None:
        raise BackendUnavailable(
            f"backend '{name}' needs the {spec.engine_module} engine: {spec.install_hint()}"
        )
    cls = getattr(importlib.import_module(spec.module), spec.cls)
    return cls(model)


@cache
def _stepper_entry_points() -> dict[str, str]:
    """engine -> "module:Class" of every entry point in :data:`STEPPER_GROUP`, once per process."""
    try:
        eps = metadata.entry_points(group=STEPPER_GROUP)
    except Exception:  # a broken metadata directory must not break the built-in steppers
        return {}
    return {ep.name: ep.value for ep in sorted(eps, key=lambda e: e.name)}


def native_engines() -> list[str]:
    """The engines with a stepper (the native loop's), built-in first, installed or not."""
    from .steppers import BUILT_IN

    specs = engine_specs()
    out = [e for e in specs if e in BUILT_IN]
    out += [e for e in _stepper_entry_points() if e in specs and e not in BUILT_IN]
    return out


@cache
def stepper_class(name: str):
    """Engine ``name``'s :class:`backends.stepper.Stepper` class (its class data need no
    engine import for a built-in one).  KeyError when the engine has none; BackendUnavailable
    when a plug-in's stepper does not import or is not a Stepper."""
    from .stepper import Stepper
    from .steppers import BUILT_IN

    if name in BUILT_IN:
        return BUILT_IN[name]
    value = _stepper_entry_points().get(name)
    if value is None or name not in engine_specs():
        raise KeyError(f"engine '{name}' has no stepper (engines with one: "
                       f"{', '.join(native_engines())})")  # fmt: skip
    module, _, attr = value.partition(":")
    try:
        cls = getattr(importlib.import_module(module.strip()), attr.strip())
    except Exception as exc:  # any failure of a third-party import is "unavailable"
        raise BackendUnavailable(
            f"engine '{name}': its stepper {value!r} failed to import ({type(exc).__name__}: {exc})"
        ) from None
    if not (isinstance(cls, type) and issubclass(cls, Stepper)):
        raise BackendUnavailable(f"engine '{name}': {value} is not a backends.stepper.Stepper")
    if cls.engine != name:
        raise BackendUnavailable(
            f"engine '{name}': its stepper {value} declares engine '{cls.engine}'"
        )
    return cls


#: the former name of :class:`EngineSpec`
BackendSpec = EngineSpec
