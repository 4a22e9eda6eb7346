"""numba's disk cache of the kernels and of the compiled loop is keyed on their sources
(denoc/kernels/cache.py): an edit anywhere in them selects a fresh directory, so a stale build
that inlined old code or old layout constants is never loaded."""

from __future__ import annotations

from pathlib import Path

import denoc.kernels
from denoc.kernels import entry
from denoc.kernels.cache import cache_dir, source_digest

KERNELS = Path(denoc.kernels.__file__).resolve().parent


def test_kernels_are_cached_under_their_source_digest():
    digest = source_digest([KERNELS])
    path = Path(entry.forward_dynamics._cache._cache_path)
    assert f"kernels-{digest}" in path.parts


def test_compiled_loop_is_keyed_on_the_kernels_too():
    import scenarios.compiled
    from scenarios.compiled import _robot
    from scenarios.kernels import KERNELS_DIR

    here = Path(scenarios.compiled.__file__).resolve().parent
    laws = here.parent / "controllers"
    # denoc/*.py too: the task-space kernels inline denoc.geometry.rpy_into; the library laws
    # too: the loop calls (inlines) their kernels directly (scenarios/compiled/_lawcall.py)
    digest = source_digest([KERNELS, KERNELS.parent, KERNELS_DIR, laws, here])
    # the loop's one cached entry (the integrators and the driver compile into it)
    assert f"compiled-{digest}" in Path(_robot.drive_robot._cache._cache_path).parts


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
