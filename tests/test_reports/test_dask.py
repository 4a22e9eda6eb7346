"""`matrix --dask-scheduler`: runs sent to a real dask.distributed cluster (a LocalCluster with one
in-process worker on TCP, so that the CLI in a subprocess can reach it) give the same results as
local runs, and resume the same way."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from cli_helpers import cli

TWO = ["--scenario", "rp-stiffness", "--scenario", "rp-impedance", "--backend", "denoc"]


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=None,
    ) as c:
        yield c


@pytest.mark.slow  # a LocalCluster and the CLI in a subprocess
def test_matrix_on_a_dask_cluster_matches_local_runs_and_resumes(cluster, tmp_path):
    from reports.runs.task import RunTask
    from reports.runs.worker import execute_task

    out = tmp_path / "out"
    res = cli("matrix", *TWO, "--out", str(out), "--dask-scheduler", cluster.scheduler_address)
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"Dask cluster at {cluster.scheduler_address}" in res.stdout
    for s in ("rp-stiffness", "rp-impedance"):
        rec = json.loads((out / s / "denoc.json").read_text())
        assert rec["status"] == "ok", rec
    # the same run done here, in this process, gives the same trajectory
    local = execute_task(
        RunTask(
            scenario="rp-stiffness",
            source="rp-stiffness",
            backend="denoc",
            slug="rp-stiffness",
            wall_limit_s=None,
            hard_limit_s=300,
        )  # fmt: skip
    )
    from io import StringIO

    a = pd.read_csv(StringIO(local["csv"]))
    b = pd.read_csv(out / "rp-stiffness" / "denoc.csv")
    assert list(a.columns) == list(b.columns)
    # same code, same inputs, same machine: bit-identical samples
    np.testing.assert_array_equal(a.to_numpy(), b.to_numpy())
    summary = pd.read_csv(out / "summary.csv")
    assert sorted(summary["scenario"]) == ["rp-impedance", "rp-stiffness"]

    mtimes = {p: p.stat().st_mtime_ns for p in out.glob("*/*.csv")}
    res = cli("matrix", *TWO, "--out", str(out), "--dask-scheduler", cluster.scheduler_address)
    assert res.returncode == 0, res.stderr
    assert "2 finished before" in res.stdout and "0 to run" in res.stdout
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/*.csv")} == mtimes


@pytest.mark.slow  # a LocalCluster and the CLI in a subprocess
def test_an_engine_error_on_a_dask_worker_is_recorded(cluster, tmp_path):
    from reports.runs.dask_executor import DaskExecutor
    from reports.runs.task import RunTask

    t = RunTask(scenario="nope", source="no-such-scenario", backend="denoc", slug="nope",
                wall_limit_s=None, hard_limit_s=60)  # fmt: skip
    ex = DaskExecutor(cluster.scheduler_address)
    try:
        ((task, outcome),) = list(ex.run([t]))
    finally:
        ex.close()
    assert task == t
    assert outcome["record"].status == "error"
    assert "ScenarioError" in outcome["record"].reason


def test_an_unreachable_scheduler_is_a_clear_error():
    from reports.runs.dask_executor import DaskExecutor

    with pytest.raises(ConnectionError, match="cannot reach the Dask scheduler"):
        DaskExecutor("tcp://127.0.0.1:9", connect_timeout_s=1)


def exploding_worker(task):
    raise RuntimeError(f"boom in {task.scenario}")


@pytest.mark.slow  # a LocalCluster and the CLI in a subprocess
def test_a_task_that_raises_on_the_cluster_is_recorded_as_the_runs_error(cluster):
    from reports.runs.dask_executor import DaskExecutor
    from reports.runs.task import RunTask

    tasks = [
        RunTask(scenario=s, source=s, backend="denoc", slug=s, wall_limit_s=None, hard_limit_s=60)
        for s in ("a", "b")
    ]
    ex = DaskExecutor(cluster.scheduler_address, worker=exploding_worker)
    try:
        got = {t.scenario: o["record"] for t, o in ex.run(tasks)}
    finally:
        ex.close()
    assert sorted(got) == ["a", "b"]
    for s, rec in got.items():
        assert rec.status == "error"
        assert rec.reason == f"dask: RuntimeError: boom in {s}"
