"""Robot data: a serial chain of joints and links, the one description every engine is built from.

Internal convention (URDF-like, so that DH tables and URDF files map onto it exactly):

* Link ``i`` (1-based in the docs, 0-based in arrays) is moved by joint ``i``.
* The frame of link ``i`` is ``T_i = T_{i-1} @ joint.origin @ motion(joint.axis, q_i)``, with
  ``T_0`` the base frame.  ``motion`` is a rotation about ``axis`` by ``q_i`` (revolute, rad) or a
  translation along ``axis`` by ``q_i`` (prismatic, m).  ``axis`` is a unit vector in the joint
  frame, so the joint axis passes through the origin of the link frame.
* ``link.com`` (m) and ``link.inertia`` (kg m^2, about the mass centre) are in the link frame.
* ``ee`` (4x4) is the end-effector frame in the last link frame.

A DH table in the paper's convention (frame ``i+1`` = frame ``i`` RotZ(theta_i) TransZ(b_i)
TransX(a_i) RotX(alpha_i)) is converted by :func:`from_dh`; the DH rows are kept for reference.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import RobotFileError

REVOLUTE = "revolute"
PRISMATIC = "prismatic"
JOINT_TYPES = (REVOLUTE, PRISMATIC)


@dataclass(frozen=True)
class JointLimits:
    """A joint's declared limits; None where the robot file declares none.

    lower, upper: position range (rad or m), lower <= upper; velocity: the largest |qd|
    (rad/s or m/s, > 0); effort: the largest |tau| (N m or N, > 0).  The dynamics never use
    them: init-scenario picks its start pose inside them and a run warns when it leaves them
    (docs/urdf.md, docs/robot-files.md).
    """

    lower: float | None = None
    upper: float | None = None
    velocity: float | None = None
    effort: float | None = None

    @property
    def has_position(self) -> bool:
        return self.lower is not None and self.upper is not None


NO_LIMITS = JointLimits()


@dataclass(frozen=True)
class Joint:
    """One actuated joint.

    origin: (4, 4) transform from the parent link frame to the joint frame at q = 0.
    axis: (3,) unit joint axis in the joint frame.
    armature: rotor inertia reflected to the joint (kg m^2 or kg), added to the GIM diagonal.
    damping: viscous joint damping (N m s/rad or N s/m); torque -damping * qd.
    limits: the declared position, velocity and effort limits (:class:`JointLimits`).
    """

    name: str
    type: str
    origin: np.ndarray
    axis: np.ndarray
    armature: float = 0.0
    damping: float = 0.0
    limits: JointLimits = NO_LIMITS


@dataclass(frozen=True)
class Link:
    """Rigid link: mass (kg), com (3,) m in link frame, inertia (3, 3) kg m^2 about com."""

    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class DHRow:
    """One row of the paper's DH table (b m, theta rad, a m, alpha rad) for joint ``type``."""

    type: str
    b: float
    theta: float
    a: float
    alpha: float


@dataclass(frozen=True)
class RobotModel:
    """A validated serial robot.  Joint order is chain order from base to end-effector."""

    name: str
    joints: tuple[Joint, ...]
    links: tuple[Link, ...]
    gravity: np.ndarray
    ee: np.ndarray
    source: str = "<memory>"
    dh: tuple[DHRow, ...] | None = None
    base_link: str = "base"
    ee_link: str = "ee"
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def dof(self) -> int:
        return len(self.joints)

    def __post_init__(self) -> None:
        validate(self)


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_axis(axis: np.ndarray, a: float) -> np.ndarray:
    """Rotation by angle ``a`` (rad) about unit ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=float)
    kx = skew(k)
    return np.eye(3) + np.sin(a) * kx + (1.0 - np.cos(a)) * (kx @ kx)


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def homogeneous(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def dh_transform(b: float, theta: float, a: float, alpha: float) -> np.ndarray:
    """RotZ(theta) TransZ(b) TransX(a) RotX(alpha), the paper's (classic) DH step."""
    T = homogeneous(rot_z(theta), np.zeros(3))
    T = T @ homogeneous(np.eye(3), np.array([0.0, 0.0, b]))
    T = T @ homogeneous(np.eye(3), np.array([a, 0.0, 0.0]))
    return T @ homogeneous(rot_x(alpha), np.zeros(3))


