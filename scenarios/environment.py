"""The environment of eq 18: a plane moving against the end-effector.

Convention (docs/scenarios.md):

* ``normal`` n (3,) is a unit vector in the base frame pointing from the free side, where the
  robot is, into the plane's solid side.  The plane is the set ``{x : n . x = s(t)}``, with
  ``s(t)`` (m) its position along n (the ``plane_pos`` column).
* The penetration of the end-effector point p is ``d = n . p - s(t)`` (m); contact while d > 0.
* In contact the plane pushes the end-effector back along -n:
  ``f = -(k d + c d') n - c_t v_t``, with k the normal stiffness (N/m), c an optional normal
  damping (N s/m) and c_t an optional tangential viscous damping (N s/m) on the end-effector's
  velocity tangent to the plane.  Out of contact f = 0.  The moment about the end-effector point
  is zero (point contact), so ``w_E = [0; f]`` and the plant receives ``J^T w_E``.

The arithmetic is the numba kernels of :mod:`scenarios.kernels.plane` (which the compiled loop
calls too): :class:`PlaneMotion` packs its segments as ``seg`` (nseg, 4) and :class:`Plane` its
normal and gains as ``P`` (6,) for them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernels import plane as _k


@dataclass(frozen=True)
class Segment:
    """One piece of a piecewise motion: from ``t0`` (s), s(t) = s0 + v0 (t-t0) + a (t-t0)^2 / 2."""

    t0: float
    s0: float
    v0: float
    a: float


class PlaneMotion:
    """Position s(t) (m) and velocity s'(t) (m/s) of the plane along its normal.

    Built from segments of constant acceleration; constant velocity and constant acceleration
    are one segment.  Position and velocity are continuous across segments unless a segment
    gives its own starting velocity.  The last segment extends past its duration.
    """

    def __init__(self, segments: list[Segment], description: str) -> None:
        self.segments = segments
        self.description = description
        #: (nseg, 4) rows (t0 s, s0 m, v0 m/s, a m/s^2): the kernels' ``seg``
        self.packed = np.array([[s.t0, s.s0, s.v0, s.a] for s in segments], dtype=float)

    def position(self, t: float) -> float:
        return _k.motion(self.packed, float(t))[0]

    def velocity(self, t: float) -> float:
        return _k.motion(self.packed, float(t))[1]

    def acceleration(self, t: float) -> float:
        """s''(t) (m/s^2): the acceleration of the segment in effect at t (s)."""
        return float(_k.acceleration(self.packed, float(t)))

    def breakpoints(self) -> list[float]:
        """Times (s) where the acceleration jumps: the integrator restarts there."""
        return [s.t0 for s in self.segments[1:]]


def penetrations(normal: np.ndarray, p: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(N,) d_i = n . p_i - s_i (m), > 0 inside the plane: the penetration of the points p
    (N, 3) (m, base frame) at the plane positions s (N,) (m, the ``plane_pos`` column) along the
    unit normal n (3,).  NaN rows stay NaN.  The plane kernel's arithmetic, as the loops' gap."""
    p = np.ascontiguousarray(p, dtype=float).reshape(-1, 3)
    s = np.ascontiguousarray(s, dtype=float).reshape(-1)
    if len(s) != len(p):
        raise ValueError(f"penetrations: {len(p)} points but {len(s)} plane positions")
    out = np.empty(len(p))
    _k.penetrations(np.ascontiguousarray(normal, dtype=float), p, s, out)
    return out


def piecewise(s_start: float, pieces: list[tuple[float, float | None, float]]) -> PlaneMotion:
    """Pieces (duration s, starting velocity m/s or None for continuous, acceleration m/s^2)."""
    segs: list[Segment] = []
    t, s, v = 0.0, s_start, 0.0
    for k, (dur, v0, a) in enumerate(pieces):
        if v0 is None:
            v0 = v if k > 0 else 0.0
        segs.append(Segment(t, s, v0, a))
        s = s + v0 * dur + 0.5 * a * dur * dur
        v = v0 + a * dur
        t = t + dur
    return PlaneMotion(segs, f"piecewise, {len(segs)} segments")


def constant_velocity(s_start: float, v: float) -> PlaneMotion:
    return PlaneMotion([Segment(0.0, s_start, v, 0.0)], f"constant velocity {v:g} m/s")


def constant_acceleration(s_start: float, v0: float, a: float) -> PlaneMotion:
    return PlaneMotion(
        [Segment(0.0, s_start, v0, a)], f"constant acceleration {a:g} m/s^2 from {v0:g} m/s"
    )


class Plane:
    """A moving plane with a normal spring (and optional dampers) acting on the end-effector."""

    def __init__(
        self,
        normal: np.ndarray,
        motion: PlaneMotion,
        stiffness: float,
        damping: float = 0.0,
        tangential_damping: float = 0.0,
    ) -> None:
        n = np.asarray(normal, dtype=float)
        self.normal = n / np.linalg.norm(n)
        self.motion = motion
        self.stiffness = float(stiffness)
        self.damping = float(damping)
        self.tangential_damping = float(tangential_damping)
        #: (6,) [normal (3,), k N/m, c N s/m, c_t N s/m]: the kernels' ``P``
        self.packed = np.array(
            [*self.normal, self.stiffness, self.damping, self.tangential_damping], dtype=float
        )

    def penetration(self, t: float, p: np.ndarray) -> float:
        """d (m) of end-effector point p (3,) at time t: positive inside the plane."""
        return _k.gap(self.packed, self.motion.packed, float(t), p)

    def contact_force(self, t: float, p: np.ndarray, v: np.ndarray, in_contact: bool):
        """(6,): the force f (N) on the end-effector in [0:3], the rate of its spring part
        (N/s) in [3:6], base frame (see :meth:`force`)."""
        out = np.empty(6)
        _k.force(self.packed, self.motion.packed, float(t), p, v, bool(in_contact), out)
        return out

    def force(self, t: float, p: np.ndarray, v: np.ndarray, in_contact: bool):
        """(f (3,) N on the end-effector, base frame; df/dt of the spring part (3,) N/s).

        ``in_contact`` is the contact mode of the current integration segment: the force law is
        smooth inside a segment and the onset/loss of contact is located as an event.
        """
        fc = self.contact_force(t, p, v, in_contact)
        return fc[:3], fc[3:]
