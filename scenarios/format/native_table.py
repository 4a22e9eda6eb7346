"""The ``[control]`` and ``[native]`` tables of a scenario (docs/scenarios.md, docs/native.md).

    [control]
    rate_hz = 1000.0            # the controller's sample rate; 0 or absent: continuous

    [native]
    contact = "engine"          # or "bench", for every engine (default "engine")
    [native.mujoco]
    dt = 1e-4                   # s, the engine's own time step
    integrator = "implicitfast" # Euler | implicitfast | RK4
    contact = "bench"           # overrides the table's for this engine
    [native.pybullet]
    dt = 1e-4
    substeps = 1
    [native.drake]
    integrator = "discrete"     # runge_kutta3 | radau3 | implicit_euler | discrete
    discrete_solver = "sap"     # or "tamsi": the discrete plant's contact solver

A sampled controller (rate_hz > 0) is a digital one: at each sample instant k / rate_hz it reads
the state and evaluates the law; the torque tau_law + g_hat(q_k) is held until the next sample
(zero-order hold) and the law's states advance by the rate held over the period (forward
Euler).  The joint damping K_vq qd stays continuous: it is the drive's inner velocity loop,
which no sampled loop at these rates could realise (KUKA wrist: a 1e-8 s time constant).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from scenarios.format._parse import Table

#: the native loop's engines and the integrators each offers (first: the default)
NATIVE_INTEGRATORS: dict[str, tuple[str, ...]] = {
    "mujoco": ("implicitfast", "Euler", "RK4"),
    "pybullet": ("semi-implicit Euler",),
    "drake": ("runge_kutta3", "radau3", "implicit_euler", "discrete"),
}
CONTACT_MODES = ("engine", "bench")
#: the settings each engine has besides dt and contact (another is an unknown field)
ENGINE_KEYS = {
    "mujoco": ("integrator",),
    "pybullet": ("substeps",),
    "drake": ("integrator", "accuracy", "discrete_solver"),
}
#: Drake's discrete contact solvers (first: the default, Drake's own); the continuous
#: integrators ignore the key, as ``discrete`` ignores ``accuracy`` (docs/native.md)
DISCRETE_SOLVERS = ("sap", "tamsi")
#: the default engine time step (s) of each engine (docs/native.md says why)
DEFAULT_DT = {"mujoco": 1e-4, "pybullet": 1e-4, "drake": 1e-4}
#: the default target accuracy of Drake's error-controlled integrators
DEFAULT_ACCURACY = 1e-6


@dataclass(frozen=True)
class Control:
    """``[control]``: ``rate_hz`` the controller's sample rate (Hz), 0 = continuous."""

    rate_hz: float = 0.0

    @property
    def sampled(self) -> bool:
        return self.rate_hz > 0.0

    @property
    def period(self) -> float:
        """The sample period (s); inf for a continuous controller."""
        return 1.0 / self.rate_hz if self.rate_hz > 0.0 else math.inf


@dataclass(frozen=True)
class NativeEngine:
    """One engine's settings in the native loop (``[native.ENGINE]``).

    ``dt`` (s) the engine's step; ``integrator`` one of :data:`NATIVE_INTEGRATORS`;
    ``accuracy`` the target accuracy of an error-controlled integrator (Drake);
    ``substeps`` engine sub-steps per step (PyBullet); ``contact`` "engine" or "bench";
    ``discrete_solver`` the discrete plant's contact solver, one of :data:`DISCRETE_SOLVERS`
    (Drake with ``integrator = "discrete"``).
    """

    dt: float
    integrator: str
    accuracy: float = DEFAULT_ACCURACY
    substeps: int = 1
    contact: str = "engine"
    discrete_solver: str = DISCRETE_SOLVERS[0]


@dataclass(frozen=True)
class Native:
    """``[native]``: the settings of each engine (defaults where the scenario is silent)."""

    engines: dict[str, NativeEngine] = field(default_factory=dict)

    def of(self, engine: str) -> NativeEngine:
        if engine in self.engines:
            return self.engines[engine]
        return NativeEngine(DEFAULT_DT[engine], NATIVE_INTEGRATORS[engine][0])


def parse_control(top: Table, duration: float | None = None) -> Control:
    """``[control]``; with ``duration`` (s) the control samples it implies are bounded
    (scenarios/format/work.py)."""
    t = top.table("control", required=False)
    rate = t.number("rate_hz", 0.0, nonnegative=True)
    if duration is not None:
        from scenarios.format.work import CONTROL_STEPS, check_work

        check_work(
            t,
            "rate_hz",
            duration * rate,
            CONTROL_STEPS,
            f"control samples (duration {duration:g} s x rate_hz {rate:g})",
        )
    t.check_unknown()
    return Control(rate)


def _steps_per(t: Table, key: str, period: float, dt: float, what: str) -> None:
    """Refuse a step ``dt`` that does not divide ``period`` (to 1e-9 relative)."""
    k = round(period / dt)
    if k < 1 or abs(k * dt - period) > 1e-9 * period:
        raise t.error(key, f"must divide {what} ({period:g} s), got {dt:g} s")


def parse_native(
    top: Table, control: Control, dt_out: float, duration: float | None = None
) -> Native:
    """``[native]``; an engine step the scenario gives must divide the control period and the
    output step, so that samples and outputs fall on engine steps; with ``duration`` (s) the
    engine steps it implies are bounded (scenarios/format/work.py)."""
    t = top.table("native", required=False)
    contact = t.string("contact", "engine", choices=CONTACT_MODES)
    engines = {}
    for eng, integrators in NATIVE_INTEGRATORS.items():
        et = t.table(eng, required=False)
        dt = et.number("dt", DEFAULT_DT[eng], positive=True)
        if duration is not None and et.has("dt"):
            from scenarios.format.work import NATIVE_STEPS, check_work

            check_work(
                et,
                "dt",
                duration / dt,
                NATIVE_STEPS,
                f"engine steps (duration {duration:g} s / dt {dt:g} s)",
            )
        if et.has("dt"):  # a default that does not divide them: the nearest steps serve
            _steps_per(et, "dt", dt_out, dt, "output.dt")
            if control.sampled:
                _steps_per(et, "dt", control.period, dt, "the control period 1 / control.rate_hz")
        keys = ENGINE_KEYS[eng]
        integ = integrators[0]
        if "integrator" in keys:
            integ = et.string("integrator", integrators[0], choices=integrators)
        acc = (
            et.number("accuracy", DEFAULT_ACCURACY, positive=True)
            if "accuracy" in keys
            else (DEFAULT_ACCURACY)
        )
        sub = et.number("substeps", 1, positive=True) if "substeps" in keys else 1
        if sub != int(sub):
            raise et.error("substeps", f"must be a whole number, got {sub!r}")
        solver = DISCRETE_SOLVERS[0]
        if "discrete_solver" in keys:
            solver = et.string("discrete_solver", solver, choices=DISCRETE_SOLVERS)
        c = et.string("contact", contact, choices=CONTACT_MODES)
        et.check_unknown()
        engines[eng] = NativeEngine(dt, integ, acc, int(sub), c, solver)
    t.check_unknown()
    return Native(engines)
