"""No private name crosses a module boundary in the four packages (issue 19, item 3).

A name or module whose last-but-not-dunder spelling starts with ``_`` belongs to the module
or package that holds it:

* ``_name`` defined in module ``pkg.mod`` may be used by ``pkg.mod`` only;
* ``_name`` defined in a package ``pkg`` (its ``__init__``) by ``pkg`` and its submodules;
* a private module ``pkg._mod`` by ``pkg`` and its submodules (and subpackages).

The scan reads every ``.py`` file of denoc/, backends/, scenarios/ and reports/ with :mod:`ast`
(nothing is imported, so an engine that is missing cannot hide a case) and looks at

* ``import a._b`` / ``from a import _b`` / ``from ._b import c`` (relative imports resolved);
* attribute chains on an imported module, e.g. ``executors._WARMED`` after
  ``from reports.runs import executors``.

It cannot see a private attribute of an *instance* (``obj._x``), whose type is not known
statically.  Only targets inside the four packages are judged: a third-party library's
privates (numba's) are that library's business.  Tests are not scanned: they may test
internals.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("denoc", "backends", "scenarios", "reports")


def _is_private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def _module_name(root: Path, path: Path) -> tuple[str, bool]:
    """Dotted module name of a source file, and whether it is a package's ``__init__``."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    is_pkg = parts[-1] == "__init__"
    if is_pkg:
        parts.pop()
    return ".".join(parts), is_pkg


def _sources(root: Path) -> dict[str, tuple[Path, bool]]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            name, is_pkg = _module_name(root, path)
            out[name] = (path, is_pkg)
    return out


def _crossings(importer: str, target: str) -> list[str]:
    """The owners whose private part of ``target`` ``importer`` reaches from outside.

    For every private component of the dotted ``target`` the owner is the path before it;
    ``importer`` is inside when it is the owner or one of the owner's submodules.
    """
    parts = target.split(".")
    if parts[0] not in PACKAGES:
        return []
    bad = []
    for i, part in enumerate(parts):
        if i and _is_private(part):
            owner = ".".join(parts[:i])
            if importer != owner and not importer.startswith(owner + "."):
                bad.append(owner)
    return bad


def _resolve_from(importer: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    """The absolute module of ``from <module> import ...`` (relative levels resolved)."""
    if not node.level:
        return node.module or ""
    base = importer.split(".")
    # level 1 is the importer's own package: the module itself for an __init__, else its parent
    drop = node.level - 1 if is_pkg else node.level
    base = base[: len(base) - drop] if drop else base
    return ".".join(base + ([node.module] if node.module else []))


def _attribute_chain(node: ast.Attribute) -> list[str] | None:
    """``a.b.c`` as ["a", "b", "c"], or None when the chain does not start at a plain name."""
    parts = []
    cur: ast.expr = node
    while isinstance(cur, ast.Attribute):
        parts.append(cur.attr)
        cur = cur.value
    if not isinstance(cur, ast.Name):
        return None
    parts.append(cur.id)
    return parts[::-1]


def scan(root: Path = ROOT) -> list[str]:
    """Every crossing under ``root``, as "path:line: importer uses target (private to owner)"."""
    sources = _sources(root)
    found = []
    for importer, (path, is_pkg) in sources.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        # names bound to modules of the four packages anywhere in the file (function-local
        # imports included: that is where the CLI keeps its heavy ones)
        modules: dict[str, str] = {}
        uses: list[tuple[int, str]] = []
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    uses.append((node.lineno, alias.name))
                    if alias.asname:
                        modules[alias.asname] = alias.name
                    else:
                        head = alias.name.split(".")[0]
                        modules[head] = head
            elif isinstance(node, ast.ImportFrom):
                base = _resolve_from(importer, is_pkg, node)
                for alias in node.names:
                    if alias.name == "*":
                        continue
                    target = f"{base}.{alias.name}"
                    uses.append((node.lineno, target))
                    if target in sources:
                        modules[alias.asname or alias.name] = target
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute):
                chain = _attribute_chain(node)
                if chain and chain[0] in modules:
                    uses.append((node.lineno, ".".join([modules[chain[0]], *chain[1:]])))
        rel = path.relative_to(root)
        for line, target in sorted(set(uses)):
            for owner in _crossings(importer, target):
                found.append(f"{rel}:{line}: {importer} uses {target} (private to {owner})")
    return found


def test_crossings_rule():
    """The rule on its own, on made-up names: who may reach which private part."""
    assert _crossings("reports.runs.sweep", "reports.runs.executors._WARMED") == [
        "reports.runs.executors"
    ]
    assert _crossings("reports.runs.executors", "reports.runs.executors._WARMED") == []
    # a private module belongs to its package, subpackages included
    assert _crossings("scenarios.format.schema", "scenarios.format._parse.Table") == []
    assert _crossings("scenarios.format.sub.x", "scenarios.format._parse.Table") == []
    assert _crossings("scenarios.controllers.kernel", "scenarios.kernels._jit.JIT") == [
        "scenarios.kernels"
    ]
    # a private name inside a private module is the module's own, even for its siblings
    assert _crossings("scenarios.format.schema", "scenarios.format._parse._x") == [
        "scenarios.format._parse"
    ]
    # a package's private name: its submodules may use it
    assert _crossings("reports.cli.commands.x", "reports.cli._y") == []
    assert _crossings("numba_user", "numba.experimental._get_jit_address") == []
    assert _crossings("reports.x", "reports.__version__") == []


def test_scan_sees_relative_and_attribute_uses(tmp_path):
    """The scan resolves relative imports and attribute chains on imported modules."""
    pkg = tmp_path / "reports"
    (pkg / "a").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a" / "__init__.py").write_text("from ._m import X\n")  # fine: its own package
    (pkg / "a" / "_m.py").write_text("X = 1\n_Y = 2\n")
    (pkg / "b.py").write_text(
        "from .a import _m\n"  # private module of reports.a, used from reports.b
        "from reports.a import _m as m2\n"
        "import reports.a._m\n"
        "def f():\n"
        "    from reports import a\n"
        "    return a._m.X + reports.a._m._Y\n"
    )
    found = scan(tmp_path)
    assert all(f.startswith("reports/b.py:") for f in found), found
    lines = sorted({int(f.split(":")[1]) for f in found})
    assert lines == [1, 2, 3, 6], found
    assert any("reports.a._m._Y (private to reports.a._m)" in f for f in found), found


def test_no_private_name_crosses_a_module_boundary():
    found = scan()
    assert not found, "private names used outside their owner:\n" + "\n".join(found)
