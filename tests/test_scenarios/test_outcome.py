"""The sweep's ``outcome`` (scenarios/metrics.py) on closed forms: a 1-DOF mass-spring-damper
against a plane, static or moving at constant speed (docs/sweeps.md, "Outcomes").

The mass m at x (m) is pulled to x_D = 0 by the law's spring k and damper c; the plane's
surface s(t) = s0 - v t pushes back with K_E (x - s) while x > s.  In contact the motion is
linear with constant coefficients, m x'' + c x' + (k + K_E) x = K_E s(t), so with
w0^2 = (k + K_E) / m, zeta = c / (2 m w0):

    x(t) = x_p(t) + exp(-zeta w0 t) (A cos(wd t) + B sin(wd t)),   wd = w0 sqrt(1 - zeta^2),
    x_p(t) = K_E (s0 - v (t - c / (k + K_E))) / (k + K_E)

(the particular solution of a ramp input), and the force K_E (x - s) follows the straight
line K_E (x_p - s) once the transient has died: a plane at rest gives a constant force
(settled), a moving one a ramp (tracking).  The samples are this formula's, not a simulation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from scenarios.metrics import OUTCOMES, force_metrics

M, K, K_E = 2.0, 400.0, 2.0e4  # kg, N/m, N/m
X_D = 0.01  # m: the law's set point, beyond the plane's surface (it pushes into it)
N = np.array([1.0, 0.0, 0.0])  # the plane's normal, from the mass into the plane


def _run(c: float, v: float, T: float = 2.0, n: int = 2001):
    """(t, f, ee, plane_pos, contact_t) of the mass starting at rest on the plane's surface
    s(0) = 0 with the law's damper ``c`` (N s/m), the plane moving at ``v`` (m/s, > 0 into
    the mass, towards -x)."""
    t = np.linspace(0.0, T, n)
    ks = K + K_E
    w0 = math.sqrt(ks / M)
    zeta = c / (2.0 * M * w0)
    assert zeta < 1.0
    wd = w0 * math.sqrt(1.0 - zeta * zeta)
    # m x'' + c x' + (k + K_E) x = k x_D + K_E s(t), s(t) = -v t: x_p = a + b t
    b = -K_E * v / ks
    a = (K * X_D - c * b) / ks
    A = 0.0 - a  # x(0) = s(0) = 0
    B = (0.0 - b + zeta * w0 * A) / wd  # x'(0) = 0
    x = a + b * t + np.exp(-zeta * w0 * t) * (A * np.cos(wd * t) + B * np.sin(wd * t))
    s = -v * t
    pen = x - s  # > 0: inside the plane
    f = np.zeros((n, 3))
    f[:, 0] = np.where(pen > 0, -K_E * pen, 0.0)  # on the mass, out of the plane
    ee = np.zeros((n, 3))
    ee[:, 0] = x
    return t, f, ee, s, 0.0


def _outcome(c: float, v: float, **kw) -> dict:
    t, f, ee, plane_pos, ct = _run(c, v, **kw)
    return force_metrics(t, f, ee, plane_pos, N, ct, None, "ok")


def test_a_plane_at_rest_settles():
    m = _outcome(c=2.0 * 0.7 * math.sqrt((K + K_E) * M), v=0.0)
    assert m["outcome"] == "settled" and m["stable"] is True


def test_a_plane_at_constant_speed_is_tracked():
    # the force ramps at K_E k v / (k + K_E) N/s: never within 2 % of a final value for
    # the last 10 % of the run, so "settled" would call it unstable
    m = _outcome(c=2.0 * 0.7 * math.sqrt((K + K_E) * M), v=0.02)
    assert m["outcome"] == "tracking" and m["stable"] is True
    # the force's last 10 % is a ramp (K_E k v / (k + K_E) = 7.8 N/s), not inside a 2 % band
    t, f, *_ = _run(c=2.0 * 0.7 * math.sqrt((K + K_E) * M), v=0.02)
    fn = np.abs(f[:, 0])
    last = t >= 1.8
    assert np.ptp(fn[last]) > 2 * 0.02 * fn[-1]


def test_an_undamped_loop_rings():
    m = _outcome(c=0.2, v=0.0)  # light damping: still ringing 2 s later
    assert m["outcome"] == "oscillating" and m["stable"] is False
    m = _outcome(c=0.2, v=0.002)  # and around the ramp
    assert m["outcome"] == "oscillating" and m["stable"] is False


def test_a_plane_moving_away_loses_the_contact():
    # the plane recedes at 0.05 m/s: the mass follows it to x_D and stays there, 1 cm short
    m = _outcome(c=2.0 * 0.7 * math.sqrt((K + K_E) * M), v=-0.05)
    assert m["outcome"] == "lost contact" and m["stable"] is False


@pytest.mark.parametrize(
    ("status", "contact_t", "want"),
    [("ok", math.nan, "no contact"), ("diverged", 0.0, "diverged"), ("error", 0.0, "error")],
)
def test_runs_without_a_force_to_judge(status, contact_t, want):
    t, f, ee, plane_pos, _ = _run(c=1.0, v=0.0)
    if want == "no contact":
        f = np.zeros_like(f)
    m = force_metrics(t, f, ee, plane_pos, N, contact_t, None, status)
    assert m["outcome"] == want and m["stable"] is False
    assert want in OUTCOMES
