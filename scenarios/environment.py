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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
        self._t0 = np.array([s.t0 for s in segments])

    def _seg(self, t: float) -> Segment:
        k = int(np.searchsorted(self._t0, t, side="right")) - 1
        return self.segments[max(k, 0)]

    def position(self, t: float) -> float:
        s = self._seg(t)
        dt = t - s.t0
        return s.s0 + s.v0 * dt + 0.5 * s.a * dt * dt

    def velocity(self, t: float) -> float:
        s = self._seg(t)
        return s.v0 + s.a * (t - s.t0)

    def breakpoints(self) -> list[float]:
        """Times (s) where the acceleration jumps: the integrator restarts there."""
        return [s.t0 for s in self.segments[1:]]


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

    def penetration(self, t: float, p: np.ndarray) -> float:
        """d (m) of end-effector point p (3,) at time t: positive inside the plane."""
        return float(self.normal @ p) - self.motion.position(t)

    def force(self, t: float, p: np.ndarray, v: np.ndarray, in_contact: bool):
        """(f (3,) N on the end-effector, base frame; df/dt of the spring part (3,) N/s).

        ``in_contact`` is the contact mode of the current integration segment: the force law is
        smooth inside a segment and the onset/loss of contact is located as an event.
        """
        if not in_contact:
            return np.zeros(3), np.zeros(3)
        n = self.normal
        d = float(n @ p) - self.motion.position(t)
        vn = float(n @ v)
        dd = vn - self.motion.velocity(t)
        f = -(self.stiffness * d + self.damping * dd) * n
        if self.tangential_damping:
            f = f - self.tangential_damping * (v - vn * n)
        # Rate of the spring part only: the damper's rate needs the acceleration (an algebraic
        # loop), so a controller's wrench derivative sees k d' alone.
        fdot = -self.stiffness * dd * n
        return f, fdot
