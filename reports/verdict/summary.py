"""One summary row per run: what ran, how it ended, its cost, and its deviation from denoc.

The deviations ``dev_*`` compare a run's uniform samples with the denoc backend's run of the
same scenario (the reference): joint positions q (rad or m, max over joints), end-effector
position (norm, m) and contact force (norm, N); max and rms over the common samples.  They are
NaN when there is no reference (or it is the reference itself: then 0).

After them (issue 11; docs/native.md): ``contact_t_err`` (s, the run's first contact onset
less the reference's), ``max_penetration`` (m, the end-effector point's deepest penetration of
the plane: over the output samples, over every engine step on the native loop),
``force_err_final`` (N, the final contact force less the reference's) and ``cpu_per_sim_s``
(CPU seconds per simulated second).  The reference of a native run is the same denoc run: the
scenario, and so its control rate, is the same.

Last (issue 20): ``engine_cpu_per_sim_s`` (CPU seconds inside the engine's own calls per
simulated second, ``plant_s / sim_s``) on a loop where the engine steps itself (the native
loop, :attr:`scenarios.loops.LoopSpec.own_stepping`), whose driver measures ``plant_s`` as the
engine's CPU; NaN on every other loop: the compiled loop has no engine time of its own
(``plant_s`` NaN) and the shared loop's ``plant_s`` is the wall time inside its Plant calls
(the Python adapters' checks included), not an engine's own CPU.  ``cpu_per_sim_s`` less it is
the bench's own per-step work (the sampled controller, the driver, the outputs).
"""

from __future__ import annotations

import math

import numpy as np

#: the backend label every deviation is measured against
REFERENCE = "denoc"
#: statuses a run can end with; ``skipped``: the loop cannot run this scenario (a plug-in law
#: without a compiled kernel) and says why; neither a pass nor a failure
STATUSES = ("ok", "diverged", "error", "skipped")

#: the run's own stats, copied from its record (sweep.csv carries them too)
STAT_COLUMNS = (
    "sim_s",
    "cpu_s",
    "wall_s",
    "steps",
    "rhs_evals",
    "plant_s",
    "contact_t",
    "peak_force",
    "final_force",
)
_DEV = ("dev_q_max", "dev_q_rms", "dev_ee_max", "dev_ee_rms", "dev_f_max", "dev_f_rms")
_PAPER = (
    "paper_contact_t",
    "paper_peak_force",
    "paper_final_force",
    "paper_cpu_denoc_s",
    "paper_cpu_simmechanics_s",
)

SUMMARY_COLUMNS = [
    "scenario",
    "robot",
    "controller",
    "backend",
    "engine",
    "loop",
    "engine_version",
    "status",
    "reason",
    *STAT_COLUMNS,
    *_DEV,
    *_PAPER,
    "method",
    "warnings",
    "contact_t_err",
    "max_penetration",
    "force_err_final",
    "cpu_per_sim_s",
    # the verdict (issue 21; reports/verdict/verdict.py): after every earlier column
    "verdict",
    "bound_ee",
    "bound_f",
    "bound_q",
    "verdict_reason",
    # the engine's own CPU per simulated second (issue 20): after every earlier column
    "engine_cpu_per_sim_s",
]


def deviations(traj, ref) -> dict[str, float]:
    """dev_* of trajectory ``traj`` against ``ref`` (DataFrames with the trajectory columns).

    Only the samples both hold are compared (a run that stopped early is compared up to there).
    """
    out = dict.fromkeys(_DEV, math.nan)
    if ref is None or traj is None or len(traj) == 0 or len(ref) == 0:
        return out
    k = min(len(traj), len(ref))
    if not np.allclose(traj["t"].to_numpy()[:k], ref["t"].to_numpy()[:k], rtol=0, atol=1e-9):
        return out
    qcols = [c for c in ref.columns if c.startswith("q") and c[1:].isdigit()]
    dq = np.abs(traj[qcols].to_numpy()[:k] - ref[qcols].to_numpy()[:k]).max(axis=1)
    dee = np.linalg.norm(
        traj[["ee_x", "ee_y", "ee_z"]].to_numpy()[:k]
        - ref[["ee_x", "ee_y", "ee_z"]].to_numpy()[:k],
        axis=1,
    )
    df = np.linalg.norm(
        traj[["f_x", "f_y", "f_z"]].to_numpy()[:k] - ref[["f_x", "f_y", "f_z"]].to_numpy()[:k],
        axis=1,
    )
    for name, d in (("q", dq), ("ee", dee), ("f", df)):
        out[f"dev_{name}_max"] = float(np.max(d))
        out[f"dev_{name}_rms"] = float(np.sqrt(np.mean(d * d)))
    return out


def summary_row(record, trajectory, reference_trajectory, reference=None) -> dict:
    """The summary row (keys :data:`SUMMARY_COLUMNS`) of a :class:`reports.runs.record.RunRecord`.

    ``trajectory``: the run's trajectory DataFrame (None when it left none);
    ``reference_trajectory``: the denoc run's trajectory of the same scenario, or None;
    ``reference``: that run's record (for the onset and final-force errors), or None.
    The verdict columns are left empty (:func:`reports.verdict.verdict.with_verdict` fills
    them).  The paper's numbers come from the record (the scenario file's ``[paper]`` table).
    """
    s = record.stats
    row = {
        "scenario": record.scenario,
        "robot": record.robot,
        "controller": record.controller,
        "backend": record.backend,
        "engine": record.engine,
        "loop": record.loop,
        "engine_version": record.engine_version,
        "status": record.status,
        "reason": record.reason,
    }
    for k in STAT_COLUMNS:
        row[k] = s.get(k, math.nan)
    row.update(deviations(trajectory, reference_trajectory))
    paper = record.paper or {}
    for k in _PAPER:
        v = paper.get(k)
        row[k] = math.nan if v is None else v
    row["method"] = s.get("method", "")
    row["warnings"] = "; ".join(record.warnings)
    rs = reference.stats if reference is not None else {}
    row["contact_t_err"] = _num(s.get("contact_t")) - _num(rs.get("contact_t"))
    row["max_penetration"] = _num(s.get("max_penetration"))
    row["force_err_final"] = _num(s.get("final_force")) - _num(rs.get("final_force"))
    sim_s = _num(s.get("sim_s"))
    row["cpu_per_sim_s"] = _num(s.get("cpu_s")) / sim_s if sim_s > 0 else math.nan
    row["engine_cpu_per_sim_s"] = engine_cpu_per_sim_s(record.loop, s)
    return row


def engine_cpu_per_sim_s(loop: str, stats: dict) -> float:
    """CPU seconds inside the engine's own calls per simulated second (``plant_s / sim_s``) of
    a run of ``loop`` with ``stats``; NaN where the loop does not step the engine itself (the
    shared and compiled loops: module docstring), where ``plant_s`` is missing or the run
    simulated no time."""
    from scenarios.loops import LOOPS

    spec = LOOPS.get(str(loop))
    sim_s = _num(stats.get("sim_s"))
    if spec is None or not spec.own_stepping or not sim_s > 0:
        return math.nan
    return _num(stats.get("plant_s")) / sim_s


def _num(x) -> float:
    """A stat as a float (None, missing: NaN)."""
    return math.nan if x is None else float(x)


def summary_csv(rows: list[dict]) -> str:
    """CSV text of summary rows, columns in :data:`SUMMARY_COLUMNS` order."""
    import pandas as pd

    return pd.DataFrame(rows, columns=SUMMARY_COLUMNS).to_csv(index=False)
