"""URDF import (denoc/urdf_loader.py, denoc/urdf_tree.py): every kind of bad file gives a
RobotFileError naming the file, the joint or link and the problem, and nothing is printed."""

from __future__ import annotations

import numpy as np
import pytest
from urdf_helpers import joint as _joint
from urdf_helpers import link as _link
from urdf_helpers import write_urdf as _write

import denoc
from denoc.errors import RobotFileError
from denoc.urdf_loader import load_urdf

# -- bad input -------------------------------------------------------------------------------

_GOOD_LINKS = (_link("base"), _link("l1", 1.0), _link("l2", 1.0))


def _two_link(j2_type="revolute", j2_extra="", **kw) -> tuple[str, ...]:
    return (
        *_GOOD_LINKS,
        _joint("j1", "revolute", "base", "l1"),
        _joint("j2", j2_type, "l1", "l2", **kw, extra=j2_extra),
    )


BAD = {
    "several leaves": (
        (
            *_GOOD_LINKS,
            _link("l3", 1.0),
            _joint("j1", "revolute", "base", "l1"),
            _joint("j2", "revolute", "l1", "l2"),
            _joint("j3", "revolute", "l1", "l3"),
        ),
        {},
        ["ee_link", "several leaf links", "'l2'", "'l3'"],
    ),
    "no such ee link": (
        _two_link(),
        {"ee_link": "gripper"},
        ["ee_link", "'gripper'", "'l2'", "'base'", "'l1'"],
    ),
    "ee is the root": (_two_link(), {"ee_link": "base"}, ["no movable joint", "'base'"]),
    "zero mass moving link": (
        (
            _link("base"),
            _link("l1"),
            _link("l2", 1.0),
            _joint("j1", "revolute", "base", "l1"),
            _joint("j2", "revolute", "l1", "l2"),
        ),
        {},
        ["link 'l1'.mass", "joint 'j1'", "positive"],
    ),
    "negative mass": (
        (
            _link("base"),
            _link("l1", -2.0),
            _link("l2", 1.0),
            _joint("j1", "revolute", "base", "l1"),
            _joint("j2", "revolute", "l1", "l2"),
        ),
        {},
        ["link 'l1'.mass", "-2.0"],
    ),
    "bad inertia": (
        (
            _link("base"),
            _link("l1", 1.0, inertia=np.diag([0.01, 0.01, 0.05])),
            _link("l2", 1.0),
            _joint("j1", "revolute", "base", "l1"),
            _joint("j2", "revolute", "l1", "l2"),
        ),
        {},
        ["link 'l1'.inertia", "triangle"],
    ),
    "nan origin": (_two_link(xyz=(float("nan"), 0, 0)), {}, ["joint 'j2'.origin", "finite"]),
    "inf axis": (_two_link(axis=(0, float("inf"), 0)), {}, ["joint 'j2'.axis", "finite"]),
    "zero axis": (_two_link(axis=(0, 0, 0)), {}, ["joint 'j2'.axis", "zero"]),
    "nan mass": (
        (
            _link("base"),
            _link("l1", float("nan")),
            _link("l2", 1.0),
            _joint("j1", "revolute", "base", "l1"),
            _joint("j2", "revolute", "l1", "l2"),
        ),
        {},
        ["link 'l1'.mass", "finite"],
    ),
    "bad damping": (
        _two_link(j2_extra='<dynamics damping="-1"/>'),
        {},
        ["joint 'j2'.dynamics.damping", "-1"],
    ),
    "unknown joint type": (_two_link("hinge"), {}, ["joint 'j2'", "'hinge'"]),
    "floating on chain": (_two_link("floating"), {}, ["joint 'j2'", "floating", "not supported"]),
    "planar on chain": (_two_link("planar"), {}, ["joint 'j2'", "planar", "not supported"]),
    "mimic on chain": (
        _two_link(j2_extra='<mimic joint="j1"/>'),
        {},
        ["joint 'j2'", "mimics", "'j1'"],
    ),
    "unknown parent": (
        (
            *_GOOD_LINKS,
            _joint("j1", "revolute", "base", "l1"),
            _joint("j2", "revolute", "lX", "l2"),
        ),
        {},
        ["joint 'j2'.parent", "'lX'"],
    ),
    "two parents": (
        (
            *_GOOD_LINKS,
            _joint("j1", "revolute", "base", "l1"),
            _joint("j2", "revolute", "l1", "l2"),
            _joint("j3", "revolute", "base", "l2"),
        ),
        {},
        ["link 'l2'", "'j2'", "'j3'", "tree"],
    ),
    "duplicate link": ((*_two_link(), _link("l1", 2.0)), {}, ["link 'l1'", "twice"]),
    "disconnected": ((*_two_link(), _link("island", 1.0)), {}, ["several roots", "'island'"]),
    "lock unknown joint": (_two_link(), {"locked_joints": {"jX": 0.1}}, ["locked_joints['jX']"]),
    "lock chain joint": (
        _two_link(),
        {"locked_joints": {"j1": 0.1}},
        ["locked_joints['j1']", "on the chain"],
    ),
    "lock value nan": (
        (*_two_link(), _link("f", 0.1), _joint("fj", "prismatic", "l1", "f")),
        {"ee_link": "l2", "locked_joints": {"fj": float("nan")}},
        ["locked_joints['fj']", "finite"],
    ),
    "off-chain mimic of a chain joint": (
        (
            *_two_link(),
            _link("f", 0.1),
            _joint("fj", "prismatic", "l1", "f", extra='<mimic joint="j2"/>'),
        ),
        {"ee_link": "l2"},
        ["joint 'fj'.mimic", "'j2'"],
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_urdf_raises_clear_error(case, tmp_path, capfd):
    parts, kwargs, expected = BAD[case]
    p = _write(tmp_path, "bad", *parts)
    with pytest.raises(RobotFileError) as err:
        denoc.load_robot(p, **kwargs)
    msg = str(err.value)
    assert msg.startswith(str(p)), msg
    for piece in expected:
        assert piece in msg, f"{piece!r} not in {msg!r}"
    assert capfd.readouterr() == ("", "")


def test_malformed_xml(tmp_path, capfd):
    p = tmp_path / "broken.urdf"
    p.write_text('<robot name="x"><link name="a"></robot>')
    with pytest.raises(RobotFileError, match=r"broken\.urdf: xml: malformed XML: .*mismatch"):
        load_urdf(p)
    assert capfd.readouterr() == ("", "")  # yourdfpy's own error log is captured


def test_not_a_urdf(tmp_path):
    p = tmp_path / "nolink.urdf"
    p.write_text('<robot name="x"><joint name="j" type="fixed"><child link="a"/></joint></robot>')
    with pytest.raises(RobotFileError, match=r"nolink\.urdf: urdf: not a readable URDF"):
        load_urdf(p)


def test_missing_file(tmp_path):
    with pytest.raises(RobotFileError, match=r"nowhere\.urdf: file: no such file"):
        denoc.load_robot(tmp_path / "nowhere.urdf")
