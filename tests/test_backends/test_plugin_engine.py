"""A third-party engine plugs in through the entry-point group ``denoc_bench.engines``.

The plug-in (tests/data/plugin_engine: a dense DeNOC reference, numpy matrices, none of denoc's
recursive kernels, and a second entry point whose import fails) is really installed with pip
into a temporary directory, and the CLI runs in subprocesses with that directory on PYTHONPATH,
as a user's installed plug-in would be found.

pip builds the plug-in from its pyproject.toml when the build backend can run offline here
(setuptools with bdist_wheel: setuptools >= 70.1, or the ``wheel`` package); otherwise (this
venv has setuptools 65 and no ``wheel``, a fresh machine may have neither) the test packs the
wheel itself from the same pyproject.toml (a wheel is a zip of the package and its dist-info),
and pip installs that, which needs no build backend.
"""

from __future__ import annotations

import base64
import hashlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest
from cli_helpers import ROOT

# slow: a wheel installed into a scratch environment, the CLI in a subprocess
pytestmark = pytest.mark.slow

PLUGIN_SRC = ROOT / "tests" / "data" / "plugin_engine"
_MAIN = "import sys; from reports.cli import main; sys.exit(main(sys.argv[1:]))"


def _backend_can_build() -> bool:
    if importlib.util.find_spec("wheel") is not None:
        return True
    try:
        from importlib.metadata import version

        major, minor = (int(x) for x in version("setuptools").split(".")[:2])
    except Exception:
        return False
    return (major, minor) >= (70, 1)


def _pack_wheel(src: Path, dest: Path) -> Path:
    """A pure-Python wheel of the project at ``src`` (PEP 427), from its pyproject.toml."""
    meta = tomllib.loads((src / "pyproject.toml").read_text(encoding="utf-8"))
    proj = meta["project"]
    name, version = proj["name"].replace("-", "_"), proj["version"]
    dist_info = f"{name}-{version}.dist-info"
    files: dict[str, bytes] = {}
    for pkg in meta["tool"]["setuptools"]["packages"]:
        for p in sorted((src / pkg).rglob("*.py")):
            files[p.relative_to(src).as_posix()] = p.read_bytes()
    files[f"{dist_info}/METADATA"] = (
        f"Metadata-Version: 2.1\nName: {proj['name']}\nVersion: {version}\n"
        f"Summary: {proj.get('description', '')}\n"
    ).encode()
    files[f"{dist_info}/WHEEL"] = (
        b"Wheel-Version: 1.0\nGenerator: tests/test_backends/test_plugin_engine.py\n"
        b"Root-Is-Purelib: true\nTag: py3-none-any\n"
    )
    eps = ""
    for group, entries in proj.get("entry-points", {}).items():
        eps += f"[{group}]\n" + "".join(f"{k} = {v}\n" for k, v in entries.items()) + "\n"
    files[f"{dist_info}/entry_points.txt"] = eps.encode()
    record = []
    for path, data in files.items():
        digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
        record.append(f"{path},sha256={digest},{len(data)}")
    record.append(f"{dist_info}/RECORD,,")
    files[f"{dist_info}/RECORD"] = ("\n".join(record) + "\n").encode()
    whl = dest / f"{name}-{version}-py3-none-any.whl"
    with zipfile.ZipFile(whl, "w") as z:
        for path, data in files.items():
            z.writestr(path, data)
    return whl


@pytest.fixture(scope="module")
def plugin_env(tmp_path_factory) -> dict:
    """The environment of a process that sees the installed plug-in."""
    base = tmp_path_factory.mktemp("plugin")
    target = base / "site"
    src = base / "src"
    shutil.copytree(PLUGIN_SRC, src)  # a build writes into its source tree: not the repo's
    if _backend_can_build():
        what = [str(src), "--no-build-isolation"]
    else:
        what = [str(_pack_wheel(src, base))]
    pip = [sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "--quiet"]
    res = subprocess.run(
        [*pip, "--target", str(target), *what], capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stdout + res.stderr
    assert list(target.glob("*.dist-info/entry_points.txt"))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(target), str(ROOT)])
    return env


def _cli(env: dict, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", _MAIN, *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd or ROOT,
        timeout=600,
    )


