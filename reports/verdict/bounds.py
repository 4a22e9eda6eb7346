"""Bounds derived for one run: how far it may deviate from the reference (denoc) because of
what its loop is known to get wrong, evaluated on this run (docs/reports.md, "Verdicts").

Every bound is a per-sample array over the reference's output samples (max over a window of
one sample either side, so that a rate between two samples is not missed) for the three
deviations of :func:`reports.verdict.summary.deviations`: joint values q (rad or m, max over
joints), end-effector position (m) and contact force (N).  The terms, by loop:

* shared and compiled (an adaptive integrator at ``rtol``, ``atol``): two runs of the same
  method and tolerances on plants that differ by rounding take the same steps, and part only
  where the step controller's accept/reject test parts them, by at most one step's local
  error, which the controller keeps below ``atol + rtol |x_i|``; a stable force loop does not
  amplify it.  So joint i is within ``e_i = atol + rtol max|q_i|`` (``qd`` likewise), the
  end-effector within ``sum_i r_i e_i`` (``r_i`` = max over the samples of the Jacobian's
  column norm, m/rad, 1 for a prismatic joint) and the force, in contact, within
  ``K_E de + (c_E + c_t) dv + rtol * peak``.
* native (the engine steps itself at ``dt``): a zero-order hold delays the law by dt / 2 (no
  term when the scenario's controller is sampled: the reference holds it too) and a
  first-order fixed step adds a local error (dt^2 / 2) x'', a further dt / 2 of the rate; so
  each quantity lags by ``lag`` and ``|x(t) - x_ref(t)| <= max |dx/dt| * lag``, the maximum
  over the samples so far (an error made at the impact persists), with the reference's own
  rates: |v_ee| = |J_p(q) qd| and |df/dt| (the larger of the samples' finite difference and
  K_E |dpen/dt| + c_E |d2pen/dt2| in contact).  An error-controlled integrator (Drake's
  continuous ones) has no step lag and adds its ``accuracy`` as the shared loop's tolerance.
  Then each engine's contact-model term (engine contact only):

  - MuJoCo: the regulariser's virtual mass ``d / (1 - d) m_n`` (d the impedance 1e-3, m_n the
    end-effector's apparent mass along the normal, 1 / (n^T J_p M^-1 J_p^T n)) times the
    reference's normal acceleration: the force MuJoCo's soft contact leaves out;
  - PyBullet: the implicit spring-damper solved over a step damps the contact mode
    omega = sqrt(K_E / m_n) by omega^2 dt^2 / 2 a step, over the half period of an impact
    (pi / (omega dt) steps) at most (pi / 2) omega dt of the peak force;
  - Drake: point contact with K_E in series with the box's 1e18 N/m (K_E^2 / 1e18) and no
    dissipation (exact), and for the discrete plant (SAP, implicit in the velocity) the
    implicit damping term of PyBullet's.

  A force error at the contact is a penetration error: ``b_f / K_E`` joins the end-effector's
  bound while in contact.  Every bound has a rounding floor of ``ROUNDING (1 + scale)``.

A bound is never looser than :data:`CAP_EE` on the end-effector or a quarter of the
reference's peak force (:data:`CAP_F_SHARE`): where the derived bound is larger, the verdict
is ``disagrees`` and names the term and the setting to change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: the loosest bound a verdict accepts on the end-effector (m)
CAP_EE = 1e-2
#: the loosest bound on the contact force, as a share of the reference's peak force
CAP_F_SHARE = 0.25
#: MuJoCo's contact impedance d of the engine contact (backends/mujoco_native.py)
MUJOCO_IMPEDANCE = 1e-3
#: relative rounding floor of every bound (the engines' own arithmetic, double precision)
ROUNDING = 1e-12
#: the stiffness of Drake's box and Bullet's plane body in the engine contact (N/m)
RIGID = 1e18
#: fixed-step engine integrators (first order in the contact); others are error-controlled
ERROR_CONTROLLED = {"drake": ("runge_kutta3", "radau3", "implicit_euler")}


@dataclass
class Bounds:
    """Per-sample bounds (arrays over the reference's samples) and the terms that make them.

    ``q`` rad or m, ``ee`` m, ``f`` N; ``terms``: name -> (ee bound m, f bound N) of each term
    at its largest, for the reasons; ``too_coarse``: a sentence when a derived bound passes
    its cap (the run cannot be judged at this setting), else ''."""

    q: np.ndarray
    ee: np.ndarray
    f: np.ndarray
    terms: dict[str, tuple[float, float]] = field(default_factory=dict)
    too_coarse: str = ""
    cap_ee: float = CAP_EE
    cap_f: float = math.inf

    @property
    def q_max(self) -> float:
        return float(np.max(self.q)) if len(self.q) else math.nan

    @property
    def ee_max(self) -> float:
        return float(np.max(self.ee)) if len(self.ee) else math.nan

    @property
    def f_max(self) -> float:
        return float(np.max(self.f)) if len(self.f) else math.nan


class Reference:
    """The reference run's quantities a bound is made of, computed once per scenario.

    ``traj`` the reference's trajectory DataFrame, ``scenario`` the loaded Scenario (its robot,
    plane, integrator).  Arrays over the samples: ``t`` (s), ``q``, ``qd`` (k, n), ``r`` (n,)
    the Jacobian's largest column norms (m/rad or 1), ``v_ee`` (k,) |J_p qd| (m/s), ``fdot``
    (k,) |df/dt| (N/s), ``contact`` (k,) bool, ``m_n`` (k,) apparent mass along the normal
    (kg), ``a_n`` (k,) |d2pen/dt2| (m/s^2), ``peak_f`` (N)."""

    def __init__(self, traj, scenario) -> None:
        from denoc.robot import Robot

        self.scenario = sc = scenario
        n = sc.robot_model.dof
        self.t = t = traj["t"].to_numpy(dtype=float)
        self.q = traj[[f"q{i + 1}" for i in range(n)]].to_numpy(dtype=float)
        self.qd = traj[[f"qd{i + 1}" for i in range(n)]].to_numpy(dtype=float)
        self.ee = ee = traj[["ee_x", "ee_y", "ee_z"]].to_numpy(dtype=float)
        f = traj[["f_x", "f_y", "f_z"]].to_numpy(dtype=float)
        robot = Robot(sc.robot_model)
        nrm = sc.plane.normal
        k = len(t)
        s = traj["plane_pos"].to_numpy(dtype=float)
        pen = ee @ nrm - s
        self.contact = pen > 0.0
        near_contact = _widen(self.contact)
        cols = np.zeros((k, n))
        v = np.zeros((k, 3))
        m_n = np.full(k, math.inf)  # needed in contact only (the engines' contact terms)
        for j in range(k):
            Jp = robot.jacobian(self.q[j])[3:]
            cols[j] = np.linalg.norm(Jp, axis=0)
            v[j] = Jp @ self.qd[j]
            if near_contact[j]:
                w = Jp.T @ nrm
                inv = float(w @ np.linalg.solve(robot.mass_matrix(self.q[j]), w))
                m_n[j] = 1.0 / inv if inv > 0 else math.inf
        self.r = cols.max(axis=0) if k else np.zeros(n)
        self.v_ee = np.linalg.norm(v, axis=1)
        sdot = np.array([sc.plane.motion.velocity(x) for x in t])
        pen_dot = v @ nrm - sdot
        self.m_n = m_n
        fn = np.linalg.norm(f, axis=1)
        self.peak_f = float(np.max(fn)) if k else 0.0
        dt = np.diff(t) if k > 1 else np.ones(0)
        fd = np.zeros(k)
        ad = np.zeros(k)
        if k > 1:
            rate = np.linalg.norm(np.diff(f, axis=0), axis=1) / dt
            fd[1:] = rate
            fd[:-1] = np.maximum(fd[:-1], rate)
            acc = np.abs(np.diff(pen_dot)) / dt
            ad[1:] = acc
            ad[:-1] = np.maximum(ad[:-1], acc)
        self.a_n = ad
        # in contact (and at the sample before onset) the spring and damper set the rate
        near = _widen(self.contact)
        K, c = sc.plane.stiffness, sc.plane.damping
        spring = np.where(near, K * np.abs(pen_dot) + c * ad, 0.0)
        self.fdot = np.maximum(fd, spring)
        self.near = near


def _widen(a: np.ndarray) -> np.ndarray:
    """The window max over one sample either side (bool or float arrays)."""
    if len(a) < 2:
        return a.copy()
    out = a.copy()
    out[1:] = np.maximum(out[1:], a[:-1])
    out[:-1] = np.maximum(out[:-1], a[1:])
    return out


def derive(ref: Reference, loop: str, engine: str) -> Bounds:
    """The bounds of one run on ``loop`` with ``engine`` against the reference ``ref``."""
    sc = ref.scenario
    k = len(ref.t)
    K = sc.plane.stiffness
    c_all = sc.plane.damping + sc.plane.tangential_damping
    terms: dict[str, tuple[float, float]] = {}
    b_q, b_ee, b_f = np.zeros(k), np.zeros(k), np.zeros(k)
    qmax = np.max(np.abs(ref.q), axis=0) if k else np.zeros(0)
    qdmax = np.max(np.abs(ref.qd), axis=0) if k else np.zeros(0)

    def tolerance_term(name: str, rtol: float, atol: float) -> None:
        nonlocal b_q, b_ee, b_f
        e_q = atol + rtol * qmax
        e_qd = atol + rtol * qdmax
        de = float(ref.r @ e_q)
        dv = float(ref.r @ e_qd)
        df = np.where(ref.near, K * de + c_all * dv + rtol * ref.peak_f, 0.0)
        b_q = b_q + float(np.max(e_q, initial=0.0))
        b_ee = b_ee + de
        b_f = b_f + df
        terms[name] = (de, float(np.max(df, initial=0.0)))

    if loop in ("shared", "compiled"):
        it = sc.integrator
        tolerance_term(
            f"integrator ({it.method}, rtol {it.rtol:g}, atol {it.atol:g}: one step's "
            "local error, where the two runs' steps part)",
            it.rtol,
            it.atol,
        )
    elif loop == "native":
        eng = sc.native.of(engine)
        dt = eng.dt
        controlled = eng.integrator in ERROR_CONTROLLED.get(engine, ())
        # a zero-order hold delays the law by dt / 2 (none when the reference holds it too);
        # a first-order step's local error (dt^2 / 2) x'' is a further dt / 2 of the rate
        lag = (0.0 if sc.control.sampled else 0.5 * dt) + (0.0 if controlled else 0.5 * dt)
        if lag > 0.0:
            # an error made at a step persists (a stable loop does not grow it): running max
            v = np.maximum.accumulate(_widen(ref.v_ee)) if k else np.zeros(0)
            fd = np.maximum.accumulate(_widen(ref.fdot)) if k else np.zeros(0)
            w = np.maximum.accumulate(_widen(np.abs(ref.qd).max(axis=1))) if k else v
            b_q = b_q + w * lag
            b_ee = b_ee + v * lag
            b_f = b_f + fd * lag
            what = "the hold" if controlled else "the hold and the step"
            terms[f"lag of {what} ({lag:g} s: native.{engine}.dt = {dt:g})"] = (
                float(np.max(v * lag, initial=0.0)),
                float(np.max(fd * lag, initial=0.0)),
            )
        if controlled:
            tolerance_term(
                f"{engine} {eng.integrator} at accuracy {eng.accuracy:g} "
                f"(native.{engine}.accuracy)",
                eng.accuracy,
                eng.accuracy,
            )
        if eng.contact == "engine" and ref.peak_f > 0.0:
            on = np.maximum.accumulate(ref.near) if k else ref.near
            for name, f in _contact_terms(ref, engine, eng, dt).items():
                terms[name] = (0.0, f)
                b_f = b_f + np.where(on, f, 0.0)
        if K > 0.0:
            # a force error at the contact is a penetration error of f / K_E
            extra = np.where(ref.near, b_f / K, 0.0)
            b_ee = b_ee + extra
    # the engines' own kinematics and dynamics round differently (double precision, a few
    # hundred operations): a floor under every bound, so that exact agreement is not required
    qscale = float(np.max(qmax, initial=0.0))
    eescale = float(np.max(np.linalg.norm(ref.ee, axis=1), initial=0.0)) if k else 0.0
    b_q = b_q + ROUNDING * (1.0 + qscale)
    b_ee = b_ee + ROUNDING * (1.0 + eescale)
    b_f = b_f + ROUNDING * (1.0 + ref.peak_f)
    cap_f = CAP_F_SHARE * ref.peak_f
    out = Bounds(b_q, b_ee, b_f, terms, "", CAP_EE, cap_f)
    worst_ee = max(terms.items(), key=lambda kv: kv[1][0], default=None)
    worst_f = max(terms.items(), key=lambda kv: kv[1][1], default=None)
    if worst_ee is not None and out.ee_max > CAP_EE:
        out.too_coarse = (
            f"the expected end-effector error {out.ee_max:.3g} m passes the {CAP_EE:g} m a "
            f"verdict accepts; largest term: {worst_ee[0]} = {worst_ee[1][0]:.3g} m; "
            "lower the setting it names"
        )
    elif worst_f is not None and ref.peak_f > 0.0 and out.f_max > cap_f:
        out.too_coarse = (
            f"the expected force error {out.f_max:.3g} N passes a quarter of the reference's "
            f"peak force ({cap_f:.3g} N); largest term: {worst_f[0]} = {worst_f[1][1]:.3g} N; "
            "lower the setting it names"
        )
    return out


def _contact_terms(ref: Reference, engine: str, eng, dt: float) -> dict[str, float]:
    """The engine's contact-model terms (N) by name."""
    sc = ref.scenario
    K = sc.plane.stiffness
    onset = np.flatnonzero(ref.contact)
    m_on = float(ref.m_n[onset[0]]) if len(onset) else math.inf
    omega = math.sqrt(K / m_on) if m_on > 0 and math.isfinite(m_on) else 0.0
    implicit = 0.5 * math.pi * omega * dt * ref.peak_f
    out = {}
    if engine == "mujoco":
        d = MUJOCO_IMPEDANCE
        m_a = np.where(ref.near, ref.m_n, 0.0) * ref.a_n
        f = d / (1.0 - d) * float(np.max(m_a, initial=0.0))
        out[f"contact: MuJoCo's regulariser mass (impedance {d:g})"] = f
    elif engine == "pybullet":
        out[
            f"contact: Bullet's implicit spring-damper (omega dt = {omega * dt:.3g}; "
            f"native.pybullet.dt = {dt:g})"
        ] = implicit
    elif engine == "drake":
        out["contact: Drake's point contact in series with the box"] = K * K / RIGID
        if eng.integrator == "discrete":
            out[
                f"contact: Drake's discrete plant (SAP) implicit in the velocity "
                f"(omega dt = {omega * dt:.3g}; native.drake.dt = {dt:g})"
            ] = implicit
    return out
