"""The verdict of a run: does it agree with the reference (denoc) within the bounds derived for
it (reports/verdict/bounds.py), and the counts by verdict that the terminal, the report and the
gate share (docs/reports.md, "Verdicts").

Verdicts (the summary's ``verdict`` column, exactly these words):

* ``agrees``: every deviation from the reference stays within its derived bound at every
  sample (and within the regression record of the tolerance profile, where one applies);
* ``disagrees``: a deviation passes its bound, or the derived bound itself passes its cap
  (1 cm, a quarter of the reference's peak force: the setting is too coarse to judge);
* ``diverged``, ``error``: the run ended so (its status);
* ``skipped``: the loop cannot do the run (status ``skipped``);
* ``unchecked``: the folder holds no ok reference run of the scenario.
"""

from __future__ import annotations

import math

import numpy as np

VERDICTS = ("agrees", "disagrees", "diverged", "error", "skipped", "unchecked")
#: the columns the verdict adds to summary.csv, in order (after the existing ones)
VERDICT_COLUMNS = ("verdict", "bound_ee", "bound_f", "bound_q", "verdict_reason")

_TRIPLES = (
    ("q", "bound_q", "rad or m", None),
    ("ee", "bound_ee", "m", ("ee_x", "ee_y", "ee_z")),
    ("f", "bound_f", "N", ("f_x", "f_y", "f_z")),
)


def verdict_counts(summary) -> dict[str, int]:
    """Runs by verdict, every verdict present (0 when none), in :data:`VERDICTS` order; a
    summary without the column (written before verdicts) counts each run by its status
    (``ok`` as ``unchecked``)."""
    counts = dict.fromkeys(VERDICTS, 0)
    if summary is None or len(summary) == 0:
        return counts
    if "verdict" in summary.columns:
        col = summary["verdict"].astype(str)
    else:
        col = summary["status"].astype(str).replace({"ok": "unchecked"})
    for v in col:
        counts[v if v in counts else "unchecked"] += 1
    return counts


def counts_text(counts: dict[str, int]) -> str:
    """``N runs: A agrees, B disagrees, C diverged, D error, E skipped, F unchecked``."""
    n = sum(counts.values())
    body = ", ".join(f"{counts.get(v, 0)} {v}" for v in VERDICTS)
    return f"{n} run{'' if n == 1 else 's'}: {body}"


def _dev_arrays(traj, ref, n: int) -> dict[str, np.ndarray] | None:
    k = min(len(traj), len(ref))
    if k == 0:
        return None
    if not np.allclose(traj["t"].to_numpy()[:k], ref["t"].to_numpy()[:k], rtol=0, atol=1e-9):
        return None
    qcols = [f"q{i + 1}" for i in range(n)]
    out = {"q": np.abs(traj[qcols].to_numpy()[:k] - ref[qcols].to_numpy()[:k]).max(axis=1)}
    for name, _, _, cols in _TRIPLES[1:]:
        out[name] = np.linalg.norm(
            traj[list(cols)].to_numpy()[:k] - ref[list(cols)].to_numpy()[:k], axis=1
        )
    return out


