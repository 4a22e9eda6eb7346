"""The agreement gate: every backend must agree with the reference (denoc) within tolerances.

Tolerances are data: :data:`DEFAULT_PROFILE` (reports/verdict/tolerance_profile.toml) gives one
upper bound per summary quantity, and a user TOML file of the same shape overrides any of them::

    [default]                       # every scenario, every backend
    dev_ee_max = 1e-6               # m
    [backend.pybullet]              # one backend, every scenario
    dev_f_max = 5e-2                # N
    [scenario."rp-hybrid"]          # one scenario, every backend
    dev_f_max = 1e-1
    [scenario."rp-hybrid".backend.mujoco]   # one pair
    dev_f_max = 2e-1

The most specific entry wins (pair, then scenario, then backend, then default); a quantity that no
level names is not gated.  A run whose status is not ``ok`` fails the gate, and so does a missing
deviation (NaN: no reference run to compare with); a ``skipped`` run (a loop that cannot run the
scenario, with its reason) is neither a pass nor a failure: it is listed.

A table may also name the status a run is *measured* to end with, ``status = "diverged"``
(the native loop on a scenario its engine cannot step, docs/native.md): that run then passes
its status check only with exactly that status (and has no deviations to check); ending ``ok``
or otherwise fails it, so the profile is re-measured rather than silently outgrown.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from reports.verdict.summary import REFERENCE

DEFAULT_PROFILE = Path(__file__).with_name("tolerance_profile.toml")


class ToleranceError(ValueError):
    """A bad tolerance file. ``str()`` reads ``FILE: FIELD: PROBLEM``."""

    def __init__(self, source: str | Path, field: str, problem: str) -> None:
        self.source, self.field, self.problem = str(source), field, problem
        super().__init__(f"{self.source}: {field}: {problem}")


def gated_quantities() -> list[str]:
    """The summary columns a profile may bound: the dev_* deviations from the reference."""
    from reports.verdict.summary import SUMMARY_COLUMNS

    return [c for c in SUMMARY_COLUMNS if c.startswith("dev_")]


@dataclass
class Profile:
    """Tolerances by level; each level maps quantity -> upper bound (units of the quantity)."""

    default: dict[str, float]
    backend: dict[str, dict[str, float]]
    scenario: dict[str, dict[str, float]]
    pair: dict[tuple[str, str], dict[str, float]]
    sources: list[str]
    #: level -> the status a run is measured to end with (see the module doc), by the same
    #: keys as the bounds: "default", backend name, scenario name, (scenario, backend)
    status: dict = None  # type: ignore[assignment]
    #: level -> the verdict a run is recorded with ("disagrees": a known disagreement of the
    #: library, which the gate passes while its deviations stay within the record), same keys
    verdict: dict = None  # type: ignore[assignment]
    #: True for the shipped profile: its entries are the library's regression record and
    #: apply to the library's scenarios only; ``user`` is the user's file merged into it
    library_only: bool = False
    user: Profile | None = None

    def __post_init__(self) -> None:
        if self.status is None:
            self.status = {}
        if self.verdict is None:
            self.verdict = {}

    def for_scenario(self, scenario: str, library: set[str] | None) -> Profile:
        """The profile that applies to ``scenario``: all of it for a library scenario (or when
        ``library`` is None), else only the user's file (none: an empty profile)."""
        if not self.library_only or library is None or scenario in library:
            return self
        return self.user if self.user is not None else Profile({}, {}, {}, {}, [])

    def expected_verdict(self, scenario: str, backend: str) -> str:
        """The verdict the profile records for the run ("agrees" unless a level names one)."""
        for key in ((scenario, backend), ("scenario", scenario), ("backend", backend)):
            if key in self.verdict:
                return self.verdict[key]
        return "agrees"

    def expected_status(self, scenario: str, backend: str) -> str:
        """The status the run should end with ("ok" unless a level names another)."""
        for key in ((scenario, backend), ("scenario", scenario), ("backend", backend)):
            if key in self.status:
                return self.status[key]
        return "ok"

    def bounds(self, scenario: str, backend: str) -> dict[str, float]:
        """quantity -> bound for one (scenario, backend), most specific level winning."""
        out = dict(self.default)
        out.update(self.backend.get(backend, {}))
        out.update(self.scenario.get(scenario, {}))
        out.update(self.pair.get((scenario, backend), {}))
        return out

    def merged(self, other: Profile) -> Profile:
        """This profile overridden entry by entry by ``other``."""

        def merge(a: dict, b: dict) -> dict:
            out = {k: dict(v) for k, v in a.items()}
            for k, v in b.items():
                out.setdefault(k, {}).update(v)
            return out

        return Profile(
            default={**self.default, **other.default},
            backend=merge(self.backend, other.backend),
            scenario=merge(self.scenario, other.scenario),
            pair=merge(self.pair, other.pair),
            sources=self.sources + other.sources,
            status={**self.status, **other.status},
            verdict={**self.verdict, **other.verdict},
            library_only=self.library_only,
            user=other if self.user is None else self.user.merged(other),
        )