def test_list_shows_the_plugin_and_the_broken_one(plugin_env, tmp_path):
    out = tmp_path / "list.json"
    res = _cli(plugin_env, "list", "--json", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Traceback" not in res.stderr
    by = {b["name"]: b for b in json.loads(out.read_text())["backends"]}
    dense = by["dense"]
    assert dense["available"] is True and dense["engine_version"] == "0.3.0-dense"
    assert dense["engine"] == "dense-numpy" and dense["plugin"] == "denoc-bench-dense-engine"
    assert dense["loops"] == ["shared"] and dense["labels"] == ["dense"]
    broken = by["broken"]
    assert broken["available"] is False
    assert "libdense_native.so" in broken["error"]
    # the built-in engines are unaffected
    assert by["denoc"]["available"] and by["denoc"]["loops"] == ["shared", "compiled"]


def test_check_passes_against_denoc(plugin_env, tmp_path):
    out = tmp_path / "check.json"
    res = _cli(plugin_env, "check", "rp", "--backend", "dense", "--states", "20", "--json",
               str(out))  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    assert "PASS" in res.stdout
    recs = json.loads(out.read_text())
    assert {r["backend"] for r in recs} == {"dense"} and len(recs) == 6
    for r in recs:
        assert r["passed"] and r["max_rel"] <= 1e-12, r


def test_check_without_backend_includes_the_plugin(plugin_env, tmp_path):
    out = tmp_path / "check.json"
    res = _cli(plugin_env, "check", "rp", "--states", "5", "--json", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "dense" in {r["backend"] for r in json.loads(out.read_text())}


def test_run_agrees_with_denoc(plugin_env, tmp_path):
    import pandas as pd

    out = tmp_path / "out"
    res = _cli(plugin_env, "run", "rp-stiffness", "--backend", "denoc", "--backend", "dense",
               "--out", str(out))  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    s = pd.read_csv(out / "summary.csv").set_index("backend")
    assert set(s.index) == {"denoc", "dense"}
    assert (s["status"] == "ok").all()
    assert s.loc["dense", "engine"] == "dense" and s.loc["dense", "loop"] == "shared"
    assert s.loc["dense", "engine_version"] == "0.3.0-dense"
    # the same closed loop on an independent dense model: agreement far below the gate's bounds
    assert s.loc["dense", "dev_q_max"] < 1e-9
    assert s.loc["dense", "dev_f_max"] < 1e-6
    assert abs(s.loc["dense", "contact_t"] - s.loc["denoc", "contact_t"]) < 1e-9
    g = _cli(plugin_env, "gate", str(out))
    assert g.returncode == 0, g.stdout + g.stderr
    assert "gate: PASS" in g.stdout


def test_a_broken_plugin_is_a_clear_error(plugin_env, tmp_path):
    res = _cli(plugin_env, "run", "rp-stiffness", "--backend", "broken", "--out",
               str(tmp_path / "o"))  # fmt: skip
    assert res.returncode == 2, res.stdout + res.stderr
    assert "Traceback" not in res.stderr
    assert "broken" in res.stderr and "libdense_native.so" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_matrix_and_bench_take_the_plugin(plugin_env, tmp_path):
    import pandas as pd

    out = tmp_path / "m"
    res = _cli(plugin_env, "matrix", "--scenario", "rp-impedance", "--backend", "dense",
               "--out", str(out), "--gate")  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    assert "gate: PASS" in res.stdout
    s = pd.read_csv(out / "summary.csv")
    assert sorted(s["backend"]) == ["denoc", "dense"] and (s["status"] == "ok").all()
    js = tmp_path / "bench.json"
    res = _cli(plugin_env, "bench", "--backend", "dense", "--sizes", "6", "--no-compile-time",
               "--json", str(js))  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    recs = json.loads(js.read_text())
    assert {r["backend"] for r in recs} == {"dense"}
    assert all(r.get("median_us", 0) > 0 for r in recs), recs


@pytest.mark.parametrize("mode", ["pipe", "tty80"])
def test_list_in_80_columns_keeps_the_plugins_names_whole(plugin_env, mode):
    """`list` with a plug-in engine and a broken one (its import error, a long sentence with a
    library's file name, in the install / why column): every name and every word of the error
    whole, in a pipe and in an 80-column terminal."""
    from tty_helpers import broken_names, piped_cli, too_wide, tty_cli

    run = piped_cli if mode == "pipe" else tty_cli
    rc, out = run("list", env=plugin_env)
    assert rc == 0, out
    assert "…" not in out and too_wide(out, 80) == [], out
    names = {"dense", "broken", "denoc-bench-dense-engine", "libdense_native.so"}
    assert broken_names(out, names) == [], out
