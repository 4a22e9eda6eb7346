"""The shared loop: scipy's ODE solvers with located contact events, on any engine's plant.

    M qdd + h + g = tau + J^T w_E,   tau = tau_law + g_hat(q) - K_vq qd,   w_E = [0; f]

integrated by one of scipy's ODE solvers (RK45 = Dormand-Prince as MATLAB's ode45, DOP853,
Radau, BDF, LSODA) stepped by :func:`scenarios.events.drive`, so that every engine sees the same
integrator.  Contact onset and loss are located as events and the integration restarts there
with the new contact mode, as Simulink's zero-crossing detection does; hybrid control switches
its selection matrix with the contact mode.

A sampled controller (``[control] rate_hz`` > 0, scenarios/format/native_table.py) is a sample event
at each instant k / rate_hz: the integration restarts there (segment by segment, as at a
breakpoint), the law is evaluated once at the new state, and its torque tau_law + g_hat(q_k)
and state rates are held over the period (zero-order hold); K_vq qd stays continuous.  A
contact event inside a period restarts the solver without a new sample.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..controllers import ControlInput
from ..events import SAMPLE_TOL, Stop, drive, new_progress, sample_times
from ..kernels.control import held_torque, hold_torque
from ..result import RunResult, build_result, columns, flag_warnings


class ClosedLoop:
    """The right-hand side of the closed loop for one scenario on one plant."""

    def __init__(self, sc, plant, wall_limit_s: float) -> None:
        self.sc, self.plant = sc, plant
        self.ctrl = sc.make_controller()
        self.ctrl.label = sc.controller  # errors name the law as the scenario file does
        self.n = plant.dof
        self.nz = len(self.ctrl.states())
        self.mode = False
        self.plant_s = 0.0
        self.nrhs = 0
        self.flags: dict[str, float] = {}
        self._t_wall0 = time.perf_counter()
        self._wall_limit = wall_limit_s
        #: the held (tau_law + g_hat (n,), state rates (nz,)) of a sampled controller; None:
        #: continuous (or before the first sample)
        self.held: tuple[np.ndarray, np.ndarray] | None = None

    def sample(self, t: float, y: np.ndarray, mode: bool, fc: np.ndarray | None = None):
        """Evaluate the law at (t, y) and hold its torque (less the continuous K_vq qd) and
        state rates until the next sample; returns :meth:`evaluate`'s dict."""
        self.held = None
        e = self.evaluate(t, y, mode, fc)
        held = np.empty(self.n)
        hold_torque(e["tau"], self.ctrl.Kvq, e["qd"], held)  # tau_law + g_hat(q_k)
        self.held = (held, e["zdot"].copy())
        return e

    def evaluate(self, t: float, y: np.ndarray, mode: bool, fc: np.ndarray | None = None):
        """All quantities at (t, y) in contact mode ``mode``: a dict (docs in run_scenario).

        ``fc`` (6,): the contact force on the end-effector and its rate, [f (N); df/dt (N/s)],
        where the caller senses it itself (the native loop's engine contact); None: the
        bench's plane of eq 18 at the plant's end-effector state."""
        n, p = self.n, self.plant
        # scipy's finite-difference Jacobians pass strided columns; engines want contiguous
        y = np.ascontiguousarray(y, dtype=float)
        q, qd, z = y[:n], y[n : 2 * n], y[2 * n :]
        t0 = time.perf_counter()
        T = p.ee_pose(q)
        J = p.jacobian(q)
        g = p.gravity_torques(q)
        self.plant_s += time.perf_counter() - t0
        task = self.sc.task
        x, full = task.pose(T)
        Ja, rpy_sing = task.jacobian(J, full[:3])
        v = J[3:] @ qd
        if fc is None:
            fc = self.sc.plane.contact_force(t, T[:3, 3], v, mode)  # [f; spring rate]
        f = fc[:3]
        w_E = np.concatenate([np.zeros(3), f])
        w_s, w_s_dot = task.sensed(fc)
        u = ControlInput(t, q, qd, x, Ja @ qd, Ja, w_s, w_s_dot, mode, z)
        if self.held is None:
            tau, zdot = self.ctrl.torque(u, g)
        else:  # sampled: the held torque, the joint damping continuous
            tau, zdot = np.empty(n), self.held[1]
            held_torque(self.held[0], self.ctrl.Kvq, qd, tau)
        if rpy_sing:
            u.flags.add("rpy_singular")
        for fl in u.flags:
            self.flags.setdefault(fl, t)
        return {
            "q": q,
            "qd": qd,
            "z": z,
            "T": T,
            "J": J,
            "full": full,
            "f": f,
            "w_E": w_E,
            "tau": tau,
            "zdot": zdot,
            "u": u,  # the law's input and the gravity torque: the native loop linearises the law
            "g": g,
        }

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        self.nrhs += 1
        if time.perf_counter() - self._t_wall0 > self._wall_limit:
            raise Stop("error", f"wall-clock limit {self._wall_limit:g} s exceeded")
        if not np.all(np.isfinite(y)):
            raise Stop("diverged", "non-finite state")
        e = self.evaluate(t, y, self.mode)
        t0 = time.perf_counter()
        qdd = self.plant.forward_dynamics(e["q"], e["qd"], e["tau"] + e["J"].T @ e["w_E"])
        self.plant_s += time.perf_counter() - t0
        return np.concatenate([e["qd"], qdd, e["zdot"]])

    def gap(self, t: float, y: np.ndarray) -> float:
        t0 = time.perf_counter()
        T = self.plant.ee_pose(y[: self.n])
        self.plant_s += time.perf_counter() - t0
        return self.sc.plane.penetration(t, T[:3, 3])


