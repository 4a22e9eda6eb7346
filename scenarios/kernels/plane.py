"""The plane of eq 18 as kernels: its motion, the penalty contact force, the event gap.

Written once: the segment look-up (:func:`segment`) serves the position, velocity and
acceleration; the penetration n . p - s (:func:`penetration`) serves the gap, the force and,
vectorised (:func:`penetrations`), the metrics and the report's plots.

The plane's data travel as two arrays:

* ``P`` (6,): the unit normal n (3,), pointing from the robot's side into the solid; the normal
  stiffness k (N/m); the normal damping c (N s/m); the tangential damping c_t (N s/m);
* ``seg`` (nseg, 4): the motion's segments of constant acceleration, rows (t0 s, s0 m,
  v0 m/s, a m/s^2) in increasing t0; s(t) = s0 + v0 (t - t0) + a (t - t0)^2 / 2 on the segment
  with the largest t0 <= t (the first one before it).  Constant velocity and constant
  acceleration are one segment.

The Python face is :class:`scenarios.environment.Plane` (docs/scenarios.md gives the signs).
"""

from __future__ import annotations

from numba import njit

from .jit import JIT


@njit(**JIT, inline="always")
def segment(seg, t):
    """The index of the segment of ``seg`` in effect at t (s): the last one with t0 <= t, the
    first one before it.  Every look-up of the motion (position, velocity, acceleration) goes
    through this one."""
    k = 0
    for i in range(1, seg.shape[0]):
        if seg[i, 0] <= t:
            k = i
    return k


@njit(**JIT, inline="always")
def motion(seg, t):
    """(s(t) m, s'(t) m/s): the plane's position along its normal and its velocity."""
    k = segment(seg, t)
    dt = t - seg[k, 0]
    return seg[k, 1] + seg[k, 2] * dt + 0.5 * seg[k, 3] * dt * dt, seg[k, 2] + seg[k, 3] * dt


@njit(**JIT, inline="always")
def acceleration(seg, t):
    """s''(t) (m/s^2): the acceleration of the segment in effect at t (s)."""
    return seg[segment(seg, t), 3]


@njit(**JIT, inline="always")
def penetration(P, p, s):
    """d = n . p - s (m): the penetration of the point p (3,) into the plane at position s (m),
    > 0 inside.  ``P`` holds the unit normal n in its first three entries (the packed ``P`` or
    n (3,) itself).  The one place the penetration is computed (gap, force, the metrics)."""
    return (P[0] * p[0] + P[1] * p[1] + P[2] * p[2]) - s


@njit(**JIT, inline="always")
def penetrations(P, p, s, out):
    """out (N,) = n . p_i - s_i (m) for the points p (N, 3) and plane positions s (N,): the
    penetration over a trajectory's samples (:func:`penetration` per row)."""
    for i in range(p.shape[0]):
        out[i] = penetration(P, p[i], s[i])


@njit(**JIT, inline="always")
def gap(P, seg, t, p):
    """d = n . p - s(t) (m): the penetration of the point p (3,) at t, > 0 inside the plane."""
    return penetration(P, p, motion(seg, t)[0])


@njit(**JIT, inline="always")
def force(P, seg, t, p, v, contact, out):
    """out[0:3] = f (N), the force of the plane on the end-effector point p (3,) moving at v (3,)
    (m/s), base axes; out[3:6] = df/dt of its spring part (N/s).  Zero unless ``contact``
    (the contact mode of the integration segment: onset and loss are located as events).

    f = -(k d + c d') n - c_t (v - (n . v) n).  Only the spring's rate k d' is given: the
    damper's would need the acceleration, an algebraic loop."""
    for k in range(6):
        out[k] = 0.0
    if not contact:
        return
    nx = P[0]
    ny = P[1]
    nz = P[2]
    s_pl, v_pl = motion(seg, t)
    d = penetration(P, p, s_pl)
    vn = nx * v[0] + ny * v[1] + nz * v[2]
    dd = vn - v_pl
    mag = P[3] * d + P[4] * dd
    out[0] = -mag * nx
    out[1] = -mag * ny
    out[2] = -mag * nz
    ct = P[5]
    if ct != 0.0:
        out[0] = out[0] - ct * (v[0] - vn * nx)
        out[1] = out[1] - ct * (v[1] - vn * ny)
        out[2] = out[2] - ct * (v[2] - vn * nz)
    kd = P[3] * dd
    out[3] = -kd * nx
    out[4] = -kd * ny
    out[5] = -kd * nz
