"""The bad-input promise as a property (hypothesis): a ``--set`` KEY=VALUE or a sweep design
drawn from the documented schema (docs/scenarios.md, docs/sweeps.md), including huge, tiny,
non-finite, negative, mistyped and malformed values and misspelt keys, through the real CLI in
a fresh interpreter, ends in one of two ways only:

* exit 0 or 1 with a result (the run's record and summary.csv; the sweep's sweep.csv), or
* exit 2 with one line ``denoc-bench COMMAND: error: ...``,

never a traceback, and never more than MAX_RSS_MB of memory (the peak resident set of the
process and its workers; the limits of docs/reliability.md keep every accepted request far
below it).  Deterministic (``derandomize``, no example database) and bounded: a dozen examples
each, a few seconds per example (a short scenario: duration 0.02 s, wall limit 5 s).
"""

from __future__ import annotations

import math
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[2]
#: the documented bound on memory of any request (MB, peak RSS of the process and its workers)
MAX_RSS_MB = 1500
SETTINGS = settings(
    max_examples=10,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)

# -- the schema's keys (docs/scenarios.md) and values of every kind ----------------------------
NUMBER_KEYS = [
    "duration", "output.dt", "control.rate_hz", "integrator.rtol", "integrator.atol",
    "integrator.max_step", "integrator.first_step", "integrator.wall_limit_s",
    "integrator.max_joint_rate", "plane.stiffness", "plane.damping", "plane.position",
    "plane.tangential_damping", "controller.sigma_min", "controller.gains.K_p",
    "controller.gains.K_p[1]", "controller.gains.K_F[0]", "controller.gains.K_vq",
    "native.mujoco.dt", "native.pybullet.dt", "native.drake.accuracy", "plane.motion.velocity",
]  # fmt: skip
OTHER_KEYS = [
    "integrator.max_events", "integrator.method", "controller.law", "initial.q", "initial.qd",
    "task.rows", "plane.normal", "native.contact", "output.dtt", "plane.stifness", "nope",
    "controller.gains.K_p[7]", "controller.gains.K_p[-1]", "[", "duration.x",
]  # fmt: skip

FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e-12, 1e-9, 5e-324, 1e300, 1e308, -1.0, 1e7, 0.5]),
)


