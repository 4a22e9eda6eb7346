"""`denoc-bench run` is a matrix of one: the matrix's records and layout, summary.csv rebuilt
from every record in DIR, `report` and `gate` on its output; names that become paths stay
inside --out; the `skipped` status; --traceback; records of an older schema.

CLI behaviour runs in subprocesses (cli_helpers.cli); the loop-registry tests register stand-in
loops in-process (monkeypatch on scenarios.loops.LOOPS: the registry is data).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pandas as pd
import pytest
from cli_helpers import ROOT, cli

from reports.cli.main import main
from scenarios.loops import LOOPS, LoopSpec

LIB = ROOT / "scenarios" / "library"


def _short(tmp_path: Path, name: str, base: str = "rp-stiffness", duration: float = 0.45) -> Path:
    """A copy of a library scenario named ``name``, shortened (contact still happens)."""
    text = (LIB / f"{base}.toml").read_text(encoding="utf-8")
    text = text.replace(f'name = "{base}"', f"name = {json.dumps(name)}", 1)
    text = text.replace("duration = 1.0", f"duration = {duration}", 1)
    p = tmp_path / f"scen-{abs(hash(name))}.toml"
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.slow  # the CLI in a subprocess
def test_run_writes_the_matrix_layout_and_adds_up(tmp_path):
    out = tmp_path / "out"
    a = _short(tmp_path, "short-a")
    res = cli("run", str(a), "--backend", "denoc", "--backend", "denoc-compiled", "--out", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    for b in ("denoc", "denoc-compiled"):
        assert (out / "short-a" / f"{b}.csv").is_file()
        rec = json.loads((out / "short-a" / f"{b}.json").read_text())
        assert rec["schema"] == 2 and rec["status"] == "ok" and rec["csv"] == f"{b}.csv"
    s = pd.read_csv(out / "summary.csv")
    assert list(s.columns[3:6]) == ["backend", "engine", "loop"]
    by = s.set_index("backend")
    assert by.loc["denoc-compiled", "engine"] == "denoc"
    assert by.loc["denoc-compiled", "loop"] == "compiled"
    assert by.loc["denoc", "loop"] == "shared"
    assert by.loc["denoc-compiled", "dev_q_max"] < 1e-9  # compared with the denoc run
    # a second run into the same DIR adds to summary.csv (rebuilt from every record)
    b = _short(tmp_path, "short-b", base="rp-impedance")
    res = cli("run", str(b), "--backend", "pinocchio", "--out", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    # no denoc run of short-b in DIR: the closing lines say why the deviations are '-' and
    # give the command that adds the reference (a pipe: one long line, rich's 150 columns)
    tail = " ".join(res.stdout.split())
    assert "deviations (dev ee m, dev f N) are '-' for short-b" in tail, res.stdout
    assert f"denoc-bench run {b} --backend denoc --out {out}" in tail, res.stdout
    s = pd.read_csv(out / "summary.csv")
    assert sorted(zip(s["scenario"], s["backend"], strict=True)) == [
        ("short-a", "denoc"),
        ("short-a", "denoc-compiled"),
        ("short-b", "pinocchio"),
    ]
    # report and gate read run's output; short-b has no denoc run, so its deviation is missing
    rep = cli("report", str(out))
    assert rep.returncode == 0, rep.stdout + rep.stderr
    assert (out / "report.html").is_file()
    g = cli("gate", str(out))
    assert g.returncode == 1 and "short-b / pinocchio / verdict: unchecked" in g.stdout
    res = cli("run", str(b), "--backend", "denoc", "--out", str(out))
    assert res.returncode == 0
    assert "are '-' for" not in res.stdout  # the reference is there now
    g = cli("gate", str(out))
    assert g.returncode == 0, g.stdout
    assert "gate: PASS: 4 runs: 4 agrees, 0 disagrees" in g.stdout


@pytest.mark.slow  # the CLI in a subprocess
@pytest.mark.parametrize("cmd", ["run", "matrix"])
def test_names_cannot_leave_out(tmp_path, cmd):
    """Scenario names that look like paths become slugs inside --out, for run and matrix."""
    work = tmp_path / "work"
    work.mkdir()
    out = work / "out"
    files = [
        _short(tmp_path, "../escaped", duration=0.05),
        _short(tmp_path, "/abs/x", duration=0.05),
    ]
    args = [str(f) for f in files]
    if cmd == "matrix":
        args = [x for f in files for x in ("--scenario", str(f))]
    res = cli(cmd, *args, "--backend", "denoc", "--out", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    assert sorted(p.name for p in work.iterdir()) == ["out"]  # nothing beside --out
    assert not Path("/abs/x").exists()
    dirs = sorted(p.name for p in out.iterdir() if p.is_dir() and p.name != "figures")
    assert len(dirs) == 2 and all(".." not in d and "/" not in d for d in dirs)
    assert any(d.startswith("escaped-") for d in dirs) and any(d.startswith("abs_x-") for d in dirs)
    s = pd.read_csv(out / "summary.csv")
    assert sorted(s["scenario"]) == ["../escaped", "/abs/x"]


def test_safe_join_refuses_a_path_outside(tmp_path):
    from reports.runs.paths import PathError, safe_join, slugify

    assert safe_join(tmp_path, "a", "b.csv") == tmp_path / "a" / "b.csv"
    for bad in (("..", "x"), ("/etc", "passwd"), ("a/../../x",)):
        with pytest.raises(PathError, match="outside"):
            safe_join(tmp_path, *bad)
    # a symbolic link inside out that points out is refused too
    (tmp_path / "link").symlink_to(tmp_path.parent)
    with pytest.raises(PathError):
        safe_join(tmp_path, "link", "x.csv")
    assert slugify("denoc-compiled") == "denoc-compiled"
    assert "/" not in slugify("../escaped") and slugify("a/b") != slugify("a_b")


# -- stand-in loops: the registry is data, and the skipped / error paths ----------------------
def skip_runner(scenario, engine, label, *, wall_limit_s=None):
    from scenarios.result import RunResult

    return RunResult(
        scenario=scenario.name,
        robot=scenario.robot,
        controller=scenario.controller,
        backend=label,
        engine_version="1",
        status="skipped",
        reason="no kernel for this law (stand-in loop)",
        trajectory=pd.DataFrame(),
        stats={"wall_s": 0.0},
    )


def error_runner(scenario, engine, label, *, wall_limit_s=None):
    res = skip_runner(scenario, engine, label)
    res.status, res.reason = "error", "RuntimeError: kaboom in the loop"
    res.traceback = 'Traceback (most recent call last):\n  File "loop.py"\nRuntimeError: kaboom'
    return res


@pytest.fixture
def stand_in_loops(monkeypatch):
    for name, runner in (("skip", "skip_runner"), ("boom", "error_runner")):
        spec = LoopSpec(name, f"stand-in {name}", f"test_run_cmd:{runner}", engines=("denoc",))
        monkeypatch.setitem(LOOPS, name, spec)


def test_a_skipped_run_is_neither_a_pass_nor_a_failure(stand_in_loops, tmp_path, capsys):
    from reports.verdict.gate import evaluate, failures, load_profile, skipped

    out = tmp_path / "out"
    sc = str(_short(tmp_path, "short-s", duration=0.05))
    assert (
        main(["run", sc, "--backend", "denoc", "--backend", "denoc-skip", "--out", str(out)]) == 0
    )
    assert "skipped" in capsys.readouterr().out
    rec = json.loads((out / "short-s" / "denoc-skip.json").read_text())
    assert rec["status"] == "skipped" and rec["loop"] == "skip" and rec["csv"] is None
    s = pd.read_csv(out / "summary.csv").set_index("backend")
    assert s.loc["denoc-skip", "status"] == "skipped"
    checks = evaluate(pd.read_csv(out / "summary.csv"), load_profile())
    assert not failures(checks) and [c.backend for c in skipped(checks)] == ["denoc-skip"]
    assert main(["gate", str(out)]) == 0
    text = capsys.readouterr().out
    assert "gate: PASS: 2 runs: 1 agrees, 0 disagrees, 0 diverged, 0 error, 1 skipped" in text
    assert "SKIP short-s / denoc-skip: skipped: no kernel" in text
    assert main(["report", str(out)]) == 0
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Skipped runs" in html and 'class="l skip"' in html
    # a run that failed makes run exit 1, and --traceback prints its stored traceback
    assert main(["run", sc, "--backend", "denoc-boom", "--out", str(out)]) == 1
    text = capsys.readouterr().out
    assert "kaboom" in text and "Traceback" not in text
    assert main(["run", sc, "--backend", "denoc-boom", "--out", str(out), "--traceback"]) == 1
    text = capsys.readouterr().out
    assert "Traceback (most recent call last)" in text and "RuntimeError: kaboom" in text
    rec = json.loads((out / "short-s" / "denoc-boom.json").read_text())
    assert rec["status"] == "error" and "kaboom" in rec["traceback"]
    assert main(["gate", str(out)]) == 1


def test_traceback_of_an_exception_in_the_run_is_stored(tmp_path, capsys):
    """An exception outside the loop's own handling (here: the scenario fails to load in the
    worker) is an error record carrying the Python traceback."""
    from reports.runs.task import RunTask
    from reports.runs.worker import execute_task

    t = RunTask(scenario="x", source=str(tmp_path / "missing.toml"), backend="denoc", slug="x",
                wall_limit_s=None, hard_limit_s=60)  # fmt: skip
    rec = execute_task(t)["record"]
    assert rec.status == "error" and "Traceback" in rec.traceback


# -- records ----------------------------------------------------------------------------------
def test_record_round_trip_and_validation(tmp_path):
    from reports.runs.record import SCHEMA, RecordError, RunRecord

    r = RunRecord(scenario="s", backend="denoc", engine="denoc", loop="shared")
    r.stats = {"cpu_s": math.nan, "steps": 3, "method": "RK45"}
    d = r.to_dict()
    assert d["schema"] == SCHEMA and d["stats"]["cpu_s"] is None and "dir" not in d
    back = RunRecord.from_dict(json.loads(json.dumps(d)), "f.json")
    assert math.isnan(back.stats["cpu_s"]) and back.stats["steps"] == 3
    for change, key in (
        ({"status": 3}, "status"),
        ({"warnings": "one"}, "warnings"),
        ({"stats": {"cpu_s": [1]}}, "stats.cpu_s"),
        ({"colour": "red"}, "colour"),
        ({"schema": 1}, "schema"),
        ({"events": [[0.1]]}, "events[0]"),
    ):
        with pytest.raises(RecordError, match=re.escape(f"f.json: {key}:")):
            RunRecord.from_dict({**d, **change}, "f.json")
    bad = dict(d)
    del bad["scenario"]
    with pytest.raises(RecordError, match="scenario: missing"):
        RunRecord.from_dict(bad, "f.json")


@pytest.mark.slow  # the CLI in a subprocess
def test_records_of_the_previous_schema_are_rerun_or_rejected(tmp_path):
    out = tmp_path / "out"
    sc = str(_short(tmp_path, "short-old", duration=0.05))
    assert cli("run", sc, "--backend", "denoc", "--out", str(out)).returncode == 0
    p = out / "short-old" / "denoc.json"
    rec = json.loads(p.read_text())
    old = {k: v for k, v in rec.items() if k not in ("engine", "loop", "traceback")}
    old["schema"] = 1
    p.write_text(json.dumps(old))
    (out / "summary.csv").unlink()
    # report and gate reject it: no readable record, one line naming the file and the schema
    for cmd in ("report", "gate"):
        res = cli(cmd, str(out))
        assert res.returncode == 2, res.stdout + res.stderr
        assert "Traceback" not in res.stderr and "no run records" in res.stderr
    res = cli("report", str(out))
    assert "schema" in res.stderr and "denoc.json" in res.stderr
    # matrix treats its run as not finished and runs it again
    res = cli("matrix", "--scenario", sc, "--backend", "denoc", "--out", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "0 finished before" in res.stdout and "1 to run" in res.stdout
    assert json.loads(p.read_text())["schema"] == 2
