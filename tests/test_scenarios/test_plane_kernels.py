"""The arithmetic written once: the plane's segment look-up and penetration, the sampled hold.

References: closed forms written here from the definitions (a piecewise motion built by hand,
n . p - s by hand on exact binary numbers, tau +- K qd by hand), not the kernels' code.
"""

from __future__ import annotations

import numpy as np
import pytest

from scenarios.environment import Plane, PlaneMotion, Segment, penetrations, piecewise
from scenarios.kernels import plane as kp
from scenarios.kernels.control import held_torque, hold_torque


def test_acceleration_is_the_segment_in_effect():
    # 0.2 s at rest, then -0.1 m/s for 0.3 s, then braking at +0.5 m/s^2 (breakpoints 0.2, 0.5)
    m = piecewise(1.0, [(0.2, 0.0, 0.0), (0.3, -0.1, 0.0), (1.0, None, 0.5)])
    # a segment starts at its own t0 (t0 <= t), the first one also covers t < 0
    for t, a in [(-1.0, 0.0), (0.0, 0.0), (0.1999, 0.0), (0.2, 0.0), (0.4999, 0.0), (0.5, 0.5)]:
        assert m.acceleration(t) == a, t
    assert m.acceleration(10.0) == 0.5  # the last segment extends past its duration
    # the same look-up as the position: at a breakpoint the position is the new segment's s0
    assert kp.segment(m.packed, 0.5) == 2 and kp.segment(m.packed, 0.4999) == 1
    assert kp.segment(m.packed, -3.0) == 0
    two = PlaneMotion([Segment(0.0, 0.0, 0.0, -2.0), Segment(1.0, -1.0, -2.0, 3.0)], "two")
    assert two.acceleration(0.999) == -2.0 and two.acceleration(1.0) == 3.0


def test_vectorised_penetration_is_n_dot_p_minus_s():
    n = np.array([0.0, 0.6, 0.8])  # unit: 0.36 + 0.64
    p = np.array([[1.0, 0.5, 0.25], [0.0, -1.0, 2.0], [np.nan, 0.0, 0.0]])
    s = np.array([0.25, 0.5, 0.0])
    d = penetrations(n, p, s)
    # by hand: 0.3 + 0.2 - 0.25 = 0.25; -0.6 + 1.6 - 0.5 = 0.5; NaN stays NaN
    assert d[0] == pytest.approx(0.25, abs=1e-16) and d[1] == pytest.approx(0.5, abs=1e-15)
    assert np.isnan(d[2])
    # the same arithmetic as the loops' gap (bit for bit), a strided view accepted
    plane = Plane(n, piecewise(0.5, [(1.0, -0.1, 0.0)]), 1e5)
    pts = np.asfortranarray(np.random.default_rng(1).normal(size=(50, 3)))
    t = np.linspace(0.0, 2.0, 50)
    s_t = np.array([plane.motion.position(ti) for ti in t])
    want = np.array([plane.penetration(ti, pi.copy()) for ti, pi in zip(t, pts, strict=True)])
    assert np.array_equal(penetrations(plane.normal, pts, s_t), want)
    with pytest.raises(ValueError, match="2 plane positions"):
        penetrations(n, p, s[:2])


def test_hold_then_release_is_the_commanded_torque():
    K = np.array([[2.0, 0.5], [0.25, 4.0]])
    qd = np.array([1.0, -2.0])
    tau = np.array([10.0, -3.0])
    held = np.empty(2)
    hold_torque(tau, K, qd, held)
    # tau + K qd by hand: 10 + (2 - 1) = 11; -3 + (0.25 - 8) = -10.75
    assert held.tolist() == [11.0, -10.75]
    out = np.empty(2)
    held_torque(held, K, np.array([0.0, 1.0]), out)
    assert out.tolist() == [11.0 - 0.5, -10.75 - 4.0]  # at another velocity: held - K qd'
    held_torque(held, K, qd, out)
    assert out.tolist() == tau.tolist()  # released at the sample's own qd: tau again
