"""The bad-input corpus (tests/bad_inputs/cases.toml) through the real CLI, one subprocess each.

Every case is a command line of ``python -m reports.cli`` (the entry point a user runs) with
its input files written into a sandbox of its own: ``in/`` (the files), ``out/`` (the only
place it may write), ``cwd/`` (its working directory).  A case fails on

* any Python traceback on stdout or stderr,
* an exit code other than the case's,
* an error message without the case's fragment, or one longer than MAX_LINE characters (an
  error quotes a short excerpt, never a whole 5 MB value),
* any file created or changed in the sandbox outside ``out/`` (nor beside the sandbox),
* a refusal slower than the case's bound: HOSTILE_BOUND_S for a hostile file (``hostile =
  true``: huge, deep, many joints), start-up of the interpreter included; BOUND_S otherwise.

The ordinary cases run through bad_inputs/forkrunner.py (one interpreter imports the CLI once
and forks one child per case, which calls reports.cli.main, the function `python -m
reports.cli` calls): a fresh interpreter costs ~1.5 s, mostly numba's import, times 100 cases.
The hostile cases run one at a time in fresh interpreters, so that their bound includes
start-up and measures the refusal, not the neighbours: up to HOSTILE_TRIES times, the best
counts.  Big files are generated here (GENERATORS), never committed.  The schema of a case
is at the top of cases.toml.
"""

from __future__ import annotations

import fcntl
import json
import os
import resource
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parents[1] / "bad_inputs"
CASES = tomllib.loads((HERE / "cases.toml").read_text(encoding="utf-8"))["case"]

#: the issue's bound for a hostile file, interpreter start-up included (s): on the CPU time of
#: the process (user + sys), which the load of a shared machine does not inflate; on an idle
#: 2-core machine its wall time is within ~10 % of it (docs/reliability.md gives measurements)
HOSTILE_BOUND_S = 2.0
#: and the wall time, loose: on a machine shared by several jobs a process waits for a core
HOSTILE_WALL_S = 8.0
#: tries of a hostile case, the minimum CPU time kept (a benchmark's minimum of repeats): the
#: interpreter's start-up alone takes 1.6 CPU-s of the 2.0 here (measured 2026-12-19), and a
#: case run beside PARALLEL others and another xdist worker measured 2.008 s at best of 3
HOSTILE_TRIES = 5
#: any other refusal: generous, since PARALLEL cases share 2 cores with other work (s)
BOUND_S = 60.0
PARALLEL = 3
#: the longest line a refusal may print (characters)
MAX_LINE = 400

RP = (ROOT / "denoc" / "robots" / "rp.toml").read_text(encoding="utf-8")
RP_STIFFNESS = (ROOT / "scenarios" / "library" / "rp-stiffness.toml").read_text(encoding="utf-8")
ARM2 = (HERE / "arm2.urdf").read_text(encoding="utf-8")


def _record(**over) -> str:
    rec = {"schema": 2, "scenario": "s1", "backend": "denoc", "status": "ok", "robot": "rp"}
    rec.update(over)
    return json.dumps(rec)


LAWS = (HERE / "misbehaving_laws.py").read_text(encoding="utf-8")
BASES = {
    "rp": RP,
    "rp-stiffness": RP_STIFFNESS,
    "arm2": ARM2,
    "record": _record(),
    "laws": LAWS,
}


def _sweep_header() -> str:
    """The header sweep.csv has for one swept key (plane.stiffness), from the sweep's own
    column list, so that a damaged table differs from a good one only in its damage."""
    from reports.runs.sweep import columns

    return ",".join(columns(["plane.stiffness"])) + "\n"


def _sweep_row(*first: str) -> str:
    n = len(_sweep_header().split(","))
    return ",".join([*first, *["0"] * (n - len(first))]) + "\n"


# -- generated files (big ones are never committed) -------------------------------------------
def _chain_urdf(n: int) -> str:
    inert = (
        '<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" '
        'ixz="0" iyz="0"/></inertial>'
    )
    parts = ['<?xml version="1.0"?>\n<robot name="chain">\n<link name="l0"/>\n']
    for i in range(1, n + 1):
        parts.append(
            f'<link name="l{i}">{inert}</link>\n<joint name="j{i}" type="revolute">'
            f'<parent link="l{i - 1}"/><child link="l{i}"/><origin xyz="0 0 0.1"/>'
            '<axis xyz="0 0 1"/></joint>\n'
        )
    return "".join(parts) + "</robot>\n"


