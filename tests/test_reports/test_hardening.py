"""Issue 22 (hardening, round two) through the real CLI: misbehaving plug-in laws in a sweep and
a matrix, finished rows kept by a narrower rerun, one writer per sweep folder, the Dask
handshake bounded, user strings escaped in the sweep and study pages (real browser), and the
wall alarm and crash words the executors rely on.  The bad-input cases of the same issue are in
tests/bad_inputs/cases.toml (``work-*``, ``out-sweep-*``, ``report-sweep-*``, ``law-*``)."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from cli_helpers import cli as _cli
from test_report_html import browser, open_page, plots_drawn  # noqa: F401  (the fixture)

ROOT = Path(__file__).resolve().parents[2]
LAWS = ROOT / "tests" / "bad_inputs" / "misbehaving_laws.py"
RP_STIFFNESS = (ROOT / "scenarios" / "library" / "rp-stiffness.toml").read_text(encoding="utf-8")
TARGET = "https://evil.example/"
LINK = f'<a href="{TARGET}">click me</a>'


def _scenario(d: Path, law: str, name: str, duration: float = 0.2) -> Path:
    """rp-stiffness with ``law`` (a misbehaving_laws class), beside a copy of the laws' file."""
    shutil.copy(LAWS, d / LAWS.name)
    text = RP_STIFFNESS.replace('law = "stiffness"', f'law = "misbehaving_laws:{law}"')
    text = text.replace('name = "rp-stiffness"', f'name = "{name}"')
    text = text.replace("duration = 1.0", f"duration = {duration}")
    p = d / f"{name}.toml"
    p.write_text(text, encoding="utf-8")
    return p