def _status(src: str, where: str, table, into: dict, key) -> None:
    """Move a table's ``status`` entry into ``into[key]``, checked."""
    from reports.verdict.summary import STATUSES

    if not isinstance(table, dict) or "status" not in table:
        return
    v = table.pop("status")
    if v not in STATUSES or v == "skipped":
        allowed = [x for x in STATUSES if x != "skipped"]
        raise ToleranceError(src, f"{where}.status", f"must be one of {allowed}, got {v!r}")
    into[key] = v


def _verdict(src: str, where: str, table, into: dict, key) -> None:
    """Move a table's ``verdict`` entry into ``into[key]``, checked (only "disagrees": a
    known disagreement of the library; docs/reports.md)."""
    if not isinstance(table, dict) or "verdict" not in table:
        return
    v = table.pop("verdict")
    if v != "disagrees":
        raise ToleranceError(src, f"{where}.verdict", f"must be 'disagrees', got {v!r}")
    into[key] = v


def _quantities(src: str, where: str, table, known: list[str]) -> dict[str, float]:
    if not isinstance(table, dict):
        raise ToleranceError(src, where, f"must be a table of quantity = bound, got {table!r}")
    out = {}
    for k, v in table.items():
        field = f"{where}.{k}"
        if k not in known:
            raise ToleranceError(src, field, f"unknown quantity; known: {', '.join(known)}")
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ToleranceError(src, field, f"must be a number, got {v!r}")
        if math.isnan(v) or v < 0:
            raise ToleranceError(src, field, f"must be a non-negative bound, got {v!r}")
        out[k] = float(v)
    return out


def parse_profile(data: dict, source: str | Path = "<profile>") -> Profile:
    """A Profile from parsed TOML; raises :class:`ToleranceError` naming the bad field."""
    src = str(source)
    known = gated_quantities()
    allowed = {"default", "backend", "scenario"}
    for k in data:
        if k not in allowed:
            raise ToleranceError(src, k, f"unknown section; expected one of {sorted(allowed)}")
    default = _quantities(src, "default", data.get("default", {}), known)
    backend = {}
    bt = data.get("backend", {})
    if not isinstance(bt, dict):
        raise ToleranceError(src, "backend", "must be a table of [backend.NAME] tables")
    status: dict = {}
    verdict: dict = {}
    for name, tab in bt.items():
        tab = dict(tab) if isinstance(tab, dict) else tab
        _status(src, f"backend.{name}", tab, status, ("backend", name))
        _verdict(src, f"backend.{name}", tab, verdict, ("backend", name))
        backend[name] = _quantities(src, f"backend.{name}", tab, known)
    scenario, pair = {}, {}
    st = data.get("scenario", {})
    if not isinstance(st, dict):
        raise ToleranceError(src, "scenario", "must be a table of [scenario.NAME] tables")
    for name, tab in st.items():
        if not isinstance(tab, dict):
            raise ToleranceError(src, f"scenario.{name}", f"must be a table, got {tab!r}")
        tab = dict(tab)
        sub = tab.pop("backend", {})
        _status(src, f"scenario.{name}", tab, status, ("scenario", name))
        _verdict(src, f"scenario.{name}", tab, verdict, ("scenario", name))
        scenario[name] = _quantities(src, f"scenario.{name}", tab, known)
        if not isinstance(sub, dict):
            raise ToleranceError(src, f"scenario.{name}.backend", "must be a table of tables")
        for b, btab in sub.items():
            btab = dict(btab) if isinstance(btab, dict) else btab
            _status(src, f"scenario.{name}.backend.{b}", btab, status, (name, b))
            _verdict(src, f"scenario.{name}.backend.{b}", btab, verdict, (name, b))
            pair[(name, b)] = _quantities(src, f"scenario.{name}.backend.{b}", btab, known)
    return Profile(default, backend, scenario, pair, [src], status, verdict)


def load_profile(path: str | Path | None = None) -> Profile:
    """The default profile, overridden by the TOML file ``path`` when given."""
    base = _read(DEFAULT_PROFILE)
    if path is None:
        return base
    return base.merged(_read(Path(path)))