def _toml_joints(n: int) -> str:
    joint = (
        '[[joints]]\ntype = "revolute"\na = 0.1\nalpha = 0.0\n[joints.link]\nmass = 1.0\n'
        "com = [0.0, 0.0, 0.0]\ninertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0]\n"
    )
    return 'name = "many"\n' + joint * n


GENERATORS = {
    # nested arrays 50000 deep, 100 kB: under the size limit, beyond the parser's recursion
    "deep_toml": lambda: "notes = " + "[" * 50_000 + "]" * 50_000 + "\n",
    "deep_scenario": lambda: RP_STIFFNESS + "\n[extra]\nx = " + "[" * 50_000 + "]" * 50_000,
    # 300 kB: over DENOC_MAX_TOML_BYTES (256 KiB)
    "oversize_toml": lambda: RP + "\n# " + "x" * 300_000 + "\n",
    # the 1e6-entry array (2 MB): refused on size before parsing
    "million_array": lambda: RP.replace(
        "com = [-0.0395, 0.0, 0.0]", "com = [" + "0," * 1_000_000 + "0]"
    ),
    # 120000 entries in 240 kB, just under the size limit: parsed, then refused with an excerpt
    "array_under_limit": lambda: RP.replace(
        "com = [-0.0395, 0.0, 0.0]", "com = [" + "0," * 120_000 + "0]"
    ),
    "many_joints_toml": lambda: _toml_joints(1001),
    "few_joints_toml": lambda: _toml_joints(6),
    # 40 MB: over DENOC_MAX_URDF_BYTES (32 MiB)
    "big_urdf": lambda: ARM2.replace("<robot", "<!-- " + "x" * 40_000_000 + " -->\n<robot", 1),
    # 20000 links, 6 MB: under the size limit, over DENOC_MAX_JOINTS
    "many_links_urdf": lambda: _chain_urdf(20_000),
    "binary": lambda: bytes(range(256)) * 64,
    "latin1_toml": lambda: RP.replace('name = "rp"', 'name = "rob\u00f6t"').encode("latin-1"),
    "utf16_toml": lambda: RP.encode("utf-16"),
    "latin1_scenario": lambda: RP_STIFFNESS.replace("RP, stiffness", "RP, st\u00e4rke").encode(
        "latin-1"
    ),
    "latin1_urdf": lambda: ARM2.replace('name="arm2"', 'name="b\u00e4r"').encode("latin-1"),
    "deep_json": lambda: "[" * 100_000 + "]" * 100_000,
    "big_record": lambda: _record(reason="x" * 9_000_000),
    # a resumed sweep's table that gained Latin-1 bytes (an editor saved it so)
    "latin1_sweep_csv": lambda: (
        _sweep_header() + _sweep_row("v1", "10000.0", "denoc", "ok", "caf\u00e9")
    ).encode("latin-1"),
    # a row of 3 fields before the last line: damage, not an interrupted append
    "ragged_sweep_csv": lambda: _sweep_header() + "v1,10000.0,denoc\n" + _sweep_row("v2"),
    # a 2 MB line (a foreign file under the name): refused before it is held, not parsed
    "long_line_sweep_csv": lambda: _sweep_header() + _sweep_row("v1", "x" * 2_000_000),
    "long_vector_scenario": lambda: RP_STIFFNESS.replace(
        "qd = [0.0, 0.0]", "qd = [" + "0.0, " * 5000 + "0.0]"
    ),
}


# -- running a case ---------------------------------------------------------------------------
@dataclass
class Result:
    case: dict
    sandbox: Path
    rc: int
    stdout: str
    stderr: str
    wall_s: float
    changed_outside: list[str]
    tries: list[float]  # wall time of each try (s)
    cpu: list[float]  # CPU time (user + sys) of each try (s), for the fresh-interpreter cases


def _content(spec: dict) -> bytes:
    if "gen" in spec:
        data = GENERATORS[spec["gen"]]()
    elif "text" in spec:
        data = spec["text"]
    else:
        data = BASES[spec["base"]]
        for old, new in spec.get("replace", []):
            assert old in data, f"base {spec['base']!r} has no {old!r}"
            data = data.replace(old, new)
        data += spec.get("append", "")
    return data if isinstance(data, bytes) else data.encode("utf-8")


def _snapshot(root: Path, skip: Path) -> dict[str, tuple[int, int]]:
    snap = {}
    for dirpath, dirnames, filenames in os.walk(root):
        d = Path(dirpath)
        if d == skip or skip in d.parents:
            dirnames[:] = []
            continue
        for name in filenames + dirnames:
            p = d / name
            if p == skip:
                continue
            try:
                st = p.lstat()
            except OSError:
                continue
            snap[str(p.relative_to(root))] = (st.st_size, st.st_mtime_ns)
    return snap


