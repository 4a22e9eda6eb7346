"""Engines and loops are two axes: the engine registry, the loop registry, backend labels and
``resolve_backends`` (run, matrix, check and bench all take their ``--backend`` through it)."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from cli_helpers import ROOT

from backends import BACKENDS, available_engines, make_plant
from scenarios.loops import (
    LOOPS,
    Backend,
    BackendError,
    LoopSpec,
    all_labels,
    engine_loops,
    parse_label,
    resolve_backends,
)


def test_the_registry_holds_engines_only():
    assert list(BACKENDS) == ["denoc", "pinocchio", "mujoco", "pybullet", "drake"]
    with pytest.raises(KeyError, match="unknown engine 'denoc-compiled'"):
        make_plant("denoc-compiled", None)


def test_labels_are_engine_for_shared_and_engine_loop_otherwise():
    labels = all_labels()
    assert labels["pinocchio"] == Backend("pinocchio", "pinocchio", "shared")
    assert labels["denoc-compiled"] == Backend("denoc-compiled", "denoc", "compiled")
    assert "pinocchio-compiled" not in labels  # the compiled loop runs on denoc only
    assert engine_loops()["denoc"] == ["shared", "compiled"]
    assert engine_loops()["mujoco"] == ["shared", "native"]  # each engine steps itself too
    assert labels["pybullet-native"] == Backend("pybullet-native", "pybullet", "native")
    assert parse_label("nope") is None


def test_resolve_for_runs_and_for_dynamics():
    run = [b.label for b in resolve_backends(purpose="run")]
    native = {f"{e}-native" for e in ("mujoco", "pybullet", "drake") if e in available_engines()}
    assert set(run) == set(available_engines()) | {"denoc-compiled"} | native
    dyn = [b.label for b in resolve_backends(purpose="dynamics")]
    assert dyn == available_engines()
    assert resolve_backends(["denoc-compiled", "denoc", "denoc-compiled"]) == [
        Backend("denoc-compiled", "denoc", "compiled"),
        Backend("denoc", "denoc", "shared"),
    ]
    with pytest.raises(BackendError, match="not an engine.*compiled loop.*denoc-bench matrix"):
        resolve_backends(["denoc-compiled"], purpose="dynamics")
    with pytest.raises(BackendError, match="unknown backend 'nope'; known: .*denoc-compiled"):
        resolve_backends(["nope"])


def test_a_missing_engine_names_the_extra(monkeypatch):
    import backends.registry as reg

    spec = reg.EngineSpec("fakeeng", "x", "Y", "no_such_module_xyz", "fakeeng")
    monkeypatch.setitem(reg.BACKENDS, "fakeeng", spec)
    with pytest.raises(BackendError, match=r"pip install 'denoc-bench\[fakeeng\]'"):
        resolve_backends(["fakeeng"])
    assert "fakeeng" not in [b.label for b in resolve_backends()]


def test_a_new_loop_is_one_more_spec(monkeypatch):
    """The loop registry is data: a loop registered here gets labels, resolution and dispatch."""
    spec = LoopSpec("native", "engines stepping themselves", "x:y", engines=("mujoco",))
    monkeypatch.setitem(LOOPS, "native", spec)
    assert all_labels()["mujoco-native"] == Backend("mujoco-native", "mujoco", "native")
    assert "mujoco-native" not in [b.label for b in resolve_backends(purpose="dynamics")]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["check", "rp", "--backend", "denoc-compiled"], "not an engine"),
        (["bench", "--backend", "denoc-compiled", "--sizes", "6"], "not an engine"),
        (["run", "rp-stiffness", "--backend", "nosuch"], "unknown backend 'nosuch'"),
        (["matrix", "--backend", "nosuch"], "unknown backend 'nosuch'"),
    ],
)
def test_every_command_resolves_the_same_way(args, needle, tmp_path, monkeypatch, capsys):
    from reports.cli.main import main

    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow  # the CLI in a subprocess
def test_list_shows_the_loops_of_each_engine(tmp_path):
    import json

    out = tmp_path / "l.json"
    res = subprocess.run(
        [sys.executable, "-m", "reports.cli", "list", "--json", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    by = {b["name"]: b for b in json.loads(out.read_text())["backends"]}
    assert by["denoc"]["labels"] == ["denoc", "denoc-compiled"]
    assert by["pybullet"]["loops"] == ["shared", "native"]
    assert "compiled" in res.stdout and "shared" in res.stdout


def test_no_module_outside_the_loops_special_cases_a_backend_label():
    """'denoc-compiled' (or a test of a label's loop by its name) appears only in the loops'
    own packages (scenarios/loops, scenarios/compiled); elsewhere a loop is a property."""
    pattern = re.compile(r"""["']denoc-compiled["']|\.loop\s*==\s*["']compiled["']""")
    offenders = []
    for pkg in ("backends", "reports", "scenarios"):
        for p in (ROOT / pkg).rglob("*.py"):
            rel = p.relative_to(ROOT).as_posix()
            if rel.startswith(("scenarios/loops/", "scenarios/compiled/")):
                continue
            for k, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
                if pattern.search(line):
                    offenders.append(f"{rel}:{k}: {line.strip()}")
    assert not offenders, "\n".join(offenders)