def _toml_number(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


VALUES = st.one_of(
    FLOATS.map(_toml_number),
    st.integers(min_value=-(10**20), max_value=10**20).map(str),
    st.lists(FLOATS.map(_toml_number), min_size=0, max_size=4).map(lambda v: f"[{', '.join(v)}]"),
    st.sampled_from(
        [
            '"RK45"',
            '"Radau"',
            '"nope"',
            '"stiffness"',
            "true",
            '""',
            "[[1,2],[3]]",
            "[",
            "1e",
            "{a = 1}",
            '"\\u00e9"',
            "x" * 300,
        ]
    ),  # fmt: skip
)
#: values a run accepts (the gains, stiffness and tolerances of the shipped scenarios' order):
#: drawn as often as the hostile ones, so that both outcomes of the promise are exercised
PLAUSIBLE = {
    "plane.stiffness": st.floats(1e3, 1e6),
    "plane.damping": st.floats(0.0, 100.0),
    "controller.gains.K_p": st.floats(10.0, 1e4),
    "controller.gains.K_p[1]": st.floats(10.0, 1e4),
    "controller.gains.K_vq": st.floats(1.0, 500.0),
    "integrator.rtol": st.floats(1e-10, 1e-4),
    "integrator.max_step": st.floats(1e-3, 1.0),
    "duration": st.floats(0.005, 0.05),
}
SETS = st.one_of(
    st.tuples(st.sampled_from(NUMBER_KEYS + OTHER_KEYS), VALUES).map(lambda kv: "=".join(kv)),
    st.sampled_from(sorted(PLAUSIBLE)).flatmap(lambda k: PLAUSIBLE[k].map(lambda v: f"{k}={v!r}")),
)


def _bound(x: float) -> str:
    return _toml_number(x)


RANGE = st.tuples(
    st.sampled_from(["plane.stiffness", "controller.gains.K_p[0]", "output.dt", "duration", "x"]),
    FLOATS.map(_bound),
    FLOATS.map(_bound),
    st.one_of(st.integers(min_value=-1, max_value=4), st.sampled_from([100_001, 10**7])).map(str),
    st.sampled_from(["", ":log", ":lin"]),
).map(lambda t: ("--range", f"{t[0]}={t[1]}:{t[2]}:{t[3]}{t[4]}"))
GRID = st.tuples(
    st.sampled_from(["plane.stiffness", "controller.gains.K_p", "integrator.method", "duration"]),
    st.lists(VALUES, min_size=1, max_size=3),
).map(lambda t: ("--grid", f"{t[0]}={','.join(t[1])}"))
RANDOM = st.tuples(
    st.sampled_from(["plane.stiffness", "controller.gains.K_p[1]"]),
    FLOATS.map(_bound),
    FLOATS.map(_bound),
    st.one_of(st.integers(min_value=0, max_value=3), st.sampled_from([100_001, 10**8])).map(str),
).map(lambda t: ("--random", f"{t[0]}={t[1]}:{t[2]}", "--samples", t[3]))
PLAUSIBLE_RANGE = st.tuples(
    st.sampled_from(["plane.stiffness", "controller.gains.K_p[0]", "plane.damping"]),
    st.floats(1.0, 1e4),
    st.floats(1e4, 1e5),
    st.integers(min_value=2, max_value=3),
    st.sampled_from(["", ":log"]),
).map(lambda t: ("--range", f"{t[0]}={t[1]!r}:{t[2]!r}:{t[3]}{t[4]}"))
DESIGNS = st.one_of(
    st.lists(st.one_of(RANGE, GRID, RANDOM), min_size=1, max_size=2),
    PLAUSIBLE_RANGE.map(lambda r: [r]),
)


def _run(argv: list[str]) -> tuple[int, str, str, float]:
    """(exit code, stdout, stderr, peak RSS in MB of the process and its workers)."""
    p = subprocess.Popen(
        [sys.executable, "-m", "reports.cli", *argv],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        errors="replace",
        env={**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "200"},
    )
    out, err = p.communicate(timeout=240)
    # the peak over every child this process has reaped: a bound that holds for this one
    rss_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return p.returncode, out, err, rss_mb


def _check(cmd: str, argv: list[str], result_file: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "out"
        rc, stdout, stderr, rss = _run([*argv, "--out", str(out)])
        where = f"denoc-bench {' '.join(argv)}\n{stderr[-2000:]}"
        if os.environ.get("DENOC_PROPERTY_LOG"):  # what the examples were (for docs)
            with open(os.environ["DENOC_PROPERTY_LOG"], "a") as f:
                f.write(f"{rc} {rss:.0f}MB {' '.join(argv[8:])[:150]}\n")
        assert "Traceback" not in stdout + stderr, where
        assert rss < MAX_RSS_MB, f"{rss:.0f} MB: {where}"
        if rc == 2:
            lines = [x for x in stderr.splitlines() if x.strip()]
            errors = [x for x in lines if x.startswith(f"denoc-bench {cmd}: error: ")]
            assert len(errors) == 1, where
            assert all(x == errors[0] or x.startswith(("usage: ", " ", "note: ")) for x in lines), (
                where
            )
            assert len(errors[0]) <= 400, where
        else:
            assert rc in (0, 1), f"exit {rc}: {where}"
            assert (out / result_file).is_file(), f"exit {rc} without {result_file}: {where}"


@pytest.mark.slow  # a dozen CLI processes
@SETTINGS
@given(sets=st.lists(SETS, min_size=1, max_size=2))
def test_any_set_is_a_result_or_one_line(sets):
    argv = ["run", "rp-stiffness", "--backend", "denoc", "--wall-limit", "5",
            "--set", "duration=0.02"]  # fmt: skip
    for s in sets:
        argv += ["--set", s]
    _check("run", argv, "summary.csv")


@pytest.mark.slow  # a dozen CLI processes
@SETTINGS
@given(design=DESIGNS)
def test_any_sweep_design_is_a_result_or_one_line(design):
    argv = ["sweep", "rp-stiffness", "--backend", "denoc", "--wall-limit", "5",
            "--set", "duration=0.02"]  # fmt: skip
    for flags in design:
        argv += list(flags)
    _check("sweep", argv, "sweep.csv")