def _immutable(path: Path, on: bool) -> None:
    """A directory nobody may write in: chattr +i as root (root ignores modes), else 0555."""
    if os.geteuid() == 0:
        subprocess.run(["chattr", "+i" if on else "-i", str(path)], check=True)
    else:
        path.chmod(0o555 if on else 0o755)


def _prepare(case: dict, base: Path) -> tuple[Path, dict[str, str], list]:
    box = base / case["id"]
    for sub in ("in", "cwd"):
        (box / sub).mkdir(parents=True)
    out = box / "out"
    for name, spec in case.get("files", {}).items():
        target = box / "in" / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(_content(spec))
    for name, spec in case.get("out_files", {}).items():
        target = out / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(_content(spec))
    held = []
    setup = case.get("setup", "")
    if setup == "out-is-file":
        out.write_text("a file, not a directory\n")
    elif setup in ("out-immutable", "lock-held", "lock-stale"):
        out.mkdir(exist_ok=True)
        if setup == "out-immutable":
            _immutable(out, True)
            held.append(lambda: _immutable(out, False))
        else:
            lock = out / ".denoc-bench.lock"
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
            pid = os.getpid() if setup == "lock-held" else _dead_pid()
            os.write(fd, json.dumps({"pid": pid, "host": os.uname().nodename,
                                     "command": "matrix"}).encode())  # fmt: skip
            if setup == "lock-held":
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # this test process holds it
            else:
                os.close(fd)
            held.append(lambda: os.close(fd) if setup == "lock-held" else None)
    subst = {"in": str(box / "in"), "out": str(out), "box": str(box)}
    return box, subst, held


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _env(case: dict) -> dict[str, str]:
    return {"PYTHONPATH": str(ROOT), "COLUMNS": "200", **case.get("env", {})}


def _fresh(case: dict, base: Path, tries: int) -> Result:
    """A case in a fresh ``python -m reports.cli`` (start-up included in its time)."""
    box, subst, held = _prepare(case, base)
    args = [a.format(**subst) for a in case["args"]]
    try:
        before = _snapshot(box, box / "out")
        walls, cpus = [], []
        for _ in range(tries):
            t0 = time.perf_counter()
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            p = subprocess.run(
                [sys.executable, "-m", "reports.cli", *args],
                cwd=box / "cwd",
                env={**os.environ, **_env(case)},
                capture_output=True,
                text=True,
                errors="replace",
                timeout=BOUND_S + 30,
            )
            walls.append(time.perf_counter() - t0)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append((r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime))
            if min(cpus) < HOSTILE_BOUND_S and min(walls) < HOSTILE_WALL_S:
                break
        after = _snapshot(box, box / "out")
    finally:
        for undo in held:
            undo()
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    return Result(case, box, p.returncode, p.stdout, p.stderr, min(walls), changed, walls, cpus)


def _forked(cases: list[dict], base: Path) -> list[Result]:
    """The cases through bad_inputs/forkrunner.py: one subprocess imports the CLI once and
    forks a child per case, which calls reports.cli.main (see its docstring)."""
    prepared = [(c, *_prepare(c, base)) for c in cases]
    jobs, befores = [], []
    for c, box, subst, _ in prepared:
        befores.append(_snapshot(box, box / "out"))
        jobs.append(
            {
                "argv": [a.format(**subst) for a in c["args"]],
                "cwd": str(box / "cwd"),
                "env": _env(c),
                "stdout": str(base / f"{c['id']}.stdout"),
                "stderr": str(base / f"{c['id']}.stderr"),
            }
        )
    try:
        p = subprocess.run(
            [sys.executable, str(HERE / "forkrunner.py")],
            input=json.dumps(jobs),
            capture_output=True,
            text=True,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            timeout=BOUND_S * len(cases),
        )
    finally:
        for *_, held in prepared:
            for undo in held:
                undo()
    assert p.returncode == 0, p.stderr[-3000:]
    outcomes = json.loads(p.stdout.strip().splitlines()[-1])
    results = []
    for (c, box, _, _), job, before, o in zip(prepared, jobs, befores, outcomes, strict=True):
        after = _snapshot(box, box / "out")
        changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
        out = Path(job["stdout"]).read_text(errors="replace")
        err = Path(job["stderr"]).read_text(errors="replace")
        Path(job["stdout"]).unlink()
        Path(job["stderr"]).unlink()
        walls = [o["wall_s"]]
        results.append(Result(c, box, o["rc"], out, err, o["wall_s"], changed, walls, []))
    return results


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict[str, Result]:
    base = tmp_path_factory.mktemp("bad-inputs")
    ordinary = [c for c in CASES if not c.get("hostile")]
    hostile = [c for c in CASES if c.get("hostile")]
    out: dict[str, Result] = {r.case["id"]: r for r in _forked(ordinary, base)}
    for c in hostile:  # alone, in a fresh interpreter: the time bound includes start-up
        out[c["id"]] = _fresh(c, base, tries=HOSTILE_TRIES)
    # nothing beside the sandboxes: no case wrote outside its own directory tree
    stray = sorted(p.name for p in base.iterdir() if p.name not in {c["id"] for c in CASES})
    out["__stray__"] = stray  # type: ignore[assignment]
    return out


