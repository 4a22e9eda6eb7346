"""Across backends: every library scenario gives the same trajectory on every engine.

Engine against engine: the denoc run is the reference and each other backend must agree
sample by sample.  Every backend runs through the same integrator with the same settings
(rtol 1e-8; atol 1e-10 RP, 1e-8 KUKA), so differences come from the dynamics alone: round-off
in M, h, g and J changes the adaptive step sequence, and the local error control bounds the
resulting difference by roughly rtol times the state's scale.  Measured: <= 2e-12 m (RP) and
<= 1e-9 m (KUKA) on the end-effector, <= 3e-7 N (RP) and 1.2e-6 N (KUKA) on the contact force.
The bounds below are the issue's (1e-6 m, 1e-2 N), which that error control guarantees with
margin, also through the 9e5 N/m contact spring (1e-8 m of penetration is 9e-3 N).

The KUKA runs are shortened to 0.3 s (contact is at 0.10-0.23 s), to keep the suite fast.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_paper import BACKENDS, run_cached

from reports.verdict.summary import deviations
from scenarios.loops import parse_label

RP = ["rp-stiffness", "rp-impedance", "rp-admittance", "rp-hybrid"]
KUKA = ["kuka-stiffness", "kuka-impedance", "kuka-admittance", "kuka-hybrid"]
# the native loop's labels step with their engine's own integrator and contact: they are held
# to their measured bounds (tests/test_scenarios/test_native.py, the gate's profile), not to the
# shared integrator's agreement
OTHERS = [b for b in BACKENDS if b != "denoc" and parse_label(b).loop != "native"]


def _run(name: str, backend: str):
    return run_cached(name, backend, None if name in RP else 0.3)


# an engine sweep: every library scenario on every engine (7 to 21 s a case under load 7 to 9)
@pytest.mark.slow
@pytest.mark.parametrize("backend", OTHERS)
@pytest.mark.parametrize("name", RP + KUKA)
def test_backend_agrees_with_denoc(name, backend):
    ref = _run(name, "denoc")
    res = _run(name, backend)
    assert ref.status == "ok", ref.reason
    assert res.status == "ok", res.reason
    assert len(res.trajectory) == len(ref.trajectory)
    assert list(res.trajectory.columns) == list(ref.trajectory.columns)
    d = deviations(res.trajectory, ref.trajectory)
    assert d["dev_q_max"] <= 1e-6  # rad or m
    assert d["dev_ee_max"] <= 1e-6  # m
    assert d["dev_f_max"] <= 1e-2  # N
    # the contact is found at the same instant (bisection to 1e-12 s; the state differs ~1e-9)
    assert abs(res.stats["contact_t"] - ref.stats["contact_t"]) <= 1e-6
    assert res.trajectory["contact"].equals(ref.trajectory["contact"])


def test_deviation_is_not_blind():
    # the comparison must see a real difference: the two RP start poses differ by 2 deg
    a = _run("rp-stiffness", "denoc").trajectory
    b = _run("rp-hybrid", "denoc").trajectory
    d = deviations(a, b)
    assert d["dev_q_max"] > 1e-2
    assert np.isfinite(d["dev_f_rms"])
