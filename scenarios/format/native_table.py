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
from collections.abc import Mapping
from dataclasses import dataclass, field

from scenarios.format._parse import Table

CONTACT_MODES = ("engine", "bench")


def native_steppers() -> dict:
    """engine -> its :class:`backends.stepper.Stepper` class, for every engine with one (the
    registry's: built-in, then plug-ins; a plug-in whose stepper does not import is left out
    here, its runs say why).  The engines, their integrators, settings and default steps all
    come from these classes' data: this module names no engine."""
    from backends import native_engines, stepper_class

    out = {}
    for eng in native_engines():
        try:
            out[eng] = stepper_class(eng)
        except Exception:  # an unavailable plug-in: its own runs record the reason
            continue
    return out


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

    ``dt`` (s) the engine's step; ``integrator`` one of the stepper's ``integrators``;
    ``contact`` "engine" or "bench"; ``options`` the engine's own keys (the stepper's
    ``settings``: PyBullet's ``substeps``, Drake's ``accuracy``, ...), each with its default
    where the scenario is silent, also read as attributes (``settings.substeps``).
    """

    dt: float
    integrator: str
    contact: str = "engine"
    options: Mapping[str, object] = field(default_factory=dict)

    def __getattr__(self, key: str):
        opts = self.__dict__.get("options", {})
        if key in opts:
            return opts[key]
        raise AttributeError(f"{type(self).__name__} has no setting {key!r}")


def _defaults(cls) -> dict:
    return {k: s.default for k, s in cls.settings.items()}


@dataclass(frozen=True)
class Native:
    """``[native]``: the settings of each engine (defaults where the scenario is silent)."""

    engines: dict[str, NativeEngine] = field(default_factory=dict)

    def of(self, engine: str) -> NativeEngine:
        if engine in self.engines:
            return self.engines[engine]
        from backends import stepper_class

        cls = stepper_class(engine)
        return NativeEngine(cls.default_dt, cls.integrators[0], options=_defaults(cls))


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
    for eng, cls in native_steppers().items():
        integrators = cls.integrators
        et = t.table(eng, required=False)
        dt = et.number("dt", cls.default_dt, positive=True)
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
        integ = integrators[0]
        if len(integrators) > 1:
            integ = et.string("integrator", integrators[0], choices=integrators)
        opts = {}
        for key, setting in cls.settings.items():
            if setting.kind == "choice":
                opts[key] = et.string(key, setting.default, choices=setting.choices)
            elif setting.kind == "count":
                v = et.number(key, setting.default, positive=True)
                if v != int(v):
                    raise et.error(key, f"must be a whole number, got {v!r}")
                opts[key] = int(v)
            else:
                opts[key] = et.number(key, setting.default, positive=True)
        c = et.string("contact", contact, choices=CONTACT_MODES)
        et.check_unknown()
        engines[eng] = NativeEngine(dt, integ, c, opts)
    t.check_unknown()
    return Native(engines)