def test_corpus_is_large_and_well_formed() -> None:
    ids = [c["id"] for c in CASES]
    assert len(ids) == len(set(ids)), "case ids must be unique"
    assert len(CASES) >= 60
    for c in CASES:
        assert {"id", "args", "exit", "message"} <= set(c), c.get("id")
        assert c["exit"] in (1, 2), c["id"]  # a bad input never succeeds


@pytest.mark.slow  # the corpus: one CLI process per case (the results fixture)
def test_nothing_beside_the_sandboxes(results) -> None:
    assert results["__stray__"] == []


@pytest.mark.slow  # the corpus: one CLI process per case (the results fixture)
@pytest.mark.parametrize("case", CASES, ids=[c["id"] for c in CASES])
def test_case(case: dict, results) -> None:
    r = results[case["id"]]
    text = r.stdout + r.stderr
    where = f"[{case['id']}] denoc-bench {' '.join(case['args'])}\n{text[-3000:]}"
    assert "Traceback (most recent call last)" not in text, where
    assert r.rc == case["exit"], f"exit {r.rc}, expected {case['exit']}: {where}"
    assert case["message"] in text, f"no {case['message']!r} in the output: {where}"
    for line in r.stderr.splitlines():
        assert len(line) <= MAX_LINE, f"a {len(line)}-character line: {where}"
    assert r.changed_outside == [], f"written outside --out: {r.changed_outside}: {where}"
    for name in case.get("creates", []):
        assert (r.sandbox / "out" / name).exists(), f"{name} not built: {where}"
    if case.get("hostile"):
        took = f"refused in {r.cpu} s CPU, {r.tries} s wall"
        assert min(r.cpu) < HOSTILE_BOUND_S, f"{took}, bound {HOSTILE_BOUND_S} s CPU: {where}"
        assert r.wall_s < HOSTILE_WALL_S, f"{took}, bound {HOSTILE_WALL_S} s wall: {where}"
    else:
        assert r.wall_s < BOUND_S, f"refused in {r.tries} s, bound {BOUND_S} s: {where}"


#: stderr lines a refusal may print besides its error: argparse's usage (and its continuation
#: lines, indented), and notes or warnings before the error
_ASIDE = ("usage: ", " ", "note: ", "warning: ")


def test_every_command_has_a_case() -> None:
    from reports.cli.commands import COMMANDS

    assert set(COMMANDS) <= {c["args"][0] for c in CASES if c["args"]}


@pytest.mark.slow  # the corpus: one CLI process per case (the results fixture)
@pytest.mark.parametrize("case", CASES, ids=[c["id"] for c in CASES])
def test_error_prefix(case: dict, results) -> None:
    """Every refusal says ``denoc-bench COMMAND: error: ...`` on stderr (``denoc-bench:
    error:`` only without a command), and no other kind of error line."""
    from reports.cli.commands import COMMANDS

    r = results[case["id"]]
    command = case["args"][0] if case["args"] else ""
    prefix = f"denoc-bench {command}: " if command in COMMANDS else "denoc-bench: "
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    where = f"[{case['id']}] denoc-bench {' '.join(case['args'])}\n{r.stderr[-3000:]}"
    assert r.rc != 0, where
    errors = [x for x in lines if x.startswith(prefix + "error: ")]
    assert errors, f"no line starts with {prefix + 'error: '!r}: {where}"
    for x in lines:
        if x.startswith(prefix + "error: "):
            continue
        assert "error:" not in x.lower(), f"an error line in another form: {x!r}: {where}"
        assert x.startswith(_ASIDE) or x.startswith(prefix + "note: "), f"{x!r}: {where}"