def _rows(out: Path) -> list[dict]:
    with (out / "sweep.csv").open(encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


# ----------------------------------------------------------------- plug-in laws that misbehave
@pytest.mark.slow  # a sweep of four laws in worker processes, one of them killing its worker
def test_a_sweep_of_misbehaving_laws_records_each_and_goes_on(tmp_path):
    sc = _scenario(tmp_path, "Calm", "laws")
    laws = ",".join(f'"misbehaving_laws:{k}"' for k in ("Calm", "Exits", "Dies", "Sleepy"))
    out = tmp_path / "out"
    t0 = time.monotonic()
    res = _cli("sweep", str(sc), "--backend", "denoc", "--wall-limit", "2", "--out", str(out),
               "--grid", f"controller.law={laws}", timeout=240)  # fmt: skip
    took = time.monotonic() - t0
    # every row recorded and the sweep went on; the rows in error make its exit 1
    assert res.returncode == 1, res.stdout + res.stderr
    assert "ended in error" in res.stdout, res.stdout
    assert "Traceback" not in res.stdout + res.stderr
    by = {json.loads(r["controller.law"]) if r["controller.law"].startswith('"')
          else r["controller.law"]: r for r in _rows(out)}  # fmt: skip
    assert set(by) == {f"misbehaving_laws:{k}" for k in ("Calm", "Exits", "Dies", "Sleepy")}, by
    assert by["misbehaving_laws:Calm"]["status"] == "ok", by["misbehaving_laws:Calm"]
    exits, dies, sleepy = (by[f"misbehaving_laws:{k}"] for k in ("Exits", "Dies", "Sleepy"))
    assert exits["status"] == "error"
    assert "law 'misbehaving_laws:Exits' raised SystemExit: 0" in exits["reason"], exits
    assert dies["status"] == "error"
    assert (
        "ended itself by exit code 0 in the run: the law 'misbehaving_laws:Dies'"
        in (dies["reason"])
    ), dies
    assert sleepy["status"] == "error"
    assert "law 'misbehaving_laws:Sleepy' raised WallLimitExceeded" in sleepy["reason"], sleepy
    # the sleeper (3600 s) was stopped at its 2 s wall limit plus the alarm's grace, twice at
    # most (the warm-up and the run); the rest is worker start-up on a shared machine
    assert took < 120, took


@pytest.mark.slow  # `run` of a plug-in law: one worker process
@pytest.mark.parametrize(
    ("law", "words"),
    [
        ("Exits", "law 'misbehaving_laws:Exits' raised SystemExit: 0 at misbehaving_laws.py"),
        ("Dies", "it ended itself by exit code 0 in the run: the law 'misbehaving_laws:Dies'"),
        ("Sleepy", "law 'misbehaving_laws:Sleepy' raised WallLimitExceeded: wall-clock limit 2 s"),
    ],
)
def test_run_of_a_misbehaving_law_is_its_error_record_and_the_next_run_goes_on(
    tmp_path, law, words
):
    bad, calm = _scenario(tmp_path, law, "bad"), _scenario(tmp_path, "Calm", "calm")
    out = tmp_path / "out"
    t0 = time.monotonic()
    res = _cli("run", str(bad), str(calm), "--backend", "denoc", "--wall-limit", "2", "--out",
               str(out), timeout=240)  # fmt: skip
    took = time.monotonic() - t0
    assert res.returncode == 1, res.stdout + res.stderr  # a run that did not end ok
    assert "Traceback" not in res.stdout + res.stderr
    rec = json.loads((out / "bad" / "denoc.json").read_text())
    assert rec["status"] == "error" and words in rec["reason"], rec["reason"]
    assert json.loads((out / "calm" / "denoc.json").read_text())["status"] == "ok"
    assert (out / "calm" / "denoc.csv").is_file() and (out / "summary.csv").is_file()
    assert took < 120, took  # the sleeper: 2 s + the alarm's 1 s grace, plus start-up


@pytest.mark.slow  # a matrix in worker processes
def test_a_matrix_run_whose_law_kills_its_worker_is_that_runs_error(tmp_path):
    dies, calm = _scenario(tmp_path, "Dies", "dies"), _scenario(tmp_path, "Calm", "calm")
    out = tmp_path / "out"
    res = _cli("matrix", "--scenario", str(dies), "--scenario", str(calm), "--backend", "denoc",
               "--out", str(out))  # fmt: skip
    # without --gate a failed run is reported, not an exit code (the matrix's contract)
    assert res.returncode == 0, res.stdout + res.stderr
    rec = json.loads((out / "dies" / "denoc.json").read_text())
    assert rec["status"] == "error"
    assert "the law 'misbehaving_laws:Dies'" in rec["reason"], rec["reason"]
    assert json.loads((out / "calm" / "denoc.json").read_text())["status"] == "ok"
    # the run's own result (not a crash of the bench): a resume does not run it again
    again = _cli("matrix", "--scenario", str(dies), "--scenario", str(calm), "--backend", "denoc",
                 "--out", str(out))  # fmt: skip
    assert "0 to run" in again.stdout or "nothing to run" in again.stdout.lower(), again.stdout


def test_the_wall_alarm_interrupts_a_blocked_call():
    from reports.runs.deadline import GRACE_S, WallLimitExceeded, wall_alarm

    t0 = time.monotonic()
    with pytest.raises(WallLimitExceeded, match="wall-clock limit 0.2 s exceeded"):
        with wall_alarm(0.2, "law 'x'"):
            time.sleep(30)
    took = time.monotonic() - t0
    assert 0.2 + GRACE_S - 0.05 < took < 0.2 + GRACE_S + 2.0, took
    # disarmed after the block: no alarm fires later
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_a_worker_that_ends_itself_is_the_runs_result_not_the_benchs():
    from reports.runs.task import crash_reason, is_bench_failure

    r = crash_reason([0], "BrokenProcessPool: x", "mylaws:PD")
    assert "ended itself by exit code 0" in r and "'mylaws:PD'" in r, r
    assert not is_bench_failure("error", r)
    assert is_bench_failure("error", crash_reason([-signal.SIGKILL], "d"))


# ------------------------------------------------------------------- rows never lost, one writer
@pytest.mark.slow  # three sweeps through the CLI
def test_a_narrower_rerun_keeps_every_finished_row_and_a_second_writer_is_refused(tmp_path):
    out = tmp_path / "out"
    base = ("sweep", "rp-stiffness", "--backend", "denoc", "--set", "duration=0.05",
            "--out", str(out))  # fmt: skip
    res = _cli(*base, "--grid", "plane.stiffness=1e4,2e4,3e4")
    assert res.returncode == 0, res.stdout + res.stderr
    first = {r["variant"]: r for r in _rows(out)}
    assert len(first) == 3
    res = _cli(*base, "--grid", "plane.stiffness=2e4")
    assert res.returncode == 0, res.stdout + res.stderr
    after = {r["variant"]: r for r in _rows(out)}
    assert after == first  # the two rows outside the new grid kept, byte for byte the same

    # one writer: a sweep holding DIR's lock (a sleeping law keeps it busy) refuses a second
    sc = _scenario(tmp_path, "Sleepy", "sleepy")
    busy = tmp_path / "busy"
    p = subprocess.Popen(
        [sys.executable, "-m", "reports.cli", "sweep", str(sc), "--backend", "denoc",
         "--wall-limit", "3", "--grid", "plane.stiffness=1e4,2e4", "--out", str(busy)],
        env={**os.environ, "PYTHONPATH": str(ROOT)}, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        lock = busy / ".denoc-bench.lock"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (lock.is_file() and lock.read_text().strip()):
            time.sleep(0.1)
        second = _cli("sweep", str(sc), "--backend", "denoc", "--grid", "plane.stiffness=1e4",
                      "--out", str(busy))  # fmt: skip
        assert second.returncode == 2, second.stdout + second.stderr
        assert "is in use by another denoc-bench (pid " in second.stderr, second.stderr
    finally:
        assert p.wait(timeout=180) == 1  # its rows end at the wall limit: errors, exit 1
    assert len(_rows(busy)) == 2  # the first sweep's rows, none lost to the second


# -------------------------------------------------------------------------- the Dask handshake
def _server(reply: bytes | None) -> tuple[int, threading.Event]:
    """A TCP server on 127.0.0.1 that accepts and sends ``reply`` (None: nothing), then holds
    the connection open until the test ends."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()
    stop = threading.Event()
    held = []

    def serve():
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                c, _ = srv.accept()
            except TimeoutError:
                continue
            if reply:
                c.sendall(reply)
            held.append(c)
        for c in held:
            c.close()
        srv.close()

    threading.Thread(target=serve, daemon=True).start()
    return srv.getsockname()[1], stop


@pytest.mark.parametrize(
    ("reply", "words"),
    [
        (None, "accepted the connection but sent no Dask handshake within 2 s"),
        # 8 random-looking bytes announcing ~3 EiB, then noise: refused before allocating
        (b"\xff" * 7 + b"\x2f" + os.urandom(4096), "is not a Dask scheduler: its first message"),
        (b"HTTP/1.1 200 OK\r\n\r\n" + b"x" * 64, "is not a Dask scheduler"),
    ],
    ids=["silent", "random-bytes", "http"],
)
def test_a_server_that_is_not_a_dask_scheduler_is_one_line(tmp_path, reply, words):
    port, stop = _server(reply)
    try:
        t0 = time.monotonic()
        res = _cli("matrix", "--scenario", "rp-stiffness", "--backend", "denoc", "--out",
                   str(tmp_path / "o"), "--dask-scheduler", f"tcp://127.0.0.1:{port}",
                   env={"DENOC_DASK_TIMEOUT_S": "2"}, timeout=120)  # fmt: skip
        took = time.monotonic() - t0
    finally:
        stop.set()
    assert res.returncode == 2, res.stdout + res.stderr
    assert "Traceback" not in res.stdout + res.stderr
    errors = [x for x in res.stderr.splitlines() if "error:" in x]
    assert len(errors) == 1 and words in errors[0], res.stderr
    assert took < 60, took  # start-up plus the 2 s wait, on a shared machine


# ------------------------------------------------------ user strings in the sweep and study pages
def _write_csv(path: Path, header: list[str], rows: list[list]) -> None:
    with path.open("w", encoding="utf-8", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)


def _plot_strings(page) -> list[str]:
    """Every string plotly was given: trace names, hover templates and texts, titles."""
    return page.evaluate(
        """() => {
          const out = [];
          const walk = (v) => {
            if (typeof v === 'string') out.push(v);
            else if (Array.isArray(v)) v.forEach(walk);
            else if (v && typeof v === 'object') Object.values(v).forEach(walk);
          };
          document.querySelectorAll('.js-plotly-plot').forEach(d => {
            walk(d.data.map(t => [t.name, t.hovertemplate, t.text]));
            walk(d.layout);
          });
          return out;
        }"""
    )


@pytest.mark.slow  # the real browser
def test_links_in_sweep_and_study_names_stay_text(tmp_path, browser):  # noqa: F811
    from reports.pages.sweep import write_sweep_report
    from reports.runs.accuracy import COLUMNS

    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir()
    two.mkdir()
    tail = ["status", "reason", "stable", "final_force", "cpu_s"]
    # one swept key that is a link, on a backend that is a link, with a failed point
    _write_csv(one / "sweep.csv", ["variant", LINK, "backend", *tail], [
        ["v1", 1.0, LINK, "ok", "", "true", 10.0, 0.01],
        ["v2", 2.0, LINK, "error", LINK, "false", "", 0.01],
    ])  # fmt: skip
    # two keys on a full grid (heatmaps), the second a link
    _write_csv(two / "sweep.csv", ["variant", "plane.stiffness", LINK, "backend", *tail], [
        [f"v{i}{j}", x, y, LINK, "ok" if i else "error", "" if i else LINK,
         "true" if i else "false", 1.0 + i + j, 0.01]
        for i, x in enumerate((1e4, 2e4)) for j, y in enumerate((1.0, 2.0))
    ])  # fmt: skip
    row = dict.fromkeys(COLUMNS, "")
    study = []
    for v, status in ((1e-6, "ok"), (1e-8, "ok"), (1e-10, "error")):
        r = {**row, "scenario": LINK, "backend": LINK, "method": LINK, "knob": "rtol",
             "value": v, "ee_err_max": v, "force_err_rms": v, "onset_err": v,
             "cpu_per_sim_s": 1 / v**0.1, "status": status, "reason": LINK if status != "ok"
             else "", "cpu_s": 1.0, "sim_s": 1.0, "steps": 10}  # fmt: skip
        study.append([r[c] for c in COLUMNS])
    _write_csv(one / "accuracy.csv", COLUMNS, study)
    for d in (one, two):
        page, errors, _ = open_page(browser, write_sweep_report(d))
        n, drawn = plots_drawn(page, 60_000)
        assert n >= 1 and drawn == n, (d.name, n, drawn)
        hrefs = page.evaluate(
            "Array.from(document.querySelectorAll('a')).map(a => a.getAttribute('href') || "
            "a.getAttribute('xlink:href') || '')"
        )
        assert not [h for h in hrefs if "evil.example" in h], (d.name, hrefs)
        raw = [s for s in _plot_strings(page) if "<a " in s or 'evil.example">' in s]
        assert raw == [], (d.name, raw[:5])  # every string plotly renders arrives escaped
        # and is shown as text: the link's words are on the page (an axis title, a legend)
        assert "click me" in page.inner_text("body") or any(
            LINK in t
            for t in page.evaluate(
                "Array.from(document.querySelectorAll('svg text')).map(e => e.textContent)"
            )
        ), d.name
        assert errors == [], (d.name, errors)
        page.close()