def joint_motion(joint: Joint, q: float) -> np.ndarray:
    if joint.type == REVOLUTE:
        return homogeneous(rot_axis(joint.axis, q), np.zeros(3))
    return homogeneous(np.eye(3), joint.axis * q)


def link_frames(model: RobotModel, q: np.ndarray) -> list[np.ndarray]:
    """Plain (slow, obviously correct) forward kinematics: the n link frames in the base frame."""
    T = np.eye(4)
    out = []
    for j, qi in zip(model.joints, q, strict=True):
        T = T @ j.origin @ joint_motion(j, float(qi))
        out.append(T)
    return out


def from_dh(
    name: str,
    dh: list[DHRow],
    masses: list[float],
    coms: list[np.ndarray],
    inertias: list[np.ndarray],
    gravity: np.ndarray,
    ee_point: np.ndarray,
    *,
    joint_names: list[str] | None = None,
    link_names: list[str] | None = None,
    armature: list[float] | None = None,
    damping: list[float] | None = None,
    limits: list[JointLimits] | None = None,
    source: str = "<memory>",
    notes: tuple[str, ...] = (),
) -> RobotModel:
    """Build a model from the paper's DH table.

    ``coms`` and ``inertias`` are in the DH link frame of link i, i.e. DH frame i+1 (the frame
    at the far end of link i).  ``ee_point`` (3,) is in the last DH frame (frame n+1).
    """
    n = len(dh)
    joints, links = [], []
    prev_post = np.eye(4)  # DH frame i in the previous link's frame
    for i, row in enumerate(dh):
        # Joint i moves about/along z of DH frame i.  That motion commutes with RotZ(theta)
        # TransZ(b), so the fixed rest of the DH step (with theta or b as offsets) follows it.
        post = dh_transform(row.b, row.theta, row.a, row.alpha)
        jn = joint_names[i] if joint_names else f"joint{i + 1}"
        ln = link_names[i] if link_names else f"link{i + 1}"
        joints.append(
            Joint(
                name=jn,
                type=row.type,
                origin=prev_post,
                axis=np.array([0.0, 0.0, 1.0]),
                armature=float(armature[i]) if armature else 0.0,
                damping=float(damping[i]) if damping else 0.0,
                limits=limits[i] if limits else NO_LIMITS,
            )
        )
        R = post[:3, :3]
        com = post[:3, :3] @ np.asarray(coms[i], float) + post[:3, 3]
        inertia = R @ np.asarray(inertias[i], float) @ R.T
        links.append(Link(name=ln, mass=float(masses[i]), com=com, inertia=inertia))
        prev_post = post
    ee = prev_post @ homogeneous(np.eye(3), np.asarray(ee_point, float))
    if n == 0:
        raise RobotFileError(source, "joints", "a robot needs at least one joint")
    return RobotModel(
        name=name,
        joints=tuple(joints),
        links=tuple(links),
        gravity=np.asarray(gravity, float),
        ee=ee,
        source=source,
        dh=tuple(dh),
        notes=notes,
    )


def check_inertia(source: str, where: str, inertia: np.ndarray) -> None:
    """Symmetric, positive semi-definite, principal moments obeying the triangle inequality."""
    inertia = np.asarray(inertia, float)
    if inertia.shape != (3, 3):
        raise RobotFileError(source, where, f"inertia must be 3x3, got shape {inertia.shape}")
    if not np.all(np.isfinite(inertia)):
        raise RobotFileError(source, where, "inertia has a non-finite entry")
    from .limits import MAX_INERTIA

    if np.max(np.abs(inertia)) > MAX_INERTIA:  # I + I^T would overflow; LAPACK then fails
        raise RobotFileError(source, where, f"an entry beyond {MAX_INERTIA:g} kg m^2")
    scale = max(float(np.max(np.abs(inertia))), 1e-300)
    # 1e-9 relative: a TOML/URDF value printed with ~9 significant digits is still symmetric
    if np.max(np.abs(inertia - inertia.T)) > 1e-9 * scale:
        raise RobotFileError(source, where, "inertia is not symmetric")
    ev = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    tol = 1e-9 * scale
    if ev[0] < -tol:
        raise RobotFileError(source, where, f"inertia is not positive (principal moments {ev})")
    a, b, c = ev
    if a + b < c - tol:
        raise RobotFileError(source, where, f"principal moments {ev} break the triangle inequality")


