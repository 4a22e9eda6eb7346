"""Generated robots: seeded random serial robots for tests, and long chains for scaling studies."""

from __future__ import annotations

import numpy as np

from .model import PRISMATIC, REVOLUTE, Joint, Link, RobotModel, homogeneous, rot_axis


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return rot_axis(axis, rng.uniform(-np.pi, np.pi))


def _random_inertia(rng: np.random.Generator, mass: float) -> np.ndarray:
    """A full, physical inertia tensor: a random box of mass ``mass`` in a random orientation."""
    dims = rng.uniform(0.02, 0.4, size=3)
    a, b, c = dims
    principal = mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    R = _random_rotation(rng)
    return R @ np.diag(principal) @ R.T


def random_robot(
    n: int,
    seed: int = 0,
    *,
    prismatic_fraction: float = 0.3,
    armature: bool = False,
    damping: bool = False,
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81),
) -> RobotModel:
    """A seeded random serial robot of ``n`` joints.

    Random joint origins (rotation and offset up to 0.3 m), random unit axes, a mix of revolute
    and prismatic joints, masses 0.1-5 kg, mass centres off the axes and full inertia tensors.
    """
    rng = np.random.default_rng(seed)
    joints, links = [], []
    for i in range(n):
        jtype = PRISMATIC if rng.uniform() < prismatic_fraction else REVOLUTE
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        origin = homogeneous(_random_rotation(rng), rng.uniform(-0.3, 0.3, size=3))
        mass = float(rng.uniform(0.1, 5.0))
        joints.append(
            Joint(
                name=f"j{i + 1}",
                type=jtype,
                origin=origin,
                axis=axis,
                armature=float(rng.uniform(0.0, 0.2)) if armature else 0.0,
                damping=float(rng.uniform(0.0, 2.0)) if damping else 0.0,
            )
        )
        links.append(
            Link(
                name=f"l{i + 1}",
                mass=mass,
                com=rng.uniform(-0.2, 0.2, size=3),
                inertia=_random_inertia(rng, mass),
            )
        )
    ee = homogeneous(_random_rotation(rng), rng.uniform(-0.2, 0.2, size=3))
    return RobotModel(
        name=f"random{n}_s{seed}",
        joints=tuple(joints),
        links=tuple(links),
        gravity=np.array(gravity, float),
        ee=ee,
        source=f"<random_robot n={n} seed={seed}>",
    )


def chain(n: int, link_length: float = 0.1, mass: float = 1.0) -> RobotModel:
    """A chain of ``n`` revolute joints, alternating axes z and y, thin rods along x.

    This is the scaling-study robot of ``denoc-bench bench``: every engine can build it, and its
    cost is only the recursion, not the geometry.
    """
    joints, links = [], []
    r = 0.01
    Ixx = 0.5 * mass * r * r
    Iyy = mass * (3 * r * r + link_length**2) / 12.0
    z, y = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    first = np.eye(4)
    rest = homogeneous(np.eye(3), np.array([link_length, 0.0, 0.0]))
    com = np.array([link_length / 2, 0.0, 0.0])
    inertia = np.diag([Ixx, Iyy, Iyy])
    # the arrays are shared between links: models are immutable, nothing writes to them
    for i in range(n):
        joints.append(
            Joint(
                name=f"j{i + 1}",
                type=REVOLUTE,
                origin=rest if i else first,
                axis=z if i % 2 == 0 else y,
            )
        )
        links.append(Link(name=f"l{i + 1}", mass=mass, com=com, inertia=inertia))
    ee = homogeneous(np.eye(3), np.array([link_length, 0.0, 0.0]))
    return RobotModel(
        name=f"chain{n}",
        joints=tuple(joints),
        links=tuple(links),
        gravity=np.array([0.0, 0.0, -9.81]),
        ee=ee,
        source=f"<chain n={n}>",
    )
