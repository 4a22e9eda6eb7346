"""Faults injected into a real matrix (``python -m reports.cli matrix``, real engines):

* kill -9 of the main process mid-matrix: its workers and the resource tracker die with it (no
  process of the test outlives it), the resume skips every run finished before (their records
  are byte-identical afterwards), takes over the stale lock and completes;
* kill -9 of a worker mid-matrix (``--jobs 1``): the run is recorded as a crash of the bench, the
  matrix goes on; the resume says it runs that one again and completes;
* the output directory made read-only mid-run (chattr +i as root, mode 0555 otherwise): one
  line naming the path, exit 1, no traceback, what finished is kept; the resume completes;
* SIGTERM: a clean stop with exit 143, no process left, resumable.

Every process the test starts carries an environment marker; "no process outlives the test" is
checked by scanning /proc for it.  The scenarios are rp-stiffness and rp-admittance shortened to
0.6 s (contact at 0.36 s included) so that a matrix of 4 runs takes tens of seconds.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

# slow: real matrices in subprocesses, killed and resumed
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
LIB = ROOT / "scenarios" / "library"
#: seconds to wait for a matrix event (a record written, a process gone) on a shared machine
PATIENCE_S = 400.0


def _scenarios(tmp: Path) -> list[str]:
    args = []
    for name in ("rp-stiffness", "rp-admittance"):
        text = (LIB / f"{name}.toml").read_text(encoding="utf-8")
        text = text.replace(f'name = "{name}"', f'name = "f-{name}"')
        text = text.replace("duration = 1.0", "duration = 0.6", 1)
        assert "duration = 0.6" in text
        p = tmp / f"f-{name}.toml"
        p.write_text(text, encoding="utf-8")
        args += ["--scenario", str(p)]
    return args


class Matrix:
    """A matrix command line in its own process group, with a marker in its environment."""

    def __init__(self, tmp: Path, jobs: int = 1) -> None:
        self.mark = uuid.uuid4().hex
        self.out = tmp / "out"
        self.args = [*_scenarios(tmp), "--backend", "denoc", "--backend", "pinocchio",
                     "--out", str(self.out), "--jobs", str(jobs)]  # fmt: skip
        self.env = {**os.environ, "PYTHONPATH": str(ROOT), "DENOC_FAULT_MARK": self.mark}

    def start(self) -> subprocess.Popen:
        return subprocess.Popen(
            [sys.executable, "-m", "reports.cli", "matrix", *self.args],
            cwd=ROOT,
            env=self.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )

    def run(self) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "reports.cli", "matrix", *self.args],
            cwd=ROOT,
            env=self.env,
            capture_output=True,
            text=True,
            timeout=PATIENCE_S,
        )

    def records(self) -> dict[str, bytes]:
        return {str(p.relative_to(self.out)): p.read_bytes() for p in self.out.glob("*/*.json")}

    def wait_records(self, n: int, proc: subprocess.Popen) -> dict[str, bytes]:
        t0 = time.monotonic()
        while time.monotonic() - t0 < PATIENCE_S:
            recs = self.records()
            if len(recs) >= n:
                return recs
            if proc.poll() is not None:
                pytest.fail(f"the matrix ended early: {proc.communicate()}")
            time.sleep(0.1)
        pytest.fail(f"no {n} records after {PATIENCE_S} s")

    def processes(self) -> list[int]:
        """Pids of live processes carrying this matrix's marker."""
        needle = f"DENOC_FAULT_MARK={self.mark}".encode()
        pids = []
        for d in Path("/proc").iterdir():
            if not d.name.isdigit():
                continue
            try:
                if needle in (d / "environ").read_bytes():
                    stat = (d / "stat").read_text()
                    if stat.rsplit(")", 1)[1].split()[0] != "Z":  # a zombie has exited
                        pids.append(int(d.name))
            except OSError:
                continue
        return pids

    def wait_no_processes(self, within_s: float = 20.0) -> list[int]:
        t0 = time.monotonic()
        while time.monotonic() - t0 < within_s:
            left = self.processes()
            if not left:
                return []
            time.sleep(0.2)
        return self.processes()

    def cleanup(self) -> None:
        for pid in self.processes():
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