def _check_magnitudes(model: RobotModel, masses, g, ee, origins) -> None:
    """Refuse values beyond denoc.limits' physical bounds: past them double precision cannot
    form the mass matrix (a mass of 1e308 kg overflows M to inf) or resolve a motion."""
    from .limits import MAX_GRAVITY, MAX_INERTIA, MAX_LENGTH, MAX_MASS, MIN_MASS

    src = model.source
    if (k := _first_bad((masses > MAX_MASS) | (masses < MIN_MASS))) is not None:
        raise RobotFileError(
            src,
            f"link '{model.links[k].name}'.mass",
            f"{masses[k]:g} kg is outside [{MIN_MASS:g}, {MAX_MASS:g}] kg, where double "
            "precision can form the mass matrix",
        )
    inertias = np.array([link.inertia for link in model.links], dtype=float)
    if (k := _first_bad(np.abs(inertias).max(axis=(1, 2)) > MAX_INERTIA)) is not None:
        raise RobotFileError(
            src, f"link '{model.links[k].name}'.inertia", f"an entry beyond {MAX_INERTIA:g} kg m^2"
        )
    coms = np.array([link.com for link in model.links], dtype=float)
    if (k := _first_bad(np.abs(coms).max(axis=1) > MAX_LENGTH)) is not None:
        raise RobotFileError(
            src, f"link '{model.links[k].name}'.com", f"a coordinate beyond {MAX_LENGTH:g} m"
        )
    if (k := _first_bad(np.abs(origins[:, :3, 3]).max(axis=1) > MAX_LENGTH)) is not None:
        raise RobotFileError(
            src, f"joint '{model.joints[k].name}'.origin", f"an offset beyond {MAX_LENGTH:g} m"
        )
    if np.abs(ee[:3, 3]).max() > MAX_LENGTH:
        raise RobotFileError(src, "end_effector", f"an offset beyond {MAX_LENGTH:g} m")
    if np.abs(g).max() > MAX_GRAVITY:
        raise RobotFileError(src, "gravity", f"a component beyond {MAX_GRAVITY:g} m/s^2")


def _first_bad(mask: np.ndarray) -> int | None:
    return int(np.argmax(mask)) if np.any(mask) else None


