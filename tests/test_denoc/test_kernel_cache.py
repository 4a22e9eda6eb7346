"""numba's disk cache of the kernels and of the compiled loop is keyed on their sources
(denoc/kernels/cache.py): an edit anywhere in them selects a fresh directory, so a stale build
that inlined old code or old layout constants is never loaded.

The expected keys are computed here, not with the helper under test: the directories are named
from the repository's layout, and the digest is the one the helper documents (the first 16 hex
digits of SHA-256 over each directory's ``*.py`` files in name order, name then contents)."""

from __future__ import annotations

import hashlib
from pathlib import Path

from denoc.kernels import entry
from denoc.kernels.cache import cache_dir

ROOT = Path(__file__).resolve().parents[2]


def _digest(*dirs: str) -> str:
    """The documented key of the sources in ``dirs`` (paths relative to the repository)."""
    h = hashlib.sha256()
    for d in dirs:
        files = sorted((ROOT / d).glob("*.py"))
        assert files, d  # a directory that moved: the layout below is out of date
        for p in files:
            h.update(p.name.encode() + p.read_bytes())
    return h.hexdigest()[:16]


def test_kernels_are_cached_under_their_source_digest():
    path = Path(entry.forward_dynamics._cache._cache_path)
    assert f"kernels-{_digest('denoc/kernels')}" in path.parts


def test_compiled_loop_is_keyed_on_the_kernels_too():
    from scenarios.compiled import drive_robot

    # every source the loop inlines: DeNOC's kernels, denoc/*.py (the task-space kernels inline
    # denoc.geometry.rpy_into), the loop kernels, the library laws (the loop calls their kernels
    # directly, scenarios/compiled/_lawcall.py) and the loop itself
    digest = _digest(
        "denoc/kernels",
        "denoc",
        "scenarios/kernels",
        "scenarios/controllers",
        "scenarios/compiled",
    )
    # the loop's one cached entry (the integrators and the driver compile into it)
    assert f"compiled-{digest}" in Path(drive_robot._cache._cache_path).parts


def test_an_edit_selects_a_fresh_directory_and_drops_the_stale_one(tmp_path, monkeypatch):
    from numba.core import config

    src = tmp_path / "src"
    src.mkdir()
    (src / "layout.py").write_text("NS = 78\n")
    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "cache"))
    first = cache_dir("k-", [src], src)
    assert first.is_dir() and first.parent == tmp_path / "cache"
    assert cache_dir("k-", [src], src) == first  # unchanged sources: the same directory
    (src / "layout.py").write_text("NS = 79\n")  # a layout constant changes
    second = cache_dir("k-", [src], src)
    assert second != first and second.is_dir()
    assert not first.exists()  # the stale build is gone
    (src / "new_kernel.py").write_text("")  # a new file counts too
    assert cache_dir("k-", [src], src) != second


def test_loop_kernels_are_keyed_on_denoc_too():
    from scenarios.kernels import plane

    # the loop kernels inline denoc.geometry.rpy_into: denoc/*.py is in their key
    digest = _digest("scenarios/kernels", "denoc")
    assert f"loopkernels-{digest}" in Path(plane.gap._cache._cache_path).parts


def test_library_laws_are_keyed_on_the_loop_kernels():
    from scenarios.controllers.admittance import admittance_kernel

    # a law kernel inlines scenarios/kernels; its cache lies beside the law (its own package)
    path = Path(admittance_kernel._cache._cache_path)
    assert f"laws-{_digest('scenarios/kernels')}" in path.parts
    assert (ROOT / "scenarios" / "controllers" / "__pycache__") in path.parents