def _read(path: Path) -> Profile:
    from denoc.limits import load_toml_file

    if not path.exists():
        raise ToleranceError(path, "(file)", "no such file")

    # size-limited, UTF-8, depth-safe (denoc.limits)
    def error(field: str, problem: str) -> ToleranceError:
        if field == "TOML":  # this file's own wording, kept: "(syntax): not valid TOML"
            return ToleranceError(path, "(syntax)", f"not valid TOML: {problem}")
        return ToleranceError(path, f"({field})", problem)

    data = load_toml_file(path, error)
    profile = parse_profile(data, path)
    profile.library_only = Path(path).resolve() == DEFAULT_PROFILE.resolve()
    return profile


def library_names() -> set[str]:
    """The names of the library's scenarios (the shipped profile's regression record is
    theirs)."""
    from scenarios.format.library import list_scenarios

    return {str(s["name"]) for s in list_scenarios()}


@dataclass(frozen=True)
class Check:
    """One gate check of one run: ``quantity`` is a dev_* column or 'status'; ``passed`` is
    None for a skipped run (neither a pass nor a failure)."""

    scenario: str
    backend: str
    quantity: str
    value: float | str
    bound: float | None
    passed: bool | None
    message: str

    @property
    def skipped(self) -> bool:
        return self.passed is None


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def evaluate(summary, profile: Profile, library: set[str] | None = None) -> list[Check]:
    """Every check of every summary row (a DataFrame with the summary columns); ``library``:
    the library's scenario names (default :func:`library_names`), to which the shipped
    profile applies."""
    if library is None and profile.library_only:
        library = library_names()
    checks: list[Check] = []
    for row in summary.to_dict("records"):
        checks += run_checks(row, profile, library)
    return checks


def _text(v) -> str:
    return "" if v is None or (isinstance(v, float) and math.isnan(v)) else str(v)


def run_checks(row: dict, profile: Profile, library: set[str] | None) -> list[Check]:
    """The checks of one summary row: its status (against a recorded divergence), its verdict
    (when the row has one; against a recorded disagreement) and the regression record's
    bounds on its deviations (the profile that applies to its scenario)."""
    sc, be = str(row["scenario"]), str(row["backend"])
    p = profile.for_scenario(sc, library)
    status = str(row.get("status"))
    ok = status == "ok"
    reason = _text(row.get("reason"))
    if status == "skipped":
        msg = f"skipped: {reason}".rstrip(": ")
        return [Check(sc, be, "status", status, None, None, msg)]
    checks: list[Check] = []
    expected = p.expected_status(sc, be)
    if expected != "ok":  # measured to end so (the native loop's divergences)
        passed = status == expected
        msg = (
            f"{status} as measured (profile): {reason}".rstrip(": ")
            if passed
            else f"status {status}, the profile expects {expected}: re-measure it"
        )
        return [Check(sc, be, "status", status, None, passed, msg)]
    checks.append(
        Check(
            sc,
            be,
            "status",
            status,
            None,
            ok,
            "ok" if ok else f"status {status}: {reason}".rstrip(": "),
        )
    )
    if not ok:
        return checks
    verdict = _text(row.get("verdict"))
    if verdict and be != REFERENCE:
        why = _text(row.get("verdict_reason"))
        if verdict == "agrees":
            checks.append(Check(sc, be, "verdict", verdict, None, True, "agrees"))
        elif verdict == "disagrees" and p.expected_verdict(sc, be) == "disagrees":
            msg = f"disagrees as the profile records: {why}".rstrip(": ")
            checks.append(Check(sc, be, "verdict", verdict, None, True, msg))
        else:
            checks.append(Check(sc, be, "verdict", verdict, None, False, f"{verdict}: {why}"))
    if be == REFERENCE:
        return checks
    for q, bound in p.bounds(sc, be).items():
        v = _num(row.get(q))
        if math.isnan(v):
            checks.append(Check(sc, be, q, v, bound, False, f"{q} missing (no ok reference run?)"))
            continue
        passed = v <= bound
        if passed:
            msg = f"{q} = {v:.3g} <= {bound:.3g}"
        else:
            factor = v / bound if bound > 0 else math.inf
            msg = f"{q} = {v:.3g} exceeds {bound:.3g} by {v - bound:.3g} ({factor:.3g}x)"
        checks.append(Check(sc, be, q, v, bound, passed, msg))
    return checks


def failures(checks: list[Check]) -> list[Check]:
    """The checks that failed (a skipped run is not one)."""
    return [c for c in checks if c.passed is False]


def skipped(checks: list[Check]) -> list[Check]:
    """The status checks of skipped runs."""
    return [c for c in checks if c.skipped]
