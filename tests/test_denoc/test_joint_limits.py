"""Joint limits: the URDF's ``<limit>`` and a TOML robot's ``limits`` on the model (the run's
warning when it leaves them: tests/test_scenarios/test_limit_warnings.py).

* Every chain joint of the UR5, the Panda and the Kinova of example-robot-data carries the
  position, velocity and effort limits its URDF declares, read back here with the standard
  library's XML parser (not the loader's); a continuous joint has no position limits.
* A TOML robot declares them as an optional ``limits`` table; bad values name the field.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest
from robot_helpers import ONE_JOINT_TOML, robot_data_file

import denoc
from denoc.errors import RobotFileError

URDFS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
}


def _xml_limits(path: str) -> dict[str, tuple[str, dict[str, float]]]:
    """joint name -> (type, its <limit> attributes as floats), by ElementTree."""
    out = {}
    for j in ET.parse(path).getroot().findall("joint"):  # not the <transmission> ones
        lim = j.find("limit")
        attrs = {k: float(v) for k, v in (lim.attrib.items() if lim is not None else ())}
        out[j.get("name")] = (j.get("type"), attrs)
    return out


@pytest.mark.parametrize("name", list(URDFS))
def test_urdf_limits_are_on_the_model(name):
    suffix, ee = URDFS[name]
    path = robot_data_file(suffix)
    xml = _xml_limits(path)
    model = denoc.load_robot(path, ee).model
    assert model.dof >= 6
    for j in model.joints:
        jtype, attrs = xml[j.name]
        lim = j.limits
        if jtype == "continuous":
            assert lim.lower is None and lim.upper is None
        else:
            assert (lim.lower, lim.upper) == (attrs["lower"], attrs["upper"])
        for key in ("velocity", "effort"):
            declared = attrs.get(key, 0.0)
            assert getattr(lim, key) == (declared if declared > 0 else None), (j.name, key)


def test_panda_joint4_range_is_the_declared_one():
    # the example: panda_joint4 lives in [-3.0718, -0.0698], so the zero pose is outside
    path = robot_data_file(URDFS["panda"][0])
    j4 = {j.name: j for j in denoc.load_robot(path, "panda_hand").model.joints}["panda_joint4"]
    assert (j4.limits.lower, j4.limits.upper) == (-3.0718, -0.0698)


#: a 1-dof arm (0.5 m, 1 kg), ``{limits}`` its joint's limits line (tests/robot_helpers.py)
ONE_JOINT = ONE_JOINT_TOML


def test_toml_limits_are_optional_and_read(tmp_path):
    p = tmp_path / "one.toml"
    p.write_text(ONE_JOINT.format(limits=""))
    lim = denoc.load_robot(str(p)).model.joints[0].limits
    assert (lim.lower, lim.upper, lim.velocity, lim.effort) == (None, None, None, None)
    p.write_text(
        ONE_JOINT.format(limits="limits = { lower = -1.0, upper = 0.5, velocity = 2, effort = 9 }")
    )
    lim = denoc.load_robot(str(p)).model.joints[0].limits
    assert (lim.lower, lim.upper, lim.velocity, lim.effort) == (-1.0, 0.5, 2.0, 9.0)


BAD_TOML = [
    ("limits = { lower = 1.0, upper = -1.0 }", "joint 'hinge'.limits", "above upper"),
    ("limits = { lower = 1.0 }", "joint 'hinge'.limits", "both lower and upper"),
    ("limits = { velocity = 0.0 }", "joint 'hinge'.limits.velocity", "> 0"),
    ("limits = { effort = -3.0 }", "joint 'hinge'.limits.effort", "> 0"),
    ("limits = { lower = -1.0, uper = 1.0 }", "joint 'hinge'.limits", "unknown field"),
    ("limits = { lower = nan, upper = 1.0 }", "joint 'hinge'.limits.lower", "finite"),
    ("limits = 3", "joint 'hinge'.limits", "must be a table"),
]


@pytest.mark.parametrize("body,field,words", BAD_TOML, ids=[b[2] for b in BAD_TOML])
def test_toml_limits_bad_values_name_the_field(tmp_path, body, field, words):
    p = tmp_path / "one.toml"
    p.write_text(ONE_JOINT.format(limits=body))
    with pytest.raises(RobotFileError) as exc:
        denoc.load_robot(str(p))
    assert exc.value.field == field and words in exc.value.problem, str(exc.value)
