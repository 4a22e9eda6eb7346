"""The control laws: one module per law, behind :class:`~scenarios.controllers.base.Controller`.

A law module declares its gains, its states, its numba kernel (:mod:`.kernel`) and its
Controller subclass; nothing else names it.  The registry is discovered: every module on this
package's ``__path__`` (pkgutil; a directory appended to it is scanned too) that defines a
Controller subclass with a ``name`` is a law, listed by ``order`` then name.

``load_controller("stiffness")`` looks a law up by name; ``load_controller("mylaws:PD")`` (or
``"mylaws.PD"``) loads a user's law: first ``mylaws.py`` next to the scenario file
(``base_dir``), loaded by path under a private module name without touching ``sys.path``, then
an importable module.  :func:`register` adds a law under a name for the current process.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import pkgutil
import sys
import types
from pathlib import Path

from ..errors import ScenarioError
from .base import ControlInput, Controller, ControlSetup, Gain, LawError, kernel_of

#: laws added by :func:`register`: name -> Controller subclass or "module:Class"
_EXTRA: dict[str, str | type] = {}
#: the package the users' law files are loaded under (never on sys.path)
USER_PACKAGE = "denoc_bench_user"
_NOT_LAWS = {"base", "kernel"}


def _law_modules(paths) -> list[tuple[str, list[type[Controller]]]]:
    """(module name, the laws it defines) of every law module on ``paths``, path by path, each
    by module name (pkgutil's order: a library law comes before a same-named one further on)."""
    out = []
    for info in pkgutil.iter_modules(paths):
        if info.name in _NOT_LAWS or info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{__name__}.{info.name}")
        laws = [
            obj
            for obj in vars(mod).values()
            if isinstance(obj, type)
            and issubclass(obj, Controller)
            and obj.__module__ == mod.__name__
            and obj.name
        ]
        out.append((info.name, laws))
    return out


def _discover() -> dict[str, type[Controller]]:
    """name -> class of every law module on ``__path__``, in ``order`` then name."""
    found: dict[str, type[Controller]] = {}
    for _, laws in _law_modules(__path__):
        for cls in laws:
            found.setdefault(cls.name, cls)
    return dict(sorted(found.items(), key=lambda kv: (kv[1].order, kv[0])))


@functools.cache
def library_kernels() -> tuple[tuple[str, object], ...]:
    """(module name, kernel) of every law module in this package's own directory (not a
    directory appended to ``__path__``) that has a kernel, by module name, found once per
    process: the laws the compiled loop calls directly (scenarios/compiled/_lawcall.py).  Its
    numba cache is keyed on this directory's sources, so the list and the compiled dispatch
    always agree."""
    out = []
    for name, laws in _law_modules([str(Path(__file__).resolve().parent)]):
        kernels = [kernel_of(cls) for cls in laws if kernel_of(cls) is not None]
        if kernels:
            out.append((name, kernels[0]))
    return tuple(out)


def registry() -> dict[str, type[Controller]]:
    """Every law by name: the discovered library laws, then those :func:`register` added."""
    out = _discover()
    for name, target in _EXTRA.items():
        out[name] = target if isinstance(target, type) else _import(target, "<registry>", name)
    return out


def register(name: str, target: str | type[Controller]) -> None:
    """Add a law under ``name``: a Controller subclass or its "module:Class" path."""
    _EXTRA[name] = target


def _user_module(path: Path) -> types.ModuleType:
    """The module of the user's file ``path``, loaded by path as
    ``denoc_bench_user.<digest of its directory>.<stem>`` and registered in sys.modules (so that
    pickling and dataclasses find it); reloaded when the file changed."""
    path = path.resolve()
    digest = "d" + hashlib.sha256(str(path.parent).encode()).hexdigest()[:12]
    pkg = f"{USER_PACKAGE}.{digest}"
    name = f"{pkg}.{path.stem}"
    st = path.stat()
    stamp = (st.st_mtime_ns, st.st_size)
    mod = sys.modules.get(name)
    if mod is not None and getattr(mod, "__denoc_stamp__", None) == stamp:
        return mod
    for p in (USER_PACKAGE, pkg):  # namespace parents, so that `import a.b.c` resolves
        if p not in sys.modules:
            parent = types.ModuleType(p)
            parent.__path__ = []
            sys.modules[p] = parent
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    mod.__denoc_stamp__ = stamp
    sys.modules[name] = mod
    # no __pycache__ written beside the user's file: nothing outside --out is written
    # (docs/reliability.md, G3), and a read-only law directory loads the same
    dont_write, sys.dont_write_bytecode = sys.dont_write_bytecode, True
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[name]
        raise
    finally:
        sys.dont_write_bytecode = dont_write
    return mod


def _import(path: str, source: str, field: str, base_dir: Path | None = None) -> type[Controller]:
    mod_name, sep, cls_name = path.partition(":")
    if not sep:
        mod_name, _, cls_name = path.rpartition(".")
    known = ", ".join(_discover())
    if not mod_name or not cls_name:
        raise ScenarioError(
            source,
            field,
            f"unknown controller '{path}'; known: {known}, or a "
            "path 'module:ClassName' (module.py next to the scenario, or importable)",
        )
    file = Path(base_dir) / (mod_name.replace(".", "/") + ".py") if base_dir else None
    try:
        if file is not None and file.is_file():
            mod = _user_module(file)
        else:
            mod = importlib.import_module(mod_name)
    except ImportError as exc:
        where = f" (no {file.name} next to the scenario)" if file is not None else ""
        raise ScenarioError(
            source,
            field,
            f"unknown controller '{path}': cannot import {mod_name}{where}: {exc}; known: {known}",
        ) from None
    except (Exception, SystemExit) as exc:  # sys.exit at import: the law file's error
        from .base import describe_user_error

        msg = describe_user_error(exc, type(exc), path).replace(f"law '{path}' raised", "raised")
        raise ScenarioError(source, field, f"loading controller '{path}' {msg}") from None
    cls = getattr(mod, cls_name, None)
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ScenarioError(
            source, field, f"'{path}' is not a subclass of scenarios.controllers.Controller"
        )
    return cls


def load_controller(
    name_or_dotted_path: str,
    *,
    source: str = "<controller>",
    field: str = "controller.law",
    base_dir: str | Path | None = None,
) -> type[Controller]:
    """The Controller class for a law name or ``module:Class``; ScenarioError if unknown.

    ``base_dir``: the scenario file's directory, searched first for ``module.py``.
    """
    key = str(name_or_dotted_path)
    reg = registry()
    if key in reg:
        return reg[key]
    return _import(key, source, field, Path(base_dir) if base_dir is not None else None)


def list_controllers() -> list[dict]:
    """One record per registered law: name, module, description, compiled (has a kernel)."""
    return [
        {
            "name": name,
            "module": f"{cls.__module__}:{cls.__qualname__}",
            "description": cls.description,
            "compiled": kernel_of(cls) is not None,
        }
        for name, cls in registry().items()
    ]


__all__ = [
    "ControlInput",
    "ControlSetup",
    "Controller",
    "Gain",
    "LawError",
    "kernel_of",
    "list_controllers",
    "load_controller",
    "register",
    "registry",
]
