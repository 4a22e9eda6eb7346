"""The loops a scenario can be integrated by, and ``run_scenario`` on a backend label.

Engines (``backends``: denoc, pinocchio, mujoco, pybullet, plug-ins) and loops are two axes.  A
*loop* is how a scenario is integrated:

* ``shared``: scipy's ODE solvers with located contact events, on any engine's plant
  (:func:`scenarios.loops.shared.run_shared`);
* ``compiled``: the whole closed loop in numba, on the denoc kernels
  (:func:`scenarios.compiled.run_compiled`, docs/compiled.md);
* ``native``: the engine steps itself with its own integrator and contact, the controller
  sampled (:func:`scenarios.loops.native.run_native`, docs/native.md).

A *backend label* names one (engine, loop) pair: the engine's name for the shared loop
(``pinocchio``) and ``ENGINE-LOOP`` otherwise (``denoc-compiled``).  :data:`LOOPS` is data: a new
loop (e.g. engines stepping themselves) is one more :class:`LoopSpec`, and every command that
takes ``--backend`` (run, matrix, check, bench) finds its labels through
:func:`resolve_backends`.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal

from ..result import RunResult

#: the loop whose labels are bare engine names
DEFAULT_LOOP = "shared"


@dataclass(frozen=True)
class LoopSpec:
    """One way of integrating a scenario.

    ``runner``: ``"module:function"``, called as ``f(scenario, engine, label, *, wall_limit_s)``
    and returning a :class:`scenarios.RunResult` (never raising for engine errors or
    divergence).  ``engines``: the engines it runs on (None: every engine).  ``warm_up``:
    ``"module:function"`` returning seconds, a one-off cost (a JIT compile) a command pays once
    before its runs, announced with ``warm_up_message`` when it takes long.
    ``per_call_dynamics``: whether its labels have per-call dynamics of their own (check and
    bench time and compare plants call by call; only the shared loop, whose labels are the
    engines themselves: a loop that reuses an engine's plant in another integrator has none).
    ``speedup_reference``: the report quotes the other runs' CPU time over this loop's runs.
    ``own_stepping``: the engine steps itself (its integrator, its contact): the report's
    section "Each engine's own simulator" shows these runs.
    """

    name: str
    description: str
    runner: str
    engines: tuple[str, ...] | None = None
    warm_up: str | None = None
    warm_up_message: str = ""
    #: runs on the engines that step themselves (a backends.stepper.Stepper in the registry,
    #: plug-ins included) rather than on a fixed list
    needs_stepper: bool = False
    #: the warm-up function is called with the run's labels of this loop (a loop whose
    #: engines have one-off costs of their own warms only those that run)
    warm_up_takes_labels: bool = False
    per_call_dynamics: bool = False
    speedup_reference: bool = False
    own_stepping: bool = False

    def supports(self, engine: str) -> bool:
        if self.engines is not None and engine not in self.engines:
            return False
        if self.needs_stepper:
            from backends import native_engines

            return engine in native_engines()
        return True

    def label(self, engine: str) -> str:
        """The backend label of ``engine`` in this loop."""
        return engine if self.name == DEFAULT_LOOP else f"{engine}-{self.name}"


LOOPS: dict[str, LoopSpec] = {
    s.name: s
    for s in (
        LoopSpec(
            "shared",
            "scipy's ODE solvers with located contact events, on the engine's plant",
            "scenarios.loops.shared:run_shared",
            per_call_dynamics=True,
        ),
        LoopSpec(
            "compiled",
            "the whole closed loop in numba on the denoc kernels",
            "scenarios.loops:_run_compiled",
            engines=("denoc",),
            warm_up="scenarios.compiled:warm_up",
            warm_up_message="compiling the {labels} loop (numba; cached after the first time)",
            per_call_dynamics=False,
            speedup_reference=True,
        ),
        LoopSpec(
            "native",
            "the engine's own time stepping and contact, the controller sampled (docs/native.md)",
            "scenarios.loops.native:run_native",
            needs_stepper=True,
            warm_up="scenarios.loops:_warm_native",
            warm_up_message="compiling MuJoCo's native driver (numba; cached after the first time)",
            warm_up_takes_labels=True,
            own_stepping=True,
        ),
    )
}


def _warm_native(labels: list[str] | None = None) -> float:
    """The native loop's one-off cost: MuJoCo's compiled driver, where mujoco-native runs."""
    if labels is not None and "mujoco-native" not in labels:
        return 0.0
    from .native.mujoco_lean import warm_up as warm

    return warm()


def _run_compiled(
    scenario, engine: str, label: str, *, wall_limit_s: float | None = None
) -> RunResult:
    from .. import compiled

    res = compiled.run_compiled(scenario, wall_limit_s=wall_limit_s)
    res.backend = label
    return res


@dataclass(frozen=True)
class Backend:
    """A resolved backend label: the engine and the loop it names."""

    label: str
    engine: str
    loop: str

    @property
    def loop_spec(self) -> LoopSpec:
        return LOOPS[self.loop]


class BackendError(ValueError):
    """A backend name that cannot be used (unknown, not installed, wrong kind): exit code 2.
    The message is one line naming the backend and what to do."""


def all_labels() -> dict[str, Backend]:
    """Every label of every registered engine (installed or not), engines in registry order,
    each engine's loops in :data:`LOOPS` order."""
    from backends import engine_specs

    out: dict[str, Backend] = {}
    for engine in engine_specs():
        for loop in LOOPS.values():
            if loop.supports(engine):
                out.setdefault(loop.label(engine), Backend(loop.label(engine), engine, loop.name))
    return out


def engine_loops() -> dict[str, list[str]]:
    """engine -> the loops it supports (for ``denoc-bench list``)."""
    from backends import engine_specs

    return {e: [n for n, lp in LOOPS.items() if lp.supports(e)] for e in engine_specs()}


def parse_label(label: str) -> Backend | None:
    """The (engine, loop) of a label, None when no registered engine and loop make it."""
    return all_labels().get(label)


def available_labels(purpose: Literal["run", "dynamics"] = "run") -> list[str]:
    """The labels whose engine is installed (``purpose`` "dynamics": those with per-call
    dynamics only)."""
    from backends import available_engines

    avail = set(available_engines())
    return [
        b.label
        for b in all_labels().values()
        if b.engine in avail and (purpose == "run" or b.loop_spec.per_call_dynamics)
    ]


def resolve_backends(
    names: Iterable[str] = (), *, purpose: Literal["run", "dynamics"] = "run"
) -> list[Backend]:
    """The backends ``names`` ask for, checked; without names every available one.

    ``purpose`` "run" (run, matrix): any label.  "dynamics" (check, bench): labels with
    per-call dynamics of their own, i.e. engines; a label of a loop without them (a compiled
    label) is refused with the reason.  Raises :class:`BackendError` for an unknown name, a
    missing engine (naming the pip extra) or a refused label.  Duplicates are dropped, the
    order is kept.
    """
    from backends import unavailable_reason

    if purpose not in ("run", "dynamics"):
        raise ValueError(f"purpose must be 'run' or 'dynamics', got {purpose!r}")
    names = list(dict.fromkeys(names))
    labels = all_labels()
    if not names:
        return [labels[lab] for lab in available_labels(purpose)]
    avail = set(available_labels("run"))
    out = []
    for name in names:
        b = labels.get(name)
        if b is None:
            known = [
                lab
                for lab, x in labels.items()
                if purpose == "run" or x.loop_spec.per_call_dynamics
            ]
            raise BackendError(f"unknown backend '{name}'; known: {', '.join(known)}")
        spec = b.loop_spec
        if purpose == "dynamics" and not spec.per_call_dynamics:
            raise BackendError(
                f"'{name}' is not an engine: it runs the {b.engine} plant in the {b.loop} loop "
                f"({spec.description}), so it has no per-call dynamics of its own; compare it "
                "with `denoc-bench matrix` instead (its speed is the matrix's CPU time per "
                "scenario)"
            )
        if name not in avail:
            raise BackendError(
                f"backend '{name}' is not available here: {unavailable_reason(b.engine)}"
            )
        out.append(b)
    return out


def _resolve(ref: str):
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


def warm_up(labels: Iterable[str], announce=None) -> dict[str, float]:
    """Run the one-off warm-up of every loop among ``labels`` once, before any run; returns
    loop -> seconds.  ``announce(message, run)``: a callable that wraps ``run()`` (a status
    line on the terminal); default: just run it.  A failure is left for the runs to report
    (each then records it)."""
    by_loop: dict[str, list[str]] = {}
    for lab in labels:
        b = parse_label(lab)
        if b is not None and b.loop_spec.warm_up:
            by_loop.setdefault(b.loop, []).append(lab)
    out = {}
    for loop, labs in by_loop.items():
        spec = LOOPS[loop]
        msg = spec.warm_up_message.format(labels=", ".join(labs), loop=loop)
        fn = _resolve(spec.warm_up)
        if spec.warm_up_takes_labels:  # warms what these labels need only
            fn = functools.partial(fn, labs)
        try:
            out[loop] = float(announce(msg, fn) if announce is not None else fn())
        except Exception:  # each run of the loop then records the error itself
            continue
    return out


def run_scenario(scenario, backend: str, *, wall_limit_s: float | None = None) -> RunResult:
    """Simulate ``scenario`` on ``backend`` (a label: ``pinocchio``, ``denoc-compiled``);
    never raises for engine errors or divergence (an unknown or missing engine is a run with
    status "error").  The loop is the label's (:data:`LOOPS`); every loop gives the same
    trajectory columns and stats (the compiled loop: ``plant_s`` NaN, docs/compiled.md)."""
    b = parse_label(backend)
    engine, loop = (b.engine, b.loop) if b is not None else (backend, DEFAULT_LOOP)
    return _resolve(LOOPS[loop].runner)(scenario, engine, backend, wall_limit_s=wall_limit_s)


__all__ = [
    "DEFAULT_LOOP",
    "LOOPS",
    "Backend",
    "BackendError",
    "LoopSpec",
    "all_labels",
    "available_labels",
    "engine_loops",
    "parse_label",
    "resolve_backends",
    "run_scenario",
    "warm_up",
]
