"""Pinned installs (issue 19): constraints.txt pins every dependency the project names, the
environment the suite runs in was installed through it, and a report says whether the engines
it ran match the pins.  The expectations come from pyproject.toml and from the installed
distributions' own metadata, not from reports/verdict/pins.py."""

from __future__ import annotations

import re
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

from reports.verdict.pins import PINS_FILE, pin_mismatches, pin_notes, read_pins

ROOT = Path(__file__).resolve().parents[2]


def _name(req: str) -> str:
    """The distribution name of a requirement string such as ``pin>=3.0`` or ``x[y]>=1``."""
    return re.match(r"[A-Za-z0-9][A-Za-z0-9._-]*", req).group(0)


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def test_the_pins_file_is_the_source_trees():
    assert PINS_FILE == ROOT / "constraints.txt"
    assert PINS_FILE.is_file()


def test_every_direct_and_engine_dependency_is_pinned_exactly():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    reqs = list(project["dependencies"])
    for extra in project["optional-dependencies"].values():
        reqs += [r for r in extra if not r.startswith("denoc-bench")]
    text = PINS_FILE.read_text(encoding="utf-8")
    pinned = {
        _norm(m.group(1)): m.group(2)
        for m in re.finditer(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+)$", text, re.M)
    }
    missing = sorted(n for n in {_name(r) for r in reqs} if _norm(n) not in pinned)
    assert not missing, f"constraints.txt lacks a == pin for {missing}"
    # the engines, by the names their distributions carry
    for dist in ("mujoco", "pin", "pybullet", "drake", "numba", "numpy", "scipy"):
        assert _norm(dist) in pinned, dist


def test_the_installed_environment_matches_the_pins():
    # make test installs through constraints.txt: a drifted environment (a hand-installed
    # newer engine) is caught here rather than as a moved native deviation in the gate
    pins = read_pins()
    drift = []
    for dist in metadata.distributions():
        name = dist.metadata["Name"]
        if name and _norm(name) in pins and dist.version != pins[_norm(name)]:
            drift.append((name, dist.version, pins[_norm(name)]))
    assert not drift, f"installed versions differ from constraints.txt: {drift}"


def test_read_pins_folds_names_and_ignores_comments(tmp_path):
    p = tmp_path / "c.txt"
    p.write_text(
        "# a comment\nPyYAML==6.0.1\ntomli_w==1.2.0  # trailing\nnumpy>=2\n\nMuJoCo==4.1.0\n",
        encoding="utf-8",
    )
    assert read_pins(p) == {"pyyaml": "6.0.1", "tomli-w": "1.2.0", "mujoco": "4.1.0"}
    assert read_pins(tmp_path / "absent.txt") == {}


def test_mismatches_name_installed_and_pinned():
    pins = {"mujoco": "4.1.0", "pin": "4.1.0"}
    assert pin_mismatches({"mujoco": "4.2.0", "pin": "4.1.0", "other": "1"}, pins) == [
        ("mujoco", "4.2.0", "4.1.0")
    ]


@pytest.mark.parametrize(
    ("versions", "says"),
    [
        ({"mujoco": "4.1.0", "pinocchio": "4.1.0", "denoc": "0.1.0"}, "match the pins"),
        ({"mujoco": "9.9.9", "denoc": "0.1.0"}, "mujoco 9.9.9 installed, 4.1.0 pinned"),
    ],
)
def test_pin_notes(tmp_path, versions, says):
    p = tmp_path / "constraints.txt"
    p.write_text("mujoco==4.1.0\npin==4.1.0\n", encoding="utf-8")
    text = pin_notes(versions, p)
    assert says in text
    assert "Not pinned" not in text  # denoc is this project, never pinned
    assert "No pinned versions" in pin_notes(versions, tmp_path / "none.txt")
