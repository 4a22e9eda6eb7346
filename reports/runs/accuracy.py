"""The speed-accuracy study: every backend across its accuracy knob, error against CPU cost
(docs/sweeps.md, "The speed-accuracy study"; after Erez, Tassa & Todorov, ICRA 2015).

Each loop has one knob and the integrators it turns (:data:`KNOBS`, a table keyed by loop
name: a loop that joins, e.g. the native loops with ``dt``, is one entry).  Each run is a
``--set`` of the scenario (``integrator.method``, the knob) executed by the matrix's executors,
and is compared with a reference computed once per scenario by the compiled loop at a tight
tolerance, chosen per scenario by trying (:data:`REFERENCES`, :func:`choose_reference`):
DOP853 at rtol 1e-12 where it runs, else Radau (implicit) at rtol 1e-12, atol 1e-12 (a stiff
scenario: the KUKA's 1e-8 s wrist time constant, on which DOP853 ends "non-finite state at t =
0 s").  The reference's own error is estimated by running it again one notch tighter
(*self-convergence*), and reported beside the errors it judges.

Errors (on the uniform output samples both runs hold; :func:`reports.verdict.summary.deviations`):
``ee_err_max`` (m) the largest end-effector position error, ``force_err_rms`` (N) the RMS of
the contact-force error, ``onset_err`` (s) the error of the first contact onset.  Cost:
``cpu_per_sim_s``, CPU seconds per simulated second; on the native loop also
``engine_cpu_per_sim_s``, the CPU inside the engine's own calls per simulated second
(:func:`reports.verdict.summary.engine_cpu_per_sim_s`; NaN on the other loops).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Knob:
    """A loop's accuracy knob: the ``--set`` key it is, its values (least accurate first), the
    methods it is turned for, and the ``--set`` key that picks the method.  ``{engine}`` in a
    key is the backend's engine, and ``methods`` may be {engine: methods}
    (:meth:`for_engine` resolves both)."""

    key: str
    name: str
    values: tuple[float, ...]
    methods: tuple[str, ...] | dict[str, tuple[str, ...]]
    #: the --set key that picks the method ({engine: key} where it differs; "" where the
    #: method is not a setting: one integrator)
    method_key: str | dict[str, str] = "integrator.method"

    def for_engine(self, engine: str) -> Knob:
        """This knob for one engine (its keys and methods), or the knob itself."""
        import dataclasses

        methods = self.methods.get(engine, ()) if isinstance(self.methods, dict) else self.methods
        mk = self.method_key
        mk = mk.get(engine, "") if isinstance(mk, dict) else mk
        return dataclasses.replace(
            self, key=self.key.format(engine=engine), method_key=mk.format(engine=engine),
            methods=tuple(methods),
        )  # fmt: skip

    def overrides(self, method: str, value: float) -> tuple[tuple[str, str], ...]:
        pairs = [(self.key, repr(value))]
        if self.method_key:
            pairs.insert(0, (self.method_key, f'"{method}"'))
        if self.name == "rtol":
            # atol scaled with rtol at the library files' ratio (rtol 1e-8, atol 1e-10): the
            # absolute part matters only for states below 1 % of 1 (m, rad, m/s)
            pairs.append(("integrator.atol", repr(float(f"{value * ATOL_RATIO:.6g}"))))
        return tuple(pairs)


ATOL_RATIO = 1e-2


def _native_integrators() -> tuple[dict[str, tuple[str, ...]], dict[str, str]]:
    """({engine: its integrators}, {engine: the key that picks one}) of the native loop; an
    engine whose integrator is not a setting (PyBullet's one) turns dt only."""
    from scenarios.format.native_table import native_steppers

    steppers = native_steppers()
    keys = {e: "native.{engine}.integrator" for e, c in steppers.items()
            if len(c.integrators) > 1}  # fmt: skip
    return {e: c.integrators for e, c in steppers.items()}, keys


RTOLS = tuple(10.0**-k for k in range(3, 11))  # 1e-3 .. 1e-10
#: the knob of each loop (scenarios.loops.LOOPS' names).  The compiled loop ports RK45, RK23,
#: DOP853 and Radau (BDF and LSODA would run as Radau there: not repeated).  The native loop
#: turns each engine's own step over 1e-2 .. 1e-5 s for each of its integrators
#: (scenarios/format/native_table.py); a loop that joins is one more entry
KNOBS: dict[str, Knob] = {
    "native": Knob(
        "native.{engine}.dt",
        "dt",
        (1e-2, 1e-3, 1e-4, 1e-5),
        _native_integrators()[0],
        method_key=_native_integrators()[1],
    ),
    "shared": Knob(
        "integrator.rtol", "rtol", RTOLS, ("RK45", "DOP853", "RK23", "Radau", "BDF", "LSODA")
    ),
    "compiled": Knob("integrator.rtol", "rtol", RTOLS, ("RK45", "DOP853", "RK23", "Radau")),
}


#: the reference and its self-convergence check: the compiled loop
def _compiled_label() -> str:
    from scenarios.loops import LOOPS

    return LOOPS["compiled"].label("denoc")


REFERENCE_BACKEND = _compiled_label()  # denoc on the compiled loop


@dataclass(frozen=True)
class Reference:
    """One way of computing a scenario's reference: the compiled loop with ``method`` at
    (``rtol``, ``atol``), and its self-convergence check one notch tighter (``check_rtol``,
    ``check_atol``)."""

    method: str
    rtol: float
    atol: float
    check_rtol: float
    check_atol: float

    def overrides(self, check: bool = False) -> tuple[tuple[str, str], ...]:
        """The ``--set`` pairs of the reference run (``check``: of its check)."""
        rtol, atol = (self.check_rtol, self.check_atol) if check else (self.rtol, self.atol)
        return (("integrator.method", f'"{self.method}"'), ("integrator.rtol", f"{rtol:g}"),
                ("integrator.atol", f"{atol:g}"))  # fmt: skip

    def describe(self, check: bool = False) -> str:
        rtol, atol = (self.check_rtol, self.check_atol) if check else (self.rtol, self.atol)
        return f"{self.method} rtol {rtol:g}, atol {atol:g}"


#: the references tried for each scenario, in order; the first whose run and check both end
#: ok is the scenario's reference.  DOP853 (order 8, explicit): the most accurate per cost on
#: a non-stiff scenario (every RP scenario).  Radau (order 5, implicit): a stiff one, where an
#: explicit method cannot start (the KUKA's K_vq on its 1e-5 kg m^2 wrist, a 1e-8 s time
#: constant: DOP853 ends "non-finite state at t = 0 s" within 3 ms of CPU, so the try costs
#: nothing).  Radau's atol is 1e-12, not rtol / 100: at rest the KUKA's wrist accelerations are
#: round-off amplified by the 1e-5 kg m^2 link, and a smaller atol makes Radau chase that noise
#: (kuka-stiffness, compiled loop: atol 1e-12 44 k steps, 2.1 s CPU; 1e-13 0.5 M steps,
#: 15 s; 1e-14 3.9 M steps, 142 s).  Measured on kuka-stiffness: the rtol/atol 1e-12 run is
#: 1.1e-13 m (end effector) and 3.7e-10 N (force RMS) from the atol 1e-14 one (docs/sweeps.md)
REFERENCES = (
    Reference("DOP853", 1e-12, 1e-14, 1e-13, 1e-15),
    Reference("Radau", 1e-12, 1e-12, 1e-13, 1e-13),
)
#: the wall-clock limit of a reference run and its check (s) at least: a point past
#: ``--wall-limit`` is a failed point on the chart, but the reference must finish (DOP853 at
#: rtol 1e-13 on kuka-impedance: 52 s wall at load 2.7 on 2 cores)
REFERENCE_WALL_LIMIT_S = 300.0
#: the first reference's --set pairs (the names the study had before its choice per scenario)
REFERENCE = REFERENCES[0].overrides()
REFERENCE_CHECK = REFERENCES[0].overrides(check=True)
ERRORS = ("ee_err_max", "force_err_rms", "onset_err")
#: columns added after the first study tables: a table written before lacks them (read as NaN)
LATER_COLUMNS = ("engine_cpu_per_sim_s",)
UNITS = {"ee_err_max": "m", "force_err_rms": "N", "onset_err": "s"}
LEVELS = (1e-3, 1e-6, 1e-9)
COLUMNS = [
    "scenario",
    "backend",
    "method",
    "knob",
    "value",
    *ERRORS,
    "cpu_per_sim_s",
    "status",
    "reason",
    "atol",
    "cpu_s",
    "sim_s",
    "steps",
    # the engine's own CPU per simulated second (native loop; NaN elsewhere): after the rest
    "engine_cpu_per_sim_s",
]


def knob_of(label: str) -> Knob | None:
    """The knob of backend ``label``'s loop, for its engine (None: the loop has none in
    :data:`KNOBS`)."""
    from scenarios.loops import parse_label

    b = parse_label(label)
    k = KNOBS.get(b.loop) if b is not None else None
    return k.for_engine(b.engine) if k is not None else None


def errors(traj, contact_t: float, ref, ref_contact_t: float) -> dict[str, float]:
    """The three errors of a run's trajectory against the reference's (NaN where a run left no
    sample); onset NaN when either never touched."""
    from reports.verdict.summary import deviations

    d = deviations(traj, ref)
    onset = abs(contact_t - ref_contact_t)
    return {
        "ee_err_max": d["dev_ee_max"],
        "force_err_rms": d["dev_f_rms"],
        "onset_err": onset if math.isfinite(onset) else math.nan,
    }


def pareto(cost: np.ndarray, err: np.ndarray) -> np.ndarray:
    """Mask of the points no other point beats in both cost and error (finite points only)."""
    cost, err = np.asarray(cost, float), np.asarray(err, float)
    ok = np.isfinite(cost) & np.isfinite(err)
    mask = np.zeros(len(cost), dtype=bool)
    best = math.inf
    for i in sorted(np.flatnonzero(ok), key=lambda i: (cost[i], err[i])):
        if err[i] < best:
            mask[i] = True
            best = err[i]
    return mask


def cheapest(df, measure: str, level: float):
    """The ok row with the lowest cpu_per_sim_s whose ``measure`` is at most ``level``, or None."""
    ok = df[(df["status"] == "ok") & (df[measure] <= level)]
    if not len(ok):
        return None
    return ok.loc[ok["cpu_per_sim_s"].idxmin()]


def choose_reference(name: str, run) -> tuple[Reference, dict, dict, list[dict]]:
    """The reference of scenario ``name``: the first of :data:`REFERENCES` whose run and check
    both end ok.  ``run(pairs_list)`` runs the scenario on :data:`REFERENCE_BACKEND` once for
    each tuple of ``--set`` pairs in ``pairs_list`` (the reference and its check: they may run
    side by side) and returns their outcomes (``{"record": RunRecord, "csv": ...}``) in order.

    Returns (the reference, its outcome, its check's outcome, the references tried before it:
    ``{"method", "rtol", "atol", "run", "status", "reason"}`` each, ``run`` "reference" or
    "check").  Raises :class:`reports.errors.UserError` naming every try when none ends ok.
    """
    from reports.errors import UserError

    tried: list[dict] = []
    for ref in REFERENCES:
        outcome, check = run([ref.overrides(), ref.overrides(check=True)])
        if outcome["record"].ok and check["record"].ok:
            return ref, outcome, check, tried
        which = "reference" if not outcome["record"].ok else "check"
        rec = outcome["record"] if which == "reference" else check["record"]
        rtol, atol = (ref.check_rtol, ref.check_atol) if which == "check" else (ref.rtol, ref.atol)
        tried.append({"method": ref.method, "rtol": rtol, "atol": atol, "run": which,
                      "status": rec.status, "reason": rec.reason})  # fmt: skip
    why = {(t["status"], t["reason"]) for t in tried}
    if len(why) == 1:  # the same end each time (a law the compiled loop cannot run): said once
        ((status, reason),) = why
        what = " and ".join(
            f"{t['method']} ({'its check at ' if t['run'] == 'check' else ''}rtol {t['rtol']:g})"
            for t in tried
        )
        raise UserError(
            f"{name}: no reference run ({REFERENCE_BACKEND}) ended ok: {what} each ended "
            f"{status}: {reason}"
        )
    raise UserError(
        f"{name}: no reference run ({REFERENCE_BACKEND}) ended ok: "
        + "; ".join(tried_text(t) for t in tried)
    )


def tried_text(t: dict) -> str:
    """One line of a reference tried and refused: its method, tolerances, and how it ended."""
    what = "its check at " if t["run"] == "check" else ""
    return (
        f"{t['method']} ({what}rtol {t['rtol']:g}, atol {t['atol']:g}) ended {t['status']}: "
        f"{t['reason']}"
    )
