"""Robot files: the built-in KUKA data against the paper's tables, and every kind of bad input.

KUKA KR5 Arc: Table 3 (DH) and Table 4 (mass centres and inertias in BASE axes, at the pose
where every DH joint value is zero) are copied below from /work/shared/paper/NOTES.md, the
independent source; the robot file stores the same numbers and the loader converts them into
link frames.  The tests undo that conversion with the test's own DH forward kinematics.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import installed_cli
from conftest import fk

import denoc
from denoc import RobotFileError

# -- KUKA KR5 Arc, Udai & Saha 2018 Tables 3-4 (via NOTES.md) ------------------------------------
KUKA_DH = [  # (b m, a m, alpha rad); theta is the joint variable, 0 at the table's pose
    (0.4, 0.18, math.pi / 2),
    (0.0, 0.6, 0.0),
    (0.0, 0.12, math.pi / 2),
    (0.62, 0.0, math.pi / 2),
    (0.0, 0.0, -math.pi / 2),
    (0.115, 0.0, 0.0),
]
KUKA_MASS = [26.980, 15.920, 25.852, 4.088, 1.615, 0.016]
KUKA_COM_BASE = [
    (0.089, 0.006, 0.323),
    (0.447, -0.174, 0.389),
    (0.868, -0.008, 0.356),
    (0.899, 0.008, -0.110),
    (0.9, 0.010, -0.252),
    (0.9, 0.0, -0.330),
]
KUKA_INERTIA_BASE = [
    [[0.322, -0.018, -0.145], [-0.018, 0.467, -0.014], [-0.145, -0.014, 0.478]],
    [[0.541, 0, -0.005], [0, 0.552, 0.017], [-0.005, 0.017, 0.044]],
    [[0.775, -0.009, 0.025], [-0.009, 0.750, 0.007], [0.025, 0.007, 0.208]],
    [[0.010, 0.002, 0], [0.002, 0.020, 0], [0, 0, 0.024]],
    np.diag([0.002, 0.004, 0.004]),
    # The paper prints zero; denoc-bench's documented choice is 1e-5 kg m^2 per axis.
    np.diag([1e-5, 1e-5, 1e-5]),
]


def _dh_step(b: float, theta: float, a: float, alpha: float) -> np.ndarray:
    """RotZ(theta) TransZ(b) TransX(a) RotX(alpha), written out (Saha 2014 convention)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, b],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _dh_frames(theta) -> list[np.ndarray]:
    """DH frames 1..7 (frame 1 = base) of the KUKA at joint angles ``theta``."""
    T = [np.eye(4)]
    for (b, a, alpha), th in zip(KUKA_DH, theta, strict=True):
        T.append(T[-1] @ _dh_step(b, th, a, alpha))
    return T


@pytest.fixture(scope="module")
def kuka():
    return denoc.load_robot("kuka_kr5_arc")


def test_kuka_masses_and_joint_origins(kuka):
    assert [lk.mass for lk in kuka.model.links] == KUKA_MASS
    # frame 7 (the flange) at all-zero DH angles, NOTES.md: (0.9, 0, -0.335)
    np.testing.assert_allclose(_dh_frames([0.0] * 6)[6][:3, 3], [0.9, 0.0, -0.335], atol=1e-12)
    # denoc's link frame i sits on joint axis i: its origin is on the z axis of DH frame i
    rng = np.random.default_rng(1)
    for _ in range(5):
        th = rng.uniform(-np.pi, np.pi, size=6)
        dh = _dh_frames(th)
        frames = kuka.link_frames(th)
        for i in range(6):
            rel = np.linalg.solve(dh[i], np.append(frames[i][:3, 3], 1.0))[:3]
            assert np.hypot(rel[0], rel[1]) <= 1e-12, f"link {i + 1} origin off joint axis"
        np.testing.assert_allclose(kuka.ee_pose(th)[:3, 3], dh[6][:3, 3], atol=1e-12)


def test_kuka_mass_centres_back_in_base_equal_table4(kuka):
    k = fk(kuka.model, np.zeros(6))
    np.testing.assert_allclose(k.c, np.array(KUKA_COM_BASE), rtol=0, atol=1e-12)


