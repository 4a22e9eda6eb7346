"""Every registered engine against DeNOC: M, h, g, J, ee pose and forward dynamics.

The reference is an independent implementation (DeNOC's O(n) recursions in denoc/kernels);
the engines are Pinocchio (CRBA/RNEA/ABA), MuJoCo (CRB/RNE/LDL), PyBullet (Featherstone) and
Drake (MultibodyPlant: CalcMassMatrix, CalcBiasTerm, articulated-body forward dynamics), each
built from the same RobotModel by its adapter.  Robots: the paper's RP and KUKA KR5 Arc,
the UR5 and the Panda from example-robot-data URDFs, and 12 seeded random robots of 2 to 30
joints with revolute and prismatic joints, armature and damping, each at 50 random states.
The tolerances and the comparison are backends/tolerances.py (shared with
``denoc-bench check``).

A registered backend whose engine is missing FAILS here, so that a CI run without an engine
cannot pass silently; set DENOC_ALLOW_MISSING_ENGINES=1 to skip those instead (the skip names
the engine and is shown by ``pytest -ra``).

An engine that cannot model armature or damping (the table :data:`UNMODELLED`, written here
from docs/backends.md, not read from the adapters) is checked on the robot with that feature
set to zero, and ``test_unsupported_feature_is_refused`` checks that it refuses the robot with
it, while every other engine builds it.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest
from conftest import ALLOW_MISSING
from robot_helpers import robot_data_file

import denoc
from backends import BACKENDS, BackendUnavailable, make_plant
from backends.tolerances import QUANTITIES, TOLERANCES, compare, sample_states
from denoc.generate import random_robot
from denoc.model import PRISMATIC, REVOLUTE, RobotModel

N_STATES = 50
ENGINES = [name for name in BACKENDS if name != "denoc"]
#: the robot-file features each engine cannot model and refuses (docs/backends.md,
#: docs/backend-pybullet.md); an engine not named here models all of them
UNMODELLED: dict[str, set[str]] = {"pybullet": {"armature"}}

#: (dof, seed, armature, damping); seeds picked so that every robot has both joint types
#: (checked by test_robot_set_covers_what_it_claims)
RANDOM = [
    (2, 104, True, False),
    (3, 103, False, True),
    (4, 104, True, True),
    (5, 105, False, False),
    (6, 106, True, True),
    (7, 107, False, True),
    (9, 109, True, False),
    (12, 112, False, True),
    (16, 116, True, True),
    (20, 120, False, False),
    (25, 125, True, True),
    (30, 130, False, True),
]


ROBOTS = {
    "rp": lambda: denoc.load_robot("rp").model,
    "kuka_kr5_arc": lambda: denoc.load_robot("kuka_kr5_arc").model,
    "ur5": lambda: (
        denoc.load_robot(robot_data_file("ur_description/urdf/ur5_robot.urdf"), "tool0").model
    ),
    # fingers off the chain, locked at 0 by the loader and merged into the hand
    "panda": lambda: (
        denoc.load_robot(robot_data_file("panda_description/urdf/panda.urdf"), "panda_hand").model
    ),
    **{
        f"random{n}_s{seed}": (
            lambda n=n, seed=seed, a=a, d=d: random_robot(
                n, seed, prismatic_fraction=0.4, armature=a, damping=d
            )
        )
        for n, seed, a, d in RANDOM
    },
}


@cache
def robot_model(name: str) -> RobotModel:
    return ROBOTS[name]()


def _plant_class(backend: str):
    spec = BACKENDS[backend]
    return getattr(importlib.import_module(spec.module), spec.cls)


def _without(model: RobotModel, armature: bool, damping: bool) -> RobotModel:
    joints = tuple(
        dataclasses.replace(
            j,
            armature=0.0 if armature else j.armature,
            damping=0.0 if damping else j.damping,
        )
        for j in model.joints
    )
    return dataclasses.replace(model, joints=joints)


def _has(model: RobotModel, feature: str) -> bool:
    return any(getattr(j, feature) != 0.0 for j in model.joints)


def _engine_or_fail(backend: str):
    """The plant class; a missing engine fails (or skips under DENOC_ALLOW_MISSING_ENGINES=1)."""
    try:
        make_plant(backend, robot_model("rp"))  # raises BackendUnavailable without the engine
    except BackendUnavailable as exc:
        if ALLOW_MISSING:
            pytest.skip(f"DENOC_ALLOW_MISSING_ENGINES=1: {exc}")
        pytest.fail(f"{exc} (set DENOC_ALLOW_MISSING_ENGINES=1 to skip missing engines)")
    return _plant_class(backend)


@cache
def _records(robot: str, backend: str) -> tuple[list[dict], RobotModel]:
    """Build the plants once per (robot, backend) and compare over the sample."""
    model = robot_model(robot)
    lacks = UNMODELLED.get(backend, set())
    model = _without(model, "armature" in lacks, "damping" in lacks)
    ref = make_plant("denoc", model)
    plant = make_plant(backend, model)
    states = sample_states(model, N_STATES, seed=sum(map(ord, robot)))
    return compare(plant, ref, states), model


@pytest.mark.parametrize("backend", ENGINES)
@pytest.mark.parametrize("robot", list(ROBOTS))
def test_engine_agrees_with_denoc(robot, backend):
    _engine_or_fail(backend)
    records, _ = _records(robot, backend)
    assert [r["quantity"] for r in records] == list(QUANTITIES)
    bad = [
        f"{r['quantity']}: max_abs {r['max_abs']:.3e}, max_rel {r['max_rel']:.3e} > "
        f"rtol {r['tolerance']:g} (scale {r['scale']:.3e})"
        for r in records
        if not r["passed"]
    ]
    assert not bad, f"{backend} on {robot}: " + "; ".join(bad)


@pytest.mark.parametrize("backend", ENGINES)
def test_unsupported_feature_is_refused(backend):
    """A backend that cannot model armature/damping refuses such a robot rather than
    silently dropping it."""
    _engine_or_fail(backend)
    model = robot_model("random16_s116")  # armature and damping on every joint
    assert _has(model, "armature") and _has(model, "damping")
    lacks = UNMODELLED.get(backend, set())
    if not lacks:
        make_plant(backend, model)  # builds
        return
    with pytest.raises(ValueError, match="|".join(sorted(lacks))):
        make_plant(backend, model)
    # and without those features it builds
    make_plant(backend, _without(model, "armature" in lacks, "damping" in lacks))


def test_every_engine_has_tolerances():
    for backend in ENGINES:
        assert set(TOLERANCES[backend]) == set(QUANTITIES), backend


def test_robot_set_covers_what_it_claims():
    """The sample is what the docstring says: both joint types, armature and damping."""
    rnd = [robot_model(f"random{n}_s{s}") for n, s, _, _ in RANDOM]
    for m in rnd:
        types = {j.type for j in m.joints}
        assert types == {REVOLUTE, PRISMATIC}, m.name
    assert sum(_has(m, "armature") for m in rnd) >= 4
    assert sum(_has(m, "damping") for m in rnd) >= 4
    assert {m.dof for m in rnd} >= {2, 30}
    assert robot_model("ur5").dof == 6 and robot_model("panda").dof == 7


def test_comparison_detects_a_modelling_error():
    """The comparison is sensitive: a 1e-6 relative change of one link mass fails every
    dynamics quantity, for every engine."""
    model = robot_model("kuka_kr5_arc")
    links = list(model.links)
    links[2] = dataclasses.replace(links[2], mass=links[2].mass * (1 + 1e-6))
    wrong = dataclasses.replace(model, links=tuple(links))
    states = sample_states(model, 10, seed=1)
    ref = make_plant("denoc", wrong)
    for backend in ENGINES:
        _engine_or_fail(backend)
        recs = {r["quantity"]: r for r in compare(make_plant(backend, model), ref, states)}
        for q in ("mass_matrix", "bias_forces", "gravity_torques", "forward_dynamics"):
            assert not recs[q]["passed"], (backend, q)
        for q in ("jacobian", "ee_pose"):  # kinematics does not see the mass
            assert recs[q]["passed"], (backend, q)


# -- denoc-bench check ---------------------------------------------------------------------------
_MAIN = "import sys; from reports.cli import main; sys.exit(main(sys.argv[1:]))"


def _cli(*args: str, tmp_path) -> subprocess.CompletedProcess:
    return subprocess.run(
        # the installed entry point, reports.cli:main (``python -m reports.cli`` would load
        # cli.py twice, as __main__ and as reports.cli, with two UserError classes)
        [sys.executable, "-c", _MAIN, "check", *args],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )


@pytest.mark.slow  # the CLI in a subprocess
def test_check_cli_writes_records(tmp_path):
    out = tmp_path / "rp.json"
    p = _cli("rp", "--states", "10", "--json", str(out), tmp_path=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "PASS" in p.stdout and "Traceback" not in p.stderr
    records = json.loads(out.read_text())
    available = {r["backend"] for r in records}
    assert available <= set(ENGINES) and available
    assert {r["quantity"] for r in records} == set(QUANTITIES)
    for r in records:
        assert {"backend", "quantity", "max_abs", "max_rel", "tolerance", "passed"} <= set(r)
        assert r["passed"] is True and r["max_rel"] <= r["tolerance"]


def test_check_cli_skips_an_engine_that_cannot_take_the_robot(tmp_path, capsys):
    """The RP with armature: by default an engine without armature is skipped with a note;
    asked for by name, its refusal is a one-line error (exit 2)."""
    from reports.cli.main import main

    text = (Path(denoc.__file__).parent / "robots" / "rp.toml").read_text(encoding="utf-8")
    text = text.replace('type = "revolute"', 'type = "revolute"\narmature = 0.01', 1)
    robot = tmp_path / "rp_armature.toml"
    robot.write_text(text, encoding="utf-8")
    assert _has(denoc.load_robot(robot).model, "armature")
    assert main(["check", str(robot), "--states", "5"]) == 0
    out = capsys.readouterr().out
    for backend in ENGINES:
        if "armature" in UNMODELLED.get(backend, set()):
            assert f"skipped backend '{backend}'" in out
            assert main(["check", str(robot), "--backend", backend]) == 2
            assert "armature" in capsys.readouterr().err
        else:
            assert f"skipped backend '{backend}'" not in out
    # never a bare PASS over an engine that was not compared (issue 13, item 8)
    refused = [b for b in ENGINES if "armature" in UNMODELLED.get(b, set())]
    if refused:
        assert "PASS: all" not in out
        assert f"NOT CHECKED: {', '.join(refused)}" in out


@pytest.mark.slow  # the CLI in a subprocess
def test_check_cli_bad_file_exits_2(tmp_path):
    """A user mistake in a real process: one message, exit 2, no traceback."""
    (tmp_path / "bad.toml").write_text('name = "bad"\ngravity = [0, 0]\n', encoding="utf-8")
    p = _cli("bad.toml", tmp_path=tmp_path)
    assert p.returncode == 2, p.stdout + p.stderr
    assert "Traceback" not in p.stderr
    assert "bad.toml" in p.stderr and "gravity" in p.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("missing.urdf",), "no such file"),
        (("not_a_robot",), "not a built-in robot"),
        (("rp", "--backend", "nope"), "unknown backend"),
        (("rp", "--backend", "denoc"), "reference"),
        (("rp", "--states", "0"), "--states"),
        (("rp", "--ee-link", "tool0"), "ee_link"),
    ],
)
def test_check_cli_bad_input_exits_2(tmp_path, monkeypatch, capsys, args, message):
    """In-process (each subprocess pays the import of every engine): exit 2 and one line."""
    from reports.cli.main import main

    monkeypatch.chdir(tmp_path)
    assert main(["check", *args]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.startswith("denoc-bench check: error:")
