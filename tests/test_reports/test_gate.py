"""The agreement gate: tolerance profiles (data, overridable), verdicts, exit codes 0/1/2.

Unit tests of the verdict use hand-made summaries whose deviations are chosen here; the CLI tests
run `denoc-bench gate` on a small real matrix (rp-stiffness on denoc and pinocchio).
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest
from cli_helpers import cli, shared_matrix

from reports.verdict.gate import ToleranceError, evaluate, failures, load_profile, parse_profile


@pytest.fixture(scope="module")
def matrix_dir(tmp_path_factory) -> Path:
    return shared_matrix(tmp_path_factory)


def _summary(rows: list[dict]) -> pd.DataFrame:
    base = {"reason": "", "dev_q_max": 0.0, "dev_ee_max": 0.0, "dev_f_max": 0.0}
    return pd.DataFrame([{**base, **r} for r in rows])


# ---------------------------------------------------------------------------------------------
# profile


def test_default_profile_bounds_the_issue_quantities():
    p = load_profile()
    for q in ("dev_q_max", "dev_ee_max", "dev_f_max"):
        assert q in p.default and p.default[q] > 0
    # the scenarios issue's expectation at rtol 1e-8: ~1e-6 m on the EE, ~1e-2 N on the force
    assert p.default["dev_ee_max"] <= 1e-6
    assert p.default["dev_f_max"] <= 1e-2


def test_the_most_specific_level_wins():
    p = parse_profile(
        {
            "default": {"dev_f_max": 1.0},
            "backend": {"mujoco": {"dev_f_max": 2.0}},
            "scenario": {"s1": {"dev_f_max": 3.0, "backend": {"mujoco": {"dev_f_max": 4.0}}}},
        }
    )
    assert p.bounds("s0", "pinocchio")["dev_f_max"] == 1.0
    assert p.bounds("s0", "mujoco")["dev_f_max"] == 2.0
    assert p.bounds("s1", "pinocchio")["dev_f_max"] == 3.0
    assert p.bounds("s1", "mujoco")["dev_f_max"] == 4.0


def test_a_user_file_overrides_only_what_it_names(tmp_path):
    f = tmp_path / "tol.toml"
    f.write_text("[default]\ndev_f_max = 0.5\n")
    base, p = load_profile(), load_profile(f)
    assert p.default["dev_f_max"] == 0.5
    assert p.default["dev_ee_max"] == base.default["dev_ee_max"]


@pytest.mark.parametrize(
    ("text", "field", "problem"),
    [
        ("[default]\ndev_nothing = 1.0\n", "default.dev_nothing", "unknown quantity"),
        ("[default]\ndev_f_max = -1.0\n", "default.dev_f_max", "non-negative"),
        ("[default]\ndev_f_max = 'big'\n", "default.dev_f_max", "must be a number"),
        ("[default]\ndev_f_max = true\n", "default.dev_f_max", "must be a number"),
        ("[default]\ndev_f_max = nan\n", "default.dev_f_max", "non-negative"),
        ("[defaults]\ndev_f_max = 1.0\n", "defaults", "unknown section"),
        ("[backend]\nmujoco = 1.0\n", "backend.mujoco", "must be a table"),
        ("[default\ndev_f_max = 1.0\n", "(syntax)", "not valid TOML"),
        ('[backend.mujoco]\nverdict = "agrees"\n', "backend.mujoco.verdict", "'disagrees'"),
    ],
)
def test_bad_tolerance_files_name_file_field_problem(tmp_path, text, field, problem):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ToleranceError) as ei:
        load_profile(f)
    msg = str(ei.value)
    assert msg.startswith(str(f)) and field in msg and problem in msg


# ---------------------------------------------------------------------------------------------
# verdicts


def test_verdicts_on_a_hand_made_summary():
    p = parse_profile({"default": {"dev_ee_max": 1e-6, "dev_f_max": 1e-2}})
    s = _summary(
        [
            {"scenario": "a", "backend": "denoc", "status": "ok"},
            {"scenario": "a", "backend": "mujoco", "status": "ok", "dev_ee_max": 1e-6},
            {"scenario": "a", "backend": "pybullet", "status": "ok", "dev_f_max": 0.03},
            {"scenario": "a", "backend": "pinocchio", "status": "diverged", "reason": "runaway"},
            {"scenario": "b", "backend": "mujoco", "status": "ok", "dev_ee_max": math.nan},
        ]
    )
    bad = failures(evaluate(s, p))
    got = {(c.scenario, c.backend, c.quantity) for c in bad}
    # a bound is inclusive; 0.03 N is 3x 1e-2; a non-ok run fails; a missing deviation fails
    assert got == {
        ("a", "pybullet", "dev_f_max"),
        ("a", "pinocchio", "status"),
        ("b", "mujoco", "dev_ee_max"),
    }
    msg = next(c.message for c in bad if c.backend == "pybullet")
    assert "0.03" in msg and "0.01" in msg and "3x" in msg
    assert "runaway" in next(c.message for c in bad if c.quantity == "status")


def test_the_gate_is_the_verdicts_and_the_counts_are_shared():
    from reports.verdict.verdict import VERDICTS, counts_text, verdict_counts

    p = parse_profile({"scenario": {"lib": {"backend": {"pybullet-native": {
        "verdict": "disagrees", "dev_f_max": 10.0}}}}})  # fmt: skip
    rows = [
        {"scenario": "lib", "backend": "denoc", "status": "ok", "verdict": "agrees"},
        {"scenario": "lib", "backend": "mujoco", "status": "ok", "verdict": "agrees"},
        # a disagreement the profile records passes while within the record ...
        {"scenario": "lib", "backend": "pybullet-native", "status": "ok",
         "verdict": "disagrees", "dev_f_max": 9.0},
        # ... and a user's robot's disagreement fails, with its reason
        {"scenario": "arm", "backend": "mujoco-native", "status": "ok", "verdict": "disagrees",
         "verdict_reason": "dev_f = 3 N at t = 0.1 s passes its bound 1 N"},
        {"scenario": "arm", "backend": "drake", "status": "ok", "verdict": "unchecked"},
        {"scenario": "arm", "backend": "pinocchio", "status": "skipped", "verdict": "skipped"},
    ]  # fmt: skip
    s = _summary(rows)
    bad = failures(evaluate(s, p))
    assert {(c.scenario, c.backend, c.quantity) for c in bad} == {
        ("arm", "mujoco-native", "verdict"),
        ("arm", "drake", "verdict"),
    }
    assert "passes its bound 1 N" in next(c.message for c in bad if c.backend == "mujoco-native")
    # past its record, the recorded disagreement fails too
    s2 = _summary([{**rows[2], "dev_f_max": 11.0}])
    assert [c.quantity for c in failures(evaluate(s2, p))] == ["dev_f_max"]
    counts = verdict_counts(s)
    assert list(counts) == list(VERDICTS)
    assert counts_text(counts) == (
        "6 runs: 2 agrees, 2 disagrees, 0 diverged, 0 error, 1 skipped, 1 unchecked"
    )


def test_the_shipped_profile_is_the_librarys_record_only():
    # its backend level (measured on the library) does not bound a user's robot's run
    prof = load_profile()
    assert prof.library_only
    row = {"backend": "pybullet-native", "status": "ok", "verdict": "agrees", "dev_q_rms": 1e-3}
    lib = failures(evaluate(_summary([{**row, "scenario": "rp-stiffness"}]), prof))
    user = failures(evaluate(_summary([{**row, "scenario": "ur10-stiffness"}]), prof))
    # (the columns this summary leaves out are missing deviations: they fail too)
    assert [c.quantity for c in lib if not math.isnan(c.value)] == ["dev_q_rms"]
    assert user == []


# ---------------------------------------------------------------------------------------------
# CLI


@pytest.mark.slow  # a matrix through the CLI (shared_matrix)
def test_gate_passes_on_a_real_matrix(matrix_dir):
    res = cli("gate", str(matrix_dir))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "gate: PASS" in res.stdout


@pytest.mark.slow  # a matrix through the CLI (shared_matrix)
def test_a_tightened_file_fails_and_names_scenario_backend_quantity(matrix_dir, tmp_path):
    s = pd.read_csv(matrix_dir / "summary.csv")
    observed = float(s.loc[s["backend"] == "pinocchio", "dev_f_max"].min())
    # two different engines never agree to the last bit over a whole run with contact
    assert observed > 0
    tight = tmp_path / "tight.toml"
    tight.write_text(f"[backend.pinocchio]\ndev_f_max = {observed / 2!r}\n")
    res = cli("gate", str(matrix_dir), "--tolerances", str(tight))
    assert res.returncode == 1, res.stdout + res.stderr
    line = next(ln for ln in res.stdout.splitlines() if "FAIL rp-stiffness" in ln)
    assert "rp-stiffness / pinocchio / dev_f_max" in line and "exceeds" in line
    # matrix --gate gives the same verdict (it resumes: nothing is run again)
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(matrix_dir, copy)
    res = cli("matrix", "--scenario", "rp-stiffness", "--backend", "pinocchio", "--out",
              str(copy), "--gate", "--tolerances", str(tight))  # fmt: skip
    assert res.returncode == 1
    assert "0 to run" in res.stdout
    assert "rp-stiffness / pinocchio / dev_f_max" in res.stdout


@pytest.mark.slow  # a matrix through the CLI (shared_matrix)
def test_a_bad_tolerance_file_exits_2(matrix_dir, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[default]\ndev_f_max = 'tight'\n")
    for args in (("gate", str(matrix_dir)), ("matrix", "--out", str(matrix_dir), "--gate")):
        res = cli(*args, "--tolerances", str(bad))
        assert res.returncode == 2, res.stdout + res.stderr
        assert "Traceback" not in res.stderr
        assert str(bad) in res.stderr and "default.dev_f_max" in res.stderr


@pytest.mark.slow  # the CLI in a subprocess
def test_gate_help_exits_0():
    assert cli("gate", "--help").returncode == 0
