"""The comparison matrix (`denoc-bench matrix`): output layout, resume, failures, CLI contract.

A small real matrix (rp-stiffness on denoc and pinocchio, two worker processes) is run once per
module through the CLI and shared; tests that change an output directory work on a copy.
The expected column names are the contract of the issue text, written out here, not taken from
the code.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
from cli_helpers import ROOT, SHARED, cli, shared_matrix

from reports.runs.executors import LocalExecutor
from reports.runs.task import RunTask, base_record
from reports.runs.worker import execute_task

#: summary.csv's leading columns, in this order (issue 5's contract; issue 10 adds engine and
#: loop right after backend)
SUMMARY_CONTRACT = [
    "scenario", "robot", "controller", "backend", "engine", "loop", "engine_version", "status",
    "reason",
    "sim_s", "cpu_s", "wall_s", "steps", "rhs_evals", "plant_s",
    "contact_t", "peak_force", "final_force",
    "dev_q_max", "dev_q_rms", "dev_ee_max", "dev_ee_rms", "dev_f_max", "dev_f_rms",
]  # fmt: skip
PAPER_CONTRACT = ["paper_contact_t", "paper_peak_force", "paper_final_force"]


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    """The shared matrix, and the output of `matrix ... --gate` on it (a resume: nothing runs)."""
    out = shared_matrix(tmp_path_factory)
    res = cli("matrix", *SHARED, "--out", str(out), "--gate")
    assert res.returncode == 0, res.stdout + res.stderr
    return out, res


def copy_of(out: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "copy"
    shutil.copytree(out, dst)
    return dst


@pytest.mark.slow  # the small matrix through the CLI (the small fixture)
def test_layout_and_report_path(small):
    out, res = small
    for s in ("rp-stiffness", "rp-admittance"):
        for b in ("denoc", "pinocchio"):
            assert (out / s / f"{b}.csv").is_file()
            assert (out / s / f"{b}.json").is_file()
    assert (out / "summary.csv").is_file()
    report = out / "report.html"
    assert report.is_file()
    # it prints where the report is
    assert f"report: {report.resolve()}" in res.stdout
    assert "gate: PASS" in res.stdout
    assert "Traceback" not in res.stderr


@pytest.mark.slow  # the small matrix through the CLI (the small fixture)
def test_summary_has_the_exact_columns(small):
    out, _ = small
    header = (out / "summary.csv").read_text().splitlines()[0].split(",")
    assert header[: len(SUMMARY_CONTRACT)] == SUMMARY_CONTRACT
    for c in PAPER_CONTRACT:
        assert c in header
    rows = (out / "summary.csv").read_text().splitlines()[1:]
    assert len(rows) == 4


@pytest.mark.slow  # the small matrix through the CLI (the small fixture)
def test_trajectory_csv_has_the_exact_columns(small):
    out, _ = small
    n = 2  # the RP robot
    expected = (
        ["t"]
        + [f"q{i}" for i in range(1, n + 1)]
        + [f"qd{i}" for i in range(1, n + 1)]
        + [f"tau{i}" for i in range(1, n + 1)]
        + ["ee_x", "ee_y", "ee_z", "ee_roll", "ee_pitch", "ee_yaw", "f_x", "f_y", "f_z"]
        + ["plane_pos", "contact"]
    )
    for b in ("denoc", "pinocchio"):
        header = (out / "rp-stiffness" / f"{b}.csv").read_text().splitlines()[0].split(",")
        assert header[: len(expected)] == expected, b


@pytest.mark.slow  # the small matrix through the CLI (the small fixture)
def test_record_is_written_after_its_csv(small):
    out, _ = small
    for b in ("denoc", "pinocchio"):
        csv = out / "rp-stiffness" / f"{b}.csv"
        rec_p = out / "rp-stiffness" / f"{b}.json"
        assert csv.stat().st_mtime_ns <= rec_p.stat().st_mtime_ns
        rec = json.loads(rec_p.read_text())
        assert rec["status"] == "ok" and rec["backend"] == b and rec["csv"] == f"{b}.csv"
    # no temporary file of the atomic writers is left behind
    assert not list(out.rglob("*.tmp"))


@pytest.mark.slow  # the small matrix through the CLI (the small fixture)
def test_resume_skips_finished_runs(small, tmp_path):
    out = copy_of(small[0], tmp_path)
    files = sorted(p for p in out.glob("*/*") if p.suffix in (".csv", ".json"))
    assert len(files) == 8
    before = {p: p.stat().st_mtime_ns for p in files}
    res = cli("matrix", *SHARED, "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert "4 finished before" in res.stdout and "0 to run" in res.stdout
    assert {p: p.stat().st_mtime_ns for p in files} == before


@pytest.mark.slow  # the small matrix through the CLI (the small fixture)
def test_rerun_forces_runs(small, tmp_path):
    out = copy_of(small[0], tmp_path)
    rec_p = out / "rp-stiffness" / "denoc.json"
    other = out / "rp-stiffness" / "pinocchio.json"
    old = json.loads(rec_p.read_text())
    other_mtime = other.stat().st_mtime_ns
    res = cli("matrix", "--scenario", "rp-stiffness", "--backend", "denoc", "--out", str(out),
              "--rerun")  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "1 to run" in res.stdout
    new = json.loads(rec_p.read_text())
    assert new["pid"] != old["pid"]  # a new worker process ran it
    assert other.stat().st_mtime_ns == other_mtime  # not selected: untouched
    # the summary still holds every run (it is rebuilt from every record in DIR)
    assert len((out / "summary.csv").read_text().splitlines()) == 5


@pytest.mark.slow  # the small matrix through the CLI (the small fixture)
def test_a_stale_record_is_run_again(small, tmp_path):
    """A record whose CSV went missing (an interrupted write) or whose scenario file changed
    does not count as finished."""
    from reports.runs.matrix import plan_matrix, select_scenarios

    out = copy_of(small[0], tmp_path)
    scen = select_scenarios(["rp-stiffness"])
    plan = plan_matrix(out, scen, ["denoc", "pinocchio"])
    assert plan.tasks == [] and len(plan.skipped) == 2
    (out / "rp-stiffness" / "pinocchio.csv").unlink()
    plan = plan_matrix(out, scen, ["denoc", "pinocchio"])
    assert [t.backend for t in plan.tasks] == ["pinocchio"]
    # the same scenario, edited (a file of the same name): its runs are to do again
    edited = tmp_path / "rp-stiffness.toml"
    lib = ROOT / "scenarios" / "library" / "rp-stiffness.toml"
    edited.write_text(lib.read_text().replace("duration = 1.0", "duration = 0.9"))
    plan = plan_matrix(out, select_scenarios([str(edited)]), ["denoc"])
    assert [t.backend for t in plan.tasks] == ["denoc"]


@pytest.mark.slow  # the CLI in a subprocess
def test_a_failing_run_is_recorded_while_others_go_on(tmp_path):
    lib = ROOT / "scenarios" / "library" / "rp-stiffness.toml"
    text = lib.read_text()
    text = text.replace('name = "rp-stiffness"', 'name = "rp-stiffness-no-time"')
    # an impossible wall limit: the run must stop at its first check
    text = text.replace("[integrator]", "[integrator]\nwall_limit_s = 1e-9", 1)
    bad = tmp_path / "no-time.toml"
    bad.write_text(text)
    out = tmp_path / "out"
    res = cli("matrix", "--scenario", str(bad), "--scenario", "rp-stiffness", "--backend",
              "denoc", "--out", str(out), "--jobs", "2")  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    bad_rec = json.loads((out / "rp-stiffness-no-time" / "denoc.json").read_text())
    good_rec = json.loads((out / "rp-stiffness" / "denoc.json").read_text())
    assert bad_rec["status"] != "ok"
    assert "wall" in bad_rec["reason"]
    assert good_rec["status"] == "ok"
    import pandas as pd

    summary = pd.read_csv(out / "summary.csv")
    by = dict(zip(summary["scenario"], summary["status"], strict=True))
    assert by["rp-stiffness"] == "ok" and by["rp-stiffness-no-time"] != "ok"
    # the gate fails on the failed run and names it
    g = cli("gate", str(out))
    assert g.returncode == 1
    assert "rp-stiffness-no-time / denoc / status" in g.stdout


# ---------------------------------------------------------------------------------------------
# executor: crashes and hard timeouts, with a stand-in worker (runs in spawned processes, so it
# must be importable: it lives at module level here)


def fake_worker(task: RunTask) -> dict:
    if task.backend == "segfault":
        os.kill(os.getpid(), signal.SIGSEGV)
    if task.backend == "hang":
        time.sleep(120)
    if task.backend == "real":
        return execute_task(RunTask(**{**task.__dict__, "backend": "denoc"}))
    rec = base_record(task)
    rec.status, rec.reason, rec.stats = "ok", "", {"wall_s": 0.0}
    return {"record": rec, "csv": None}


def _task(backend: str, scenario: str = "s", hard: float = 60.0) -> RunTask:
    return RunTask(
        scenario=scenario, source=scenario, backend=backend, slug=scenario,
        wall_limit_s=None, hard_limit_s=hard,
    )  # fmt: skip


@pytest.mark.slow  # a matrix with a crashing worker pool (5 to 10 s under load)
def test_a_crashed_worker_is_recorded_and_the_pool_recreated():
    tasks = [_task("good", "a"), _task("segfault", "b"), _task("good", "c"), _task("good", "d")]
    ex = LocalExecutor(2, worker=fake_worker)
    got = {t.scenario: o["record"] for t, o in ex.run(tasks)}
    ex.close()
    assert sorted(got) == ["a", "b", "c", "d"]
    assert got["b"].status == "error"
    assert "crashed" in got["b"].reason and "BrokenProcessPool" in got["b"].reason
    # the innocent tasks that shared the broken pool were run again and finished
    for s in "acd":
        assert got[s].status == "ok", got[s]


def test_a_run_past_its_hard_limit_is_killed_and_recorded():
    tasks = [_task("hang", "slow", hard=2.0), _task("good", "fine")]
    ex = LocalExecutor(2, worker=fake_worker)
    t0 = time.monotonic()
    got = {t.scenario: o["record"] for t, o in ex.run(tasks)}
    ex.close()
    assert got["fine"].status == "ok"
    assert got["slow"].status == "error" and "timeout" in got["slow"].reason
    # killed, not waited for (the worker sleeps 120 s); generous bound, not a timing assertion
    assert time.monotonic() - t0 < 60


@pytest.mark.slow  # a matrix with a crashing worker pool (5 to 10 s under load)
def test_a_crash_in_the_matrix_is_recorded_in_the_output(tmp_path):
    """End to end through run_matrix: a crashing backend's run gets a record with its reason,
    the real run beside it a CSV and an ok record."""
    from reports.runs.folder import load_records, write_summary
    from reports.runs.matrix import Plan, run_matrix

    real = RunTask(
        scenario="rp-stiffness", source="rp-stiffness", backend="real", slug="rp-stiffness",
        wall_limit_s=None, hard_limit_s=300,
    )  # fmt: skip
    crash = RunTask(**{**real.__dict__, "backend": "segfault"})
    plan = Plan(tasks=[real, crash])
    out = tmp_path / "out"
    run_matrix(out, plan, LocalExecutor(2, worker=fake_worker))
    recs = {r.backend: r for r in load_records(out)}
    assert recs["segfault"].status == "error" and "crashed" in recs["segfault"].reason
    assert recs["real"].status == "ok" and (out / "rp-stiffness" / "real.csv").is_file()
    summary = write_summary(out)
    assert set(summary["backend"]) == {"real", "segfault"}


# ---------------------------------------------------------------------------------------------
# CLI contract


@pytest.mark.slow  # the CLI in a subprocess
@pytest.mark.parametrize("cmd", ["matrix", "report", "gate"])
def test_help_exits_0(cmd):
    res = cli(cmd, "--help")
    assert res.returncode == 0
    assert "usage" in res.stdout


@pytest.mark.slow  # the CLI in a subprocess
@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["matrix", "--backend", "nosuch"], "nosuch"),
        (["matrix", "--robot", "nosuch"], "nosuch"),
        (["matrix", "--controller", "nosuch"], "nosuch"),
        (["matrix", "--scenario", "/nonexistent/x.toml"], "no such file"),
        (["matrix", "--jobs", "0"], "--jobs"),
        (["matrix", "--tolerances", "/nonexistent/tol.toml"], "tol.toml"),
        (["report", "/nonexistent/dir"], "/nonexistent/dir"),
        (["gate", "/nonexistent/dir"], "/nonexistent/dir"),
    ],
)
def test_bad_input_exits_2_without_traceback(args, needle, tmp_path):
    res = cli(*args, "--out", str(tmp_path / "o")) if args[0] == "matrix" else cli(*args)
    assert res.returncode == 2, res.stdout + res.stderr
    assert "Traceback" not in res.stderr
    assert needle in res.stderr


@pytest.mark.slow  # the CLI in a subprocess
def test_an_empty_directory_is_bad_input(tmp_path):
    for cmd in ("report", "gate"):
        res = cli(cmd, str(tmp_path))
        assert res.returncode == 2
        assert "no run records" in res.stderr and "Traceback" not in res.stderr


def test_slugs_are_safe_and_distinct():
    from reports.runs.paths import slugify

    names = ["rp-stiffness", "../../etc/passwd", "<script>alert(1)</script>", "a/b", "a_b", ".x"]
    names += ["figures", "summary.csv"]  # DIR's own entries
    slugs = [slugify(n) for n in names]
    assert slugs[0] == "rp-stiffness"
    assert "figures" not in slugs and "summary.csv" not in slugs
    assert len(set(slugs)) == len(slugs)
    for s in slugs:
        assert "/" not in s and "\\" not in s and not s.startswith(".") and ".." not in s
        assert Path(s).name == s