class Judge:
    """Judges the runs of one output folder; caches each scenario's reference quantities
    (the scenario loaded again from its record: its source file and ``--set`` overrides)."""

    def __init__(self) -> None:
        self._refs: dict[tuple, object] = {}

    def _reference(self, record, ref_traj):
        from reports.verdict.bounds import Reference
        from scenarios.format.overrides import format_value, load_with_overrides

        sets = tuple(
            f"{k}={format_value(v)}" for k, v in (getattr(record, "overrides", None) or {}).items()
        )
        key = (record.dir, record.source or record.scenario, sets)
        if key not in self._refs:
            sc = load_with_overrides(record.source or record.scenario, list(sets))
            self._refs[key] = Reference(ref_traj, sc)
        return self._refs[key]

    def judge(self, record, traj, ref_traj) -> dict:
        """The verdict columns (:data:`VERDICT_COLUMNS`) of ``record`` from its derived bounds
        alone (the regression record is :func:`apply_record`'s)."""
        from reports.verdict.bounds import derive
        from reports.verdict.summary import REFERENCE

        out = {"verdict": "", "bound_ee": math.nan, "bound_f": math.nan, "bound_q": math.nan}
        out["verdict_reason"] = ""
        status = record.status
        if status in ("diverged", "error", "skipped"):
            out["verdict"] = status
            out["verdict_reason"] = record.reason
            return out
        if ref_traj is None or len(ref_traj) == 0:
            out["verdict"] = "unchecked"
            out["verdict_reason"] = "no ok reference (denoc) run of this scenario in the folder"
            return out
        try:
            ref = self._reference(record, ref_traj)
        except Exception as exc:  # noqa: BLE001 - a scenario that no longer loads: unchecked
            out["verdict"] = "unchecked"
            out["verdict_reason"] = f"its scenario no longer loads: {exc}"
            return out
        b = derive(ref, record.loop or "shared", record.engine or record.backend)
        out["bound_q"], out["bound_ee"], out["bound_f"] = b.q_max, b.ee_max, b.f_max
        if record.backend == REFERENCE:
            out["verdict"] = "agrees"
            out["verdict_reason"] = "the reference"
            return out
        if b.too_coarse:
            out["verdict"] = "disagrees"
            out["verdict_reason"] = b.too_coarse
            return out
        devs = None if traj is None else _dev_arrays(traj, ref_traj, len(ref.r))
        if devs is None:
            out["verdict"] = "unchecked"
            out["verdict_reason"] = "its samples are not the reference's (no common time grid)"
            return out
        worst = None
        for name, _col, unit, _ in _TRIPLES:
            d = devs[name]
            bound = getattr(b, name)[: len(d)]
            if not np.all(np.isfinite(d)):
                worst = (math.inf, f"dev_{name} is not finite", name)
                break
            ratio = d / bound
            j = int(np.argmax(ratio))
            if ratio[j] > 1.0 and (worst is None or ratio[j] > worst[0]):
                term = max(b.terms.items(), key=lambda kv: kv[1][0 if name != "f" else 1])[0]
                worst = (
                    float(ratio[j]),
                    f"dev_{name} = {d[j]:.3g} {unit} at t = {ref.t[j]:.4g} s passes its bound "
                    f"{bound[j]:.3g} {unit} ({ratio[j]:.3g}x; largest term: {term})",
                    name,
                )
        if worst is not None:
            out["verdict"] = "disagrees"
            out["verdict_reason"] = worst[1]
        else:
            out["verdict"] = "agrees"
            out["verdict_reason"] = ""
        return out


def apply_record(row: dict, profile, library: set[str]) -> dict:
    """The verdict of a summary ``row`` after the tolerance profile's regression record:
    a run that fails a check of :func:`reports.verdict.gate.evaluate` (a bound it exceeds,
    ending ok where a divergence is recorded) disagrees, with that check's message.  The
    default profile applies to the library's scenarios (``library``: their names); a user's
    file to every scenario it names."""
    from reports.verdict.gate import run_checks

    v = str(row.get("verdict") or "")
    if v in ("skipped", "error", "unchecked", "") or profile is None:
        return row
    bad = [
        c
        for c in run_checks(row, profile, library)
        if c.passed is False and c.quantity != "verdict"
    ]
    if not bad:
        return row
    if v == "diverged":
        return row  # a divergence no record expects: the gate fails it by its status
    row = dict(row)
    row["verdict"] = "disagrees"
    msg = "; ".join(c.message for c in bad)
    prev = row.get("verdict_reason") or ""
    row["verdict_reason"] = f"{msg} (tolerance profile){'; ' + prev if prev else ''}"
    return row


def with_verdict(
    row: dict, record, traj, ref_traj, judge: Judge, profile, library: set[str]
) -> dict:
    """A summary row (:func:`reports.verdict.summary.summary_row`) with its verdict columns:
    ``judge``'s derived verdict, then the regression record of ``profile``."""
    row = dict(row)
    row.update(judge.judge(record, traj, ref_traj))
    return apply_record(row, profile, library)
