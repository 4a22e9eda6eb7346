"""A third-party engine joins the native loop through the registry: a stepper declared under the
entry-point group ``denoc_bench.steppers`` (backends/registry.py), found by the native loop as
its plant is found by the shared loop; its ``[native.ENGINE]`` keys come from its class data.

The plug-in (tests/data/twin_engine) is MuJoCo under the name ``twin``, installed as a
distribution on sys.path, so that its runs have an independent reference: the built-in
``mujoco-native``.
"""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import require_label

from scenarios import load_scenario, run_scenario

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "tests" / "data" / "twin_engine"


@pytest.fixture
def twin(tmp_path, monkeypatch):
    """The plug-in's package and a dist-info with its pyproject's entry points on sys.path."""
    require_label("mujoco-native")
    site = tmp_path / "site"
    shutil.copytree(SRC / "twin_engine", site / "twin_engine")
    meta = tomllib.loads((SRC / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    info = site / "denoc_bench_twin_engine-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {meta['name']}\nVersion: {meta['version']}\n"
    )
    lines = []
    for group, eps in meta["entry-points"].items():
        lines.append(f"[{group}]")
        lines += [f"{k} = {v}" for k, v in eps.items()]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n")
    monkeypatch.syspath_prepend(str(site))
    import backends.registry as reg

    def clear():
        for f in (reg._plugins, reg._plugin_class, reg._stepper_entry_points, reg.stepper_class):
            f.cache_clear()

    clear()
    yield
    clear()


def test_a_plugin_stepper_gets_a_native_label_and_runs_as_its_engine(twin):
    from scenarios.loops import all_labels

    assert "twin-native" in all_labels()
    sc = load_scenario("rp-stiffness", {"duration": 0.4})  # past the contact onset (0.361 s)
    plug = run_scenario(sc, "twin-native")
    ref = run_scenario(sc, "mujoco-native")
    assert plug.status == "ok", plug.reason
    assert plug.stats["contact_events"] >= 1
    # the same engine stepping the same model: the Python driver of the plug-in against the
    # compiled driver of the built-in (equal to 1e-8: tests/test_scenarios/test_native_lean.py)
    diff = np.max(np.abs(plug.trajectory.to_numpy() - ref.trajectory.to_numpy()))
    assert diff <= 1e-8, diff


def test_a_plugin_steppers_settings_are_its_class_data(twin):
    from scenarios.errors import ScenarioError

    sc = load_scenario("rp-stiffness", {"native": {"twin": {"integrator": "RK4", "dt": 2e-4}}})
    s = sc.native.of("twin")
    assert (s.integrator, s.dt) == ("RK4", 2e-4)
    assert sc.native.of("mujoco").integrator == "implicitfast"  # the other engine's default
    with pytest.raises(ScenarioError, match=r"native\.twin\.integrator"):
        load_scenario("rp-stiffness", {"native": {"twin": {"integrator": "leapfrog"}}})
    with pytest.raises(ScenarioError, match=r"native\.twin.*substeps"):
        load_scenario("rp-stiffness", {"native": {"twin": {"substeps": 2}}})


def test_a_stepper_entry_point_that_is_no_stepper_is_a_run_error_naming_it(twin):
    sc = load_scenario("rp-stiffness", {"duration": 0.01})
    r = run_scenario(sc, "twin_bad-native")
    assert r.status == "error"
    assert "twin_engine.stepper:NotAStepper" in r.reason and "Stepper" in r.reason