def validate(model: RobotModel) -> None:
    """Check shapes, finiteness and physical consistency; raise RobotFileError on the first
    problem, naming the joint or link.  Numeric checks are batched over all links, so that a
    100000-joint chain validates in a fraction of a second."""
    src = model.source
    if len(model.joints) == 0:
        raise RobotFileError(src, "joints", "a robot needs at least one joint")
    if len(model.joints) != len(model.links):
        raise RobotFileError(src, "links", "one link per joint is required")
    # engines key joints and bodies by name (MuJoCo refuses a repeated one): names are unique
    for kind, items in (("joint", model.joints), ("link", model.links)):
        seen: set[str] = set()
        for item in items:
            if item.name in seen:
                raise RobotFileError(
                    src, f"{kind} '{item.name}'", f"two {kind}s are named '{item.name}'"
                )
            seen.add(item.name)
    g = np.asarray(model.gravity)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise RobotFileError(src, "gravity", f"must be 3 finite numbers, got {g!r}")
    ee = np.asarray(model.ee)
    if ee.shape != (4, 4) or not np.all(np.isfinite(ee)):
        raise RobotFileError(src, "end_effector", "must be a finite 4x4 transform")
    for j in model.joints:
        if j.type not in JOINT_TYPES:
            raise RobotFileError(
                src,
                f"joint '{j.name}'",
                f"unknown joint type '{j.type}' (expected one of {JOINT_TYPES})",
            )
        if np.shape(j.origin) != (4, 4):
            raise RobotFileError(src, f"joint '{j.name}'", "origin must be a 4x4 transform")
        if np.shape(j.axis) != (3,):
            raise RobotFileError(src, f"joint '{j.name}'", "axis must be 3 numbers")
    for link in model.links:
        if np.shape(link.com) != (3,):
            raise RobotFileError(src, f"link '{link.name}'.com", "must be 3 finite numbers")
        if np.shape(link.inertia) != (3, 3):
            check_inertia(src, f"link '{link.name}'.inertia", link.inertia)

    def joint_error(k: int, field: str, problem: str) -> None:
        raise RobotFileError(src, f"joint '{model.joints[k].name}'{field}", problem)

    origins = np.array([j.origin for j in model.joints], dtype=float)
    axes = np.array([j.axis for j in model.joints], dtype=float)
    if (k := _first_bad(~np.isfinite(origins).all(axis=(1, 2)))) is not None:
        joint_error(k, "", "origin must be a finite 4x4 transform")
    if (k := _first_bad(~np.isfinite(axes).all(axis=1))) is not None:
        joint_error(k, "", "axis must be 3 finite numbers")
    if (k := _first_bad(np.abs(np.linalg.norm(axes, axis=1) - 1.0) > 1e-9)) is not None:
        joint_error(k, "", f"axis {axes[k]} is not a unit vector")
    for key in ("armature", "damping"):
        v = np.array([getattr(j, key) for j in model.joints], dtype=float)
        if (k := _first_bad(~np.isfinite(v) | (v < 0))) is not None:
            joint_error(k, f".{key}", f"must be finite and >= 0, got {v[k]}")

    for k, j in enumerate(model.joints):
        _check_limits(j.limits, lambda field, problem, k=k: joint_error(k, field, problem))

    masses = np.array([link.mass for link in model.links], dtype=float)
    if (k := _first_bad(~np.isfinite(masses) | (masses <= 0))) is not None:
        name = model.links[k].name
        raise RobotFileError(src, f"link '{name}'.mass", f"must be positive, got {masses[k]}")
    coms = np.array([link.com for link in model.links], dtype=float)
    if (k := _first_bad(~np.isfinite(coms).all(axis=1))) is not None:
        raise RobotFileError(src, f"link '{model.links[k].name}'.com", "must be 3 finite numbers")
    inertias = np.array([link.inertia for link in model.links], dtype=float)
    if (k := _first_bad(~np.isfinite(inertias).all(axis=(1, 2)))) is not None:
        check_inertia(src, f"link '{model.links[k].name}'.inertia", inertias[k])
    # magnitudes before the eigenvalues: an entry near 1e308 overflows I + I^T to inf, where
    # LAPACK does not converge (a LinAlgError, not a refusal)
    _check_magnitudes(model, masses, g, ee, origins)
    # the same criteria as check_inertia, batched; check_inertia then words the message
    scale = np.maximum(np.abs(inertias).max(axis=(1, 2)), 1e-300)
    asym = np.abs(inertias - inertias.transpose(0, 2, 1)).max(axis=(1, 2))
    ev = np.linalg.eigvalsh(0.5 * (inertias + inertias.transpose(0, 2, 1)))
    tol = 1e-9 * scale
    bad = (asym > tol) | (ev[:, 0] < -tol) | (ev[:, 0] + ev[:, 1] < ev[:, 2] - tol)
    if (k := _first_bad(bad)) is not None:
        check_inertia(src, f"link '{model.links[k].name}'.inertia", inertias[k])


def __getattr__(name: str):
    # rpy_matrix lives in denoc.geometry (the one home of roll-pitch-yaw, numba-compiled);
    # importable from here, on first use, so that loading a model file never imports numba
    if name == "rpy_matrix":
        from .geometry import rpy_matrix

        return rpy_matrix
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _check_limits(lim: JointLimits, error) -> None:
    """Refuse non-finite limits, lower > upper, a velocity or effort limit <= 0."""
    for key in ("lower", "upper", "velocity", "effort"):
        v = getattr(lim, key)
        if v is not None and not np.isfinite(v):
            error(f".limits.{key}", f"must be finite, got {v}")
    if (lim.lower is None) != (lim.upper is None):
        error(".limits", "give both lower and upper, or neither")
    if lim.has_position and lim.lower > lim.upper:
        error(".limits", f"lower {lim.lower:g} is above upper {lim.upper:g}")
    for key in ("velocity", "effort"):
        v = getattr(lim, key)
        if v is not None and v <= 0:
            error(f".limits.{key}", f"must be > 0, got {v:g}")
