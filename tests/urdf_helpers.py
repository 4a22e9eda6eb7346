"""URDF text for the tests: links, joints and whole files written by hand (the URDF import's
tests in tests/test_denoc/, which check the loader against what these strings say)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def fmt(v) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(v))


def link(name: str, mass: float | None = None, xyz=(0, 0, 0), rpy=(0, 0, 0), inertia=None):
    """A ``<link>``: massless without ``mass`` (kg), else its inertial at (xyz m, rpy rad),
    inertia (3, 3) kg m^2 about the CoM (default diag(0.01, 0.02, 0.025))."""
    if mass is None:
        return f'<link name="{name}"/>'
    I = np.diag([0.01, 0.02, 0.025]) if inertia is None else np.asarray(inertia, float)
    terms = zip(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), I[np.triu_indices(3)], strict=True)
    attrs = " ".join(f'{k}="{float(v)!r}"' for k, v in terms)
    return (
        f'<link name="{name}"><inertial><origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>'
        f'<mass value="{float(mass)!r}"/><inertia {attrs}/></inertial></link>'
    )


def joint(name, jtype, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(0, 0, 1), extra=""):
    """A ``<joint>`` (limits +-3 for revolute and prismatic joints); ``extra``: raw XML inside."""
    ax = f'<axis xyz="{fmt(axis)}"/>' if axis is not None else ""
    limit = '<limit lower="-3" upper="3" effort="1" velocity="1"/>' * (
        jtype in ("revolute", "prismatic")
    )
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>{ax}{limit}{extra}</joint>'
    )


def write_urdf(tmp_path: Path, name: str, *parts: str) -> Path:
    """``tmp_path/NAME.urdf``: a robot ``name`` made of the XML ``parts``."""
    p = tmp_path / f"{name}.urdf"
    p.write_text(
        f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(parts) + "\n</robot>\n"
    )
    return p