def _solver_class(method: str):
    import scipy.integrate as si

    return getattr(si, method)


def run_shared(
    scenario, engine: str, label: str, *, wall_limit_s: float | None = None
) -> RunResult:
    """Simulate ``scenario`` on ``engine``'s plant in the shared loop; never raises for engine
    errors or divergence.  ``label`` is the backend label the result carries.

    The trajectory holds uniform samples every ``output.dt`` s up to where the run stopped
    (columns in docs/scenarios.md).  ``stats``: sim_s (simulated time reached), cpu_s, wall_s,
    steps (accepted), rhs_evals (every right-hand side call, finite-difference Jacobians
    included), plant_s (s inside plant calls), contact_t (first onset, NaN if none),
    peak_force and final_force (N, norm of the contact force over the samples / at the last).
    """
    import pandas as pd

    from backends import make_plant

    sc = scenario
    wall_limit = wall_limit_s if wall_limit_s is not None else sc.integrator.wall_limit_s
    cpu0, wall0 = time.process_time(), time.perf_counter()
    status, reason = "ok", ""
    warnings: list[str] = []
    rows: list[np.ndarray] = []
    loop = None
    engine_version = ""
    progress = new_progress()
    try:
        plant = make_plant(engine, sc.robot_model)
        engine_version = str(getattr(plant, "engine_version", ""))
        loop = ClosedLoop(sc, plant, wall_limit)
        it = sc.integrator
        cls = _solver_class(it.method)

        def record(tk: float, yk: np.ndarray, mode: bool) -> None:
            e = loop.evaluate(tk, yk, mode)
            s_plane = sc.plane.motion.position(tk)
            rows.append(
                np.concatenate(
                    [
                        [tk],
                        e["q"],
                        e["qd"],
                        e["tau"],
                        e["full"][3:],
                        e["full"][:3],
                        e["f"],
                        [s_plane, 1.0 if mode else 0.0],
                        e["z"],
                    ]
                )
            )

        t_samples = sample_times(sc.control.rate_hz, sc.duration)
        next_sample = [0]

        def new_solver(t: float, y: np.ndarray, t_bound: float, mode: bool):
            loop.mode = mode
            k = next_sample[0]
            if k < len(t_samples) and t >= t_samples[k] - SAMPLE_TOL:  # a sample instant
                loop.sample(t, y, mode)
                next_sample[0] = k + 1
            kw: dict[str, Any] = {"rtol": it.rtol, "atol": it.atol, "max_step": it.max_step}
            if it.first_step is not None:
                kw["first_step"] = min(it.first_step, t_bound - t)
            return cls(loop.rhs, t, y, t_bound, **kw)

        y0 = np.concatenate([sc.q0, sc.qd0, loop.ctrl.initial_state()])
        drive(
            new_solver,
            loop.gap,
            record,
            y0,
            plant.dof,
            sc.duration,
            sc.dt_out,
            sorted([*sc.plane.motion.breakpoints(), *t_samples[1:]]),
            it.max_events,
            it.max_joint_rate,
            progress,
        )
    except Stop as stop:
        status, reason = stop.status, stop.reason
        if "t =" not in reason:
            reason = f"{reason} at t = {progress['t']:.6g} s"
    except Exception as exc:  # an engine error must not escape: it is recorded
        import traceback

        from ..controllers import LawError

        status, reason = "error", f"{type(exc).__name__}: {exc} (at t = {progress['t']:.6g} s)"
        if isinstance(exc, LawError):  # names the law, its file and line, and the time
            reason = str(exc)
        elif isinstance(exc, ValueError) and "non-finite" in str(exc):
            status = "diverged"
        progress["traceback"] = traceback.format_exc()
    cpu_s, wall_s = time.process_time() - cpu0, time.perf_counter() - wall0

    n = sc.robot_model.dof
    states = loop.ctrl.states() if loop is not None else []
    cols = columns(n, states)
    traj = pd.DataFrame(np.array(rows) if rows else np.zeros((0, len(cols))), columns=cols)
    if loop is not None:
        warnings += flag_warnings(loop.flags, sc.setup.sigma_min)
    timing = {
        "cpu_s": cpu_s,
        "wall_s": wall_s,
        "steps": progress["steps"],
        "rhs_evals": loop.nrhs if loop is not None else 0,
        "jac_evals": progress["jac_evals"],
        "lu_decompositions": progress["lu_decompositions"],
        "plant_s": loop.plant_s if loop is not None else 0.0,
    }
    res = build_result(
        sc,
        label,
        engine_version,
        status,
        reason,
        traj,
        progress["events"],
        warnings,
        timing,
        sc.integrator.method,
    )
    res.traceback = progress.get("traceback", "")
    return res