def test_kuka_inertias_rotate_back_to_table4(kuka):
    """I_base = R I_link R^T with R the link frame at the table's pose."""
    k = fk(kuka.model, np.zeros(6))
    for i, link in enumerate(kuka.model.links):
        I_base = k.R[i] @ link.inertia @ k.R[i].T
        np.testing.assert_allclose(I_base, KUKA_INERTIA_BASE[i], rtol=0, atol=1e-12)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = 0.0 if ab @ ab == 0.0 else float(np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def test_kuka_mass_centres_lie_on_their_links(kuka):
    """Each mass centre is near the segment from DH origin O_i to O_{i+1} of its link.

    0.2 m is a plausibility bound a third of the arm's reach: link 2 (the upper arm) carries
    its mass 0.174 m to the side of the DH line, like the real KR5's offset upper arm; every
    other mass centre is within 0.1 m.  A frame mix-up in the conversion throws mass centres
    0.3 m or more off their links.
    """
    rng = np.random.default_rng(2)
    for th in [np.zeros(6), *rng.uniform(-np.pi, np.pi, size=(4, 6))]:
        dh = _dh_frames(th)
        c = fk(kuka.model, th).c
        for i in range(6):
            dist = _segment_distance(c[i], dh[i][:3, 3], dh[i + 1][:3, 3])
            assert dist <= (0.2 if i == 1 else 0.1), f"link {i + 1} com {dist:.3f} m off"


@pytest.mark.parametrize("k", range(6))
def test_kuka_mass_centres_move_rigidly(kuka, k):
    """Moving joint k alone leaves inboard mass centres still and rotates outboard ones
    rigidly about axis k (denoc's FK, so this also checks the numba kinematics)."""
    rng = np.random.default_rng(10 + k)
    q = rng.uniform(-np.pi, np.pi, size=6)
    dq = 0.7
    q2 = q.copy()
    q2[k] += dq

    def coms(qq):
        F = kuka.link_frames(qq)
        return np.array([F[i][:3, :3] @ kuka.model.links[i].com + F[i][:3, 3] for i in range(6)])

    F = kuka.link_frames(q)
    o_k, e_k = F[k][:3, 3], F[k][:3, :3] @ kuka.model.joints[k].axis
    K = np.array([[0, -e_k[2], e_k[1]], [e_k[2], 0, -e_k[0]], [-e_k[1], e_k[0], 0]])
    rot = np.eye(3) + math.sin(dq) * K + (1 - math.cos(dq)) * K @ K
    c1, c2 = coms(q), coms(q2)
    for i in range(6):
        want = c1[i] if i < k else o_k + rot @ (c1[i] - o_k)
        np.testing.assert_allclose(c2[i], want, rtol=0, atol=1e-12, err_msg=f"link {i + 1}")


def test_rp_masses_are_the_documented_choice():
    rp = denoc.load_robot("rp")
    # the paper gives no masses; docs/robot-files.md records this project's choice
    assert [lk.mass for lk in rp.model.links] == [0.5, 1.0]
    assert any("m1 = 0.5 kg" in n for n in rp.model.notes)


# -- bad robot files ----------------------------------------------------------------------------
GOOD = """
name = "tiny"
gravity = [0.0, 0.0, -9.81]

[end_effector]
point = [0.1, 0.0, 0.0]

[[joints]]
name = "shoulder"
type = "revolute"
b = 0.1
theta = 0.0
a = 0.3
alpha_deg = 90.0
[joints.link]
name = "upper"
mass = 2.0
com = [-0.15, 0.0, 0.0]
inertia = [0.01, 0.02, 0.02, 0.0, 0.0, 0.0]

[[joints]]
name = "slide"
type = "prismatic"
theta_deg = 0.0
a = 0.0
alpha = 0.0
[joints.link]
name = "rod"
mass = 1.0
com = [0.0, 0.0, -0.2]
inertia = [[0.02, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.001]]
"""


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "robot.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_good_file_loads(tmp_path):
    r = denoc.load_robot(_write(tmp_path, GOOD))
    assert r.dof == 2 and r.model.links[1].mass == 1.0


def _replace(old: str, new: str) -> str:
    assert GOOD.count(old) == 1, old
    return GOOD.replace(old, new)


BAD = {
    "unknown joint type": (
        _replace('type = "prismatic"', 'type = "spherical"'),
        ["joint 'slide'", "type", "unknown joint type", "spherical"],
    ),
    "missing type": (
        _replace('type = "prismatic"\n', ""),
        ["joint 'slide'", "type", "missing"],
    ),
    "missing a": (
        _replace("a = 0.3\n", ""),
        ["joint 'shoulder'", ".a", "missing"],
    ),
    "missing mass": (
        _replace("mass = 2.0\n", ""),
        ["link 'upper'", "mass", "missing"],
    ),
    "missing link table": (
        GOOD.split('[joints.link]\nname = "rod"')[0],
        ["joint 'slide'", "link", "missing"],
    ),
    "zero mass": (
        _replace("mass = 1.0", "mass = 0.0"),
        ["link 'rod'", "mass", "positive"],
    ),
    "negative mass": (
        _replace("mass = 2.0", "mass = -2.0"),
        ["link 'upper'", "mass", "positive"],
    ),
    "non-symmetric inertia": (
        _replace("[0.0, 0.02, 0.0], [0.0, 0.0, 0.001]", "[0.005, 0.02, 0.0], [0.0, 0.0, 0.001]"),
        ["link 'rod'", "inertia", "not symmetric"],
    ),
    "negative inertia": (
        _replace("[0.01, 0.02, 0.02, 0.0", "[-0.01, 0.02, 0.02, 0.0"),
        ["link 'upper'", "inertia", "not positive"],
    ),
    "triangle inequality": (
        _replace("[0.01, 0.02, 0.02, 0.0", "[0.01, 0.01, 0.05, 0.0"),
        ["link 'upper'", "inertia", "triangle inequality"],
    ),
    "com wrong shape": (
        _replace("com = [-0.15, 0.0, 0.0]", "com = [-0.15, 0.0]"),
        ["link 'upper'", "com", "3 numbers"],
    ),
    "inertia wrong shape": (
        _replace(
            "[[0.02, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.001]]", "[[0.02, 0.0], [0.0, 0.02]]"
        ),
        ["link 'rod'", "inertia", "3x3"],
    ),
    "gravity wrong shape": (
        _replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, -9.81]"),
        ["gravity", "3 numbers"],
    ),
    "nan mass": (
        _replace("mass = 2.0", "mass = nan"),
        ["link 'upper'", "mass", "finite"],
    ),
    "inf in inertia": (
        _replace("[0.01, 0.02, 0.02, 0.0", "[0.01, inf, 0.02, 0.0"),
        ["link 'upper'", "inertia", "finite"],
    ),
    "nan DH length": (
        _replace("b = 0.1", "b = nan"),
        ["joint 'shoulder'", ".b", "finite"],
    ),
    "string for a number": (
        _replace("a = 0.3", 'a = "0.3"'),
        ["joint 'shoulder'", ".a", "number"],
    ),
    "negative damping": (
        _replace("alpha_deg = 90.0\n", "alpha_deg = 90.0\ndamping = -1.0\n"),
        ["joint 'shoulder'", "damping", ">= 0"],
    ),
    "unknown field": (
        _replace("b = 0.1", "b = 0.1\nlength = 0.3"),
        ["joint 'shoulder'", "unknown field", "length"],
    ),
    "no joints": (
        'name = "empty"\n',
        ["joints", "missing"],
    ),
    "malformed TOML": (
        _replace("mass = 2.0", "mass = = 2.0"),
        ["TOML", "malformed"],
    ),
    "bad inertia_frame": (
        _replace('name = "tiny"', 'name = "tiny"\ninertia_frame = "world"'),
        ["inertia_frame", "'link' or 'base'"],
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_robot_file(tmp_path, case):
    text, fragments = BAD[case]
    path = _write(tmp_path, text)
    with pytest.raises(RobotFileError) as info:
        denoc.load_robot(path)
    msg = str(info.value)
    assert str(path) in msg, f"message does not name the file: {msg}"
    for frag in fragments:
        assert frag in msg, f"{frag!r} missing from: {msg}"
    assert isinstance(info.value, ValueError)


def test_missing_file_and_unknown_robot(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(RobotFileError, match="cannot read") as info:
        denoc.load_robot(path)
    assert str(path) in str(info.value)
    with pytest.raises(RobotFileError, match="not a built-in robot"):
        denoc.load_robot("no_such_robot")


# -- bad state vectors --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rp():
    return denoc.load_robot("rp")


CALLS = {
    "mass_matrix": lambda r, q, qd, x: r.mass_matrix(q),
    "bias_forces": lambda r, q, qd, x: r.bias_forces(q, qd),
    "gravity_torques": lambda r, q, qd, x: r.gravity_torques(q),
    "forward_dynamics": lambda r, q, qd, x: r.forward_dynamics(q, qd, x),
    "inverse_dynamics": lambda r, q, qd, x: r.inverse_dynamics(q, qd, x),
    "ee_pose": lambda r, q, qd, x: r.ee_pose(q),
    "jacobian": lambda r, q, qd, x: r.jacobian(q),
    "link_frames": lambda r, q, qd, x: r.link_frames(q),
}
# which arguments each call reads, by position: q, qd, third (tau or qdd)
ARGS = {
    "mass_matrix": ["q"],
    "bias_forces": ["q", "qd"],
    "gravity_torques": ["q"],
    "forward_dynamics": ["q", "qd", "tau"],
    "inverse_dynamics": ["q", "qd", "qdd"],
    "ee_pose": ["q"],
    "jacobian": ["q"],
    "link_frames": ["q"],
}
ARG_CASES = [(f, i, a) for f, args in ARGS.items() for i, a in enumerate(args)]


def _args(bad_index: int, bad):
    good = [np.array([0.1, 0.5]), np.array([0.2, -0.1]), np.array([1.0, 2.0])]
    good[bad_index] = bad
    return good


@pytest.mark.parametrize("func, index, name", ARG_CASES)
@pytest.mark.parametrize("bad", [[0.1, 0.2, 0.3], [0.1], np.zeros((2, 1))], ids=["3", "1", "2x1"])
def test_wrong_length_raises_value_error(rp, func, index, name, bad):
    with pytest.raises(ValueError) as info:
        CALLS[func](rp, *_args(index, np.asarray(bad)))
    msg = str(info.value)
    # names the offending argument (as a word: 'q' must not match 'qd'), its shape and the dof
    assert re.search(rf"\b{name}\b", msg) and "shape" in msg and "2" in msg, msg


@pytest.mark.parametrize("func, index, name", ARG_CASES)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf], ids=["nan", "inf", "-inf"])
def test_non_finite_raises_value_error(rp, func, index, name, bad):
    vec = np.array([0.3, bad])
    with pytest.raises(ValueError) as info:
        CALLS[func](rp, *_args(index, vec))
    msg = str(info.value)
    assert "non-finite" in msg and re.search(rf"\b{name}\b", msg), msg


def test_non_numeric_raises_value_error(rp):
    with pytest.raises(ValueError, match=r"\bq\b.*2 numbers"):
        rp.mass_matrix(["a", "b"])


def test_plain_lists_are_accepted(rp):
    M = rp.mass_matrix([0.1, 0.5])
    np.testing.assert_array_equal(M, rp.mass_matrix(np.array([0.1, 0.5])))


# -- the CLI prints no traceback ----------------------------------------------------------------
@pytest.mark.slow  # the installed CLI in a subprocess
def test_cli_list_runs():
    res = installed_cli("list")
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stdout + res.stderr
    assert "kuka_kr5_arc" in res.stdout and "rp" in res.stdout


@pytest.mark.slow  # the installed CLI in a subprocess
def test_cli_unknown_command_is_one_usage_error():
    res = installed_cli("no-such-command")
    assert res.returncode == 2
    assert "Traceback" not in res.stdout + res.stderr
    assert "invalid choice" in res.stderr


def test_docs_example_loads(tmp_path):
    """The full example of docs/robot-files.md is a valid robot file."""
    doc = (Path(__file__).parents[2] / "docs" / "robot-files.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```toml\n(.*?)```", doc, flags=re.S)
    assert len(blocks) == 1
    robot = denoc.load_robot(_write(tmp_path, blocks[0]))
    assert robot.dof == 3
    assert [j.type for j in robot.model.joints] == ["revolute", "revolute", "prismatic"]
    # the slide moves down (alpha_2 = 180 deg): holding it takes an upward, i.e. negative, force
    g = robot.gravity_torques(np.zeros(3))
    assert g[2] == pytest.approx(-0.8 * 9.81, rel=1e-12)
