"""The law's velocity feedback, moved out of the held torque into the engine (docs/native.md,
"Implicit velocity feedback").

A continuous law held over an engine step applies its damping explicitly: the torque of the step
is the one at the step's start velocity.  On a stiff robot (the KUKA's wrist: K_v on a 1e-5
kg m^2 link, a time constant near 3e-7 s) no explicit step of 1e-4 s survives that.  So for a
continuous controller the native loop linearises the law in the joint rates at each refresh,

    D = -d tau_law / d qd     (n, n), forward differences of the law at the sample,

keeps the positive part of its symmetric part, D+ = V diag(lam) V^T (lam > 0), and hands
(lam, V) to an engine that integrates velocity feedback implicitly (MuJoCo: fixed tendons with
damping under implicitfast; Drake: its discrete solver's damping).  The torque held over the
step becomes tau(q_k, qd_k) + D+ qd_k, and the engine applies -D+ qd(t) inside its step: at
the sample instant the applied torque is the law's own, exactly; within the step it follows the
law's first-order change in qd instead of staying fixed.  Any D+ keeps the sample-instant torque
exact, so D+ may be a few samples old: it is refreshed every :data:`REFRESH_S` of simulated time.

A sampled controller (``[control] rate_hz`` > 0) is a digital one: its damping is part of the
sample and stays in the hold (nothing moves).  An engine that cannot integrate velocity feedback
implicitly (``supports_velocity_feedback`` false) keeps today's explicit hold.
"""

from __future__ import annotations

import dataclasses

import numpy as np

#: s of simulated time between two linearisations of the law (the law's damping changes with
#: the pose through its Jacobian, slowly against 1 ms on the library robots)
REFRESH_S = 1e-3
#: relative step of the forward differences (the library laws are linear in qd: any step is
#: exact up to rounding, eps |tau| / h ~ 1e-8 N m s/rad at h = 1e-6)
FD_STEP = 1e-6
#: eigenvalues of the symmetric part below this fraction of the largest are left in the hold
EIG_FLOOR = 1e-12


def law_damping(ctrl, u, g: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """D (n, n) = -d tau_law / d qd at the law input ``u`` (scenarios.controllers.ControlInput),
    by forward differences: the joint rates and the task rates xd = Ja qd moved together, the
    sensed force, the pose and the law's states held.  ``tau`` (n,) the commanded torque at u
    (tau_law + g - K_vq qd), ``g`` (n,) the gravity torque it was formed with.  The joint
    damping K_vq, which the engine realises already, is not part of D."""
    n = len(u.qd)
    D = np.empty((n, n))
    for j in range(n):
        h = FD_STEP * max(1.0, abs(float(u.qd[j])))
        qd = u.qd.copy()
        qd[j] += h
        u2 = dataclasses.replace(u, qd=qd, xd=u.J @ qd, flags=set())
        tau2, _ = ctrl.torque(u2, g)
        D[:, j] = -(tau2 - tau) / h
    return D - ctrl.Kvq[:n, :n]


def positive_part(D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lam (k,), V (n, k)): the eigenpairs of (D + D^T) / 2 with lam > EIG_FLOOR max|lam|
    (N m s/rad; V's columns orthonormal), D+ = V diag(lam) V^T."""
    lam, V = np.linalg.eigh(0.5 * (D + D.T))
    if lam.size == 0:
        return lam, V
    keep = lam > EIG_FLOOR * max(float(np.max(np.abs(lam))), 1e-300)
    return lam[keep].copy(), np.ascontiguousarray(V[:, keep])


def realised(lam: np.ndarray, V: np.ndarray) -> np.ndarray:
    """D+ (n, n) = V diag(lam) V^T."""
    return (V * lam) @ V.T


def explicit_damping(sc, sim, engine: str, D: np.ndarray | None, tau: np.ndarray | None) -> str:
    """What a diverged run applied explicitly over each step, for its reason ("" if nothing):
    the law's own velocity feedback where it stayed in the hold (``D`` (n, n), the law's
    linearisation at the first sample, whose commanded torque was ``tau`` (n,); None where the
    engine took it), and what the engine's stepper names (``divergence_hint``, e.g. PyBullet's
    joint-damping motors)."""
    why = []
    d_hold = 0.0
    # above the forward differences' rounding, eps |tau| / FD_STEP ~ 2e-10 |tau|
    if D is not None and np.max(np.abs(D)) > 1e-6 * max(1.0, float(np.max(np.abs(tau)))):
        d_hold = float(np.max(np.abs(D)))
    if d_hold > 0.0:
        where = (
            "a sampled controller holds it"
            if sc.control.sampled
            else f"{engine} does not integrate it implicitly with these settings"
        )
        why.append(
            f"the law's velocity feedback (|D| up to {d_hold:.3g} N m s/rad) is held "
            f"explicitly over each step ({where})"
        )
    hint = getattr(sim, "divergence_hint", None)
    if hint is not None and hint():
        why.append(hint())
    return "".join(f"; {w}" for w in why)


def first_sample_damping(ctrl, e_first) -> np.ndarray | None:
    """:func:`law_damping` at the first sample ``e_first`` (ClosedLoop.evaluate's dict), for a
    diverged run's reason; None without one, or where the law fails there (a diagnostic only)."""
    if e_first is None:
        return None
    try:
        return law_damping(ctrl, e_first["u"], e_first["g"], e_first["tau"])
    except Exception:  # the reason leaves it out
        return None