def _workers(main_pid: int) -> list[int]:
    """The pool workers of ``main_pid`` (its children, without the resource tracker)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            cmd = (d / "cmdline").read_bytes()
        except OSError:
            continue
        if ppid == main_pid and b"resource_tracker" not in cmd:
            out.append(int(d.name))
    return out


def _statuses(m: Matrix) -> dict[str, tuple[str, str]]:
    return {k: (json.loads(v)["status"], json.loads(v)["reason"]) for k, v in m.records().items()}


@pytest.fixture
def matrix(tmp_path):
    made: list[Matrix] = []

    def make(jobs: int = 1) -> Matrix:
        made.append(Matrix(tmp_path, jobs))
        return made[-1]

    yield make
    for m in made:
        m.cleanup()


def _assert_clean(res: subprocess.CompletedProcess) -> None:
    assert "Traceback" not in res.stdout + res.stderr, res.stdout + res.stderr


def test_kill9_of_the_main_process_then_resume(matrix):
    m = matrix(jobs=2)
    proc = m.start()
    done = m.wait_records(1, proc)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert m.wait_no_processes() == [], "workers or the resource tracker outlived a kill -9"
    done = m.records()  # what finished, however many got in before the kill
    assert done
    res = m.run()
    _assert_clean(res)
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"{len(done)} finished before (kept" in res.stdout
    assert "took over the stale lock of pid" in res.stderr
    after = m.records()
    assert len(after) == 4
    for k, v in done.items():  # nothing finished is lost nor redone
        assert after[k] == v, k
    assert all(s == "ok" for s, _ in _statuses(m).values()), _statuses(m)
    assert m.wait_no_processes() == []


def test_kill9_of_a_worker_then_resume(matrix):
    m = matrix(jobs=1)
    proc = m.start()
    m.wait_records(1, proc)
    time.sleep(0.3)  # the next run is submitted as soon as the record is stored
    workers = _workers(proc.pid)
    assert len(workers) == 1, workers
    os.kill(workers[0], signal.SIGKILL)
    out, err = proc.communicate(timeout=PATIENCE_S)
    assert "Traceback" not in out + err, out + err
    assert proc.returncode == 0, out + err  # the matrix goes on past a crashed run
    st = _statuses(m)
    crashed = [k for k, (s, r) in st.items() if "killed from outside by SIGKILL" in r]
    assert len(crashed) == 1 and st[crashed[0]][0] == "error", st
    assert sum(s == "ok" for s, _ in st.values()) == 3, st
    res = m.run()
    _assert_clean(res)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "1 run recorded as lost to a crashed worker" in res.stdout
    assert "3 finished before (kept" in res.stdout
    assert all(s == "ok" for s, _ in _statuses(m).values()), _statuses(m)
    assert m.wait_no_processes() == []


def _immutable(path: Path, on: bool) -> None:
    if os.geteuid() == 0:
        subprocess.run(["chattr", "+i" if on else "-i", str(path)], check=True)
    else:
        path.chmod(0o555 if on else 0o755)


def test_output_made_read_only_mid_run(matrix):
    m = matrix(jobs=1)
    proc = m.start()
    done = m.wait_records(1, proc)
    dirs = [m.out, *[p for p in m.out.iterdir() if p.is_dir()]]
    for d in dirs:
        _immutable(d, True)
    try:
        out, err = proc.communicate(timeout=PATIENCE_S)
    finally:
        for d in dirs:
            _immutable(d, False)
    assert "Traceback" not in out + err, out + err
    assert proc.returncode == 1, out + err
    lines = [x for x in err.splitlines() if "error:" in x]
    assert len(lines) == 1 and "cannot write" in lines[0] and str(m.out) in lines[0], err
    assert "every run finished before it is kept" in lines[0]
    for k, v in done.items():
        assert m.records()[k] == v
    assert m.wait_no_processes() == []
    res = m.run()
    _assert_clean(res)
    assert res.returncode == 0, res.stdout + res.stderr
    assert len(m.records()) == 4
    assert all(s == "ok" for s, _ in _statuses(m).values())


def test_sigterm_stops_cleanly_and_resumes(matrix):
    m = matrix(jobs=2)
    proc = m.start()
    m.wait_records(1, proc)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode in (143, 130), (proc.returncode, out, err)
    assert "Traceback" not in out + err, out + err
    assert "terminated" in err
    assert m.wait_no_processes() == [], "a worker outlived SIGTERM"
    done = m.records()
    res = m.run()
    _assert_clean(res)
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"{len(done)} finished before (kept" in res.stdout
    assert all(s == "ok" for s, _ in _statuses(m).values())


@pytest.fixture
def tiny_disk(tmp_path):
    """A 64 kB tmpfs (root only: mount(2)); its own ENOSPC, no other file system filled."""
    where = tmp_path / "tiny"
    where.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root; the full-disk case is untested here")
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(where)],
                         capture_output=True, text=True)  # fmt: skip
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {res.stderr.strip()}")
    yield where
    subprocess.run(["umount", "-l", str(where)], check=False)


def test_a_full_disk_is_one_line_and_exit_1(tiny_disk):
    """`run` into a 64 kB file system: the trajectory CSV (~280 kB) cannot be written: one line
    naming the file and ENOSPC, exit 1, no traceback, no temporary file left behind."""
    out = tiny_disk / "out"
    res = subprocess.run(
        [sys.executable, "-m", "reports.cli", "run", "rp-stiffness", "--backend", "denoc",
         "--out", str(out)],
        cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True,
        timeout=PATIENCE_S,
    )  # fmt: skip
    assert "Traceback" not in res.stdout + res.stderr, res.stdout + res.stderr
    assert res.returncode == 1, res.stdout + res.stderr
    lines = [x for x in res.stderr.splitlines() if "error:" in x]
    assert len(lines) == 1, res.stderr
    assert "No space left on device" in lines[0] and str(out) in lines[0], lines
    assert not list(out.rglob("*.tmp")), "a half-written temporary file was left"
