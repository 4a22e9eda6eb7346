"""What the commands print in a terminal of 80 columns (a pseudo-terminal of that size) and
into a pipe (rich's 80 columns, or run's 150): every name a user has to type (scenario, robot,
engine, backend label, loop, law, module, file path) whole, never an ellipsis, no line
wider than the terminal except a single word longer than it; and the layout of
reports/cli/term.py that guarantees it, at any width.  The names come from the command's own
data (the library, the loop registry, the robot files), not from its output."""

from __future__ import annotations

import os
import random
import re
from io import StringIO
from pathlib import Path

import pytest
from rich.console import Console
from tty_helpers import broken_names, piped_cli, too_wide, tty_cli

from reports.cli.term import Col, Tally, plural, print_table, say

ROOT = Path(__file__).resolve().parents[2]
MODES = ["pipe", "tty80"]


def _cli(mode: str, *args: str) -> tuple[int, str]:
    return piped_cli(*args) if mode == "pipe" else tty_cli(*args, columns=80)


def _check(out: str, names, width: int = 80) -> None:
    assert "…" not in out, out
    assert broken_names(out, names) == [], out
    assert too_wide(out, width) == [], out


# -- the layout, at any width -----------------------------------------------------------------
def _name(rng: random.Random, lo: int, hi: int) -> str:
    alphabet = "abcdefghijklmnopqrstuvwxyz0123456789-_./"
    return "n" + "".join(rng.choice(alphabet) for _ in range(rng.randint(lo, hi)))


@pytest.mark.parametrize("width", [20, 40, 80, 120])
@pytest.mark.parametrize("seed", range(6))
def test_print_table_never_cuts_a_word(width: int, seed: int) -> None:
    """Random tables (names up to 1.5 times the width, prose, numbers) at several widths:
    every name whole, no ellipsis, no line wider than the width unless it is one word."""
    rng = random.Random(seed)
    ncols = rng.randint(2, 11)
    cols = [Col(f"column {i}", rng.choice(["left", "right"])) for i in range(ncols)]
    rows, names = [], set()
    for _ in range(rng.randint(1, 6)):
        row = []
        for _ in range(ncols):
            kind = rng.random()
            if kind < 0.5:
                v = _name(rng, 2, int(1.5 * width))
                names.add(v)
            elif kind < 0.8:
                v = " ".join(_name(rng, 1, 8) for _ in range(rng.randint(1, 12)))
            else:
                v = f"{rng.uniform(-1e6, 1e6):.4g}"
            row.append(v)
        rows.append(row)
    buf = StringIO()
    con = Console(file=buf, width=width, highlight=False, color_system=None)
    print_table(
        con, cols, rows, title="a title", keys=rng.randint(1, 2), group=rng.choice([None, 0])
    )
    out = buf.getvalue()
    _check(out, names, width)


def test_print_table_layouts() -> None:
    """The layouts in order: one table when it fits; one per group value; split columns,
    the key repeated; header: value lines when not even the key and one column fit."""
    cols = ["scenario", "backend", Col("x", "right"), Col("y", "right")]
    rows = [["s-" + "a" * 20, "denoc", "1.0", "2.0"], ["s-" + "b" * 20, "mujoco", "3.0", "4.0"]]

    def at(width: int, **kw) -> str:
        buf = StringIO()
        print_table(Console(file=buf, width=width, color_system=None), cols, rows, **kw)
        return buf.getvalue()

    one = at(80)
    assert one.count("┏") == 1 and "scenario" in one
    grouped = at(40, group=0, keys=2)
    assert grouped.count("┏") == 2 and f"scenario {'s-' + 'a' * 20}:" in grouped
    split = at(20, group=0, keys=2)  # per group, then the columns split: backend repeated
    assert split.count("┏") == 4 and split.count("backend") == 4
    records = at(10, keys=2)
    assert "┏" not in records and "  scenario:" in records and "  y: 4.0" in records


def test_say_wraps_at_spaces_only() -> None:
    buf = StringIO()
    long = "x" * 50
    say(Console(file=buf, width=20, color_system=None), f"a b c {long} d e")
    assert buf.getvalue().splitlines() == ["a b c", long, "d e"]


def test_plural() -> None:
    assert [plural(n, "run") for n in (0, 1, 2)] == ["0 runs", "1 run", "2 runs"]
    assert plural(1, "scenario") == "1 scenario" and plural(3, "record file") == "3 record files"


def test_tally_counts_against_the_profile() -> None:
    """ok: ended as expected (ok, or the divergence the shipped profile measured); failed:
    ended otherwise; skipped: the loop cannot do it; the three add up to the total."""
    from reports.verdict.gate import load_profile

    profile = load_profile(None)
    t = Tally(profile)
    assert t.add("rp-stiffness", "denoc", "ok") == "ok"
    assert t.add("rp-stiffness", "denoc", "diverged") == "failed"
    assert t.add("rp-stiffness", "pinocchio", "error") == "failed"
    assert t.add("rp-stiffness", "mujoco", "skipped") == "skipped"
    # a (scenario, backend) the profile expects to diverge
    sc, be = _expected_divergence(profile)
    assert t.add(sc, be, "diverged") == "ok"
    assert t.add(sc, be, "ok") == "failed"  # as the gate: the profile needs re-measuring
    assert (t.total, t.ok, t.failed, t.skipped) == (6, 2, 3, 1)
    assert t.closing_line(2.04) == "6 runs: 2 ok, 3 failed, 1 skipped in 2.0 s wall"
    notes = t.notes()
    assert notes[0] == "1 run diverged as the tolerance profile measured (counted ok)"
    assert notes[1].startswith("3 runs failed (") and "1 error" in notes[1]
    one = Tally()
    one.add("s", "b", "ok")
    assert one.closing_line(2.0) == "1 run: 1 ok, 0 failed, 0 skipped in 2.0 s wall"


def _expected_divergence(profile) -> tuple[str, str]:
    from scenarios.format.library import list_scenarios
    from scenarios.loops import all_labels

    for s in list_scenarios():
        for label in all_labels():
            if profile.expected_status(s["name"], label) == "diverged":
                return s["name"], label
    raise AssertionError("no library run is expected to diverge")


# -- the commands -------------------------------------------------------------------------------
def _list_names() -> set[str]:
    import denoc
    from backends import backend_status
    from scenarios.controllers import list_controllers
    from scenarios.format.library import list_scenarios
    from scenarios.loops import LOOPS, all_labels

    names = set(denoc.builtin_robots()) | set(all_labels()) | set(LOOPS)
    names |= {b["name"] for b in backend_status()}
    for name in denoc.builtin_robots():
        src = denoc.load_robot(name).model.source
        names |= {os.path.basename(src), os.path.dirname(src)}
    for s in list_scenarios():
        names |= {s["name"], s["robot"], s["controller"], s["library"]}
    for c in list_controllers():
        names |= {c["name"], c["module"]}
    return names


@pytest.mark.slow  # the CLI in a subprocess (a pseudo-terminal or a pipe)
@pytest.mark.parametrize("mode", MODES)
def test_list(mode: str) -> None:
    rc, out = _cli(mode, "list")
    assert rc == 0, out
    names = _list_names()
    assert max(map(len, names)) >= 20  # the long ones are there: module paths, directories
    _check(out, names)


@pytest.fixture(scope="module")
def long_robot(tmp_path_factory) -> Path:
    """The RP robot under a long name, in a file of a long path."""
    d = tmp_path_factory.mktemp("t") / "robots-kept-in-a-directory-with-a-long-name" / "sub-dir"
    d.mkdir(parents=True)
    text = (ROOT / "denoc" / "robots" / "rp.toml").read_text(encoding="utf-8")
    assert 'name = "rp"' in text
    text = text.replace('name = "rp"', 'name = "rp-robot-of-a-user-with-a-long-name-0123456789"')
    p = d / "my_rp_robot_with_a_long_file_name.toml"
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.slow  # the CLI in a subprocess (a pseudo-terminal or a pipe)
@pytest.mark.parametrize("mode", MODES)
def test_check(mode: str, long_robot: Path) -> None:
    from backends.tolerances import QUANTITIES

    rc, out = _cli(mode, "check", str(long_robot), "--states", "2", "--backend", "pinocchio",
                   "--backend", "mujoco")  # fmt: skip
    assert rc == 0, out
    names = {"pinocchio", "mujoco", "rp-robot-of-a-user-with-a-long-name-0123456789"}
    _check(out, names | set(QUANTITIES))


@pytest.fixture(scope="module")
def long_scenario(tmp_path_factory, long_robot: Path) -> Path:
    """rp-stiffness under a name longer than the terminal, on the long-named robot's file."""
    text = (ROOT / "scenarios" / "library" / "rp-stiffness.toml").read_text(encoding="utf-8")
    assert 'name = "rp-stiffness"' in text and 'robot = "rp"' in text
    text = text.replace('name = "rp-stiffness"', f'name = "{LONG_SCENARIO}"')
    text = text.replace('robot = "rp"', f'robot = "{long_robot.as_posix()}"')
    p = tmp_path_factory.mktemp("sc") / "long.toml"
    p.write_text(text, encoding="utf-8")
    return p


LONG_SCENARIO = "rp-stiffness-" + "-".join(["of-a-user-who-names-scenarios-at-length"] * 3)


@pytest.mark.slow  # the CLI in a subprocess (a pseudo-terminal or a pipe)
@pytest.mark.parametrize("mode", MODES)
def test_run(mode: str, long_scenario: Path, long_robot: Path, tmp_path: Path) -> None:
    assert len(LONG_SCENARIO) > 100
    out_dir = tmp_path / ("a-matrix-directory-" + "x" * 70)
    rc, out = _cli(mode, "run", str(long_scenario), "rp-admittance", "--backend", "denoc",
                   "--backend", "denoc-compiled", "--out", str(out_dir))  # fmt: skip
    assert rc == 0, out
    names = {LONG_SCENARIO, "rp-admittance", "denoc", "denoc-compiled", str(long_robot),
             str(out_dir / "summary.csv")}  # fmt: skip
    _check(out, names, 150 if mode == "pipe" else 80)  # run gives a pipe 150 columns
    for label in ("denoc", "denoc-compiled"):  # a row of each run, its status with it
        assert re.search(rf"│ {re.escape(label)} +│ ok ", out), out


@pytest.mark.slow  # the CLI in a subprocess (a pseudo-terminal or a pipe)
@pytest.mark.parametrize("mode", MODES)
def test_bench(mode: str) -> None:
    rc, out = _cli(mode, "bench", "--sizes", "6", "--backend", "denoc", "--no-compile-time")
    assert rc == 0, out
    _check(out, {"denoc", "kuka_kr5_arc", "rp", "chain", "forward_dynamics", "mass_matrix",
                 "bias_forces", "jacobian"})  # fmt: skip


# -- the matrix's closing line ------------------------------------------------------------------
# the folder's runs by verdict (reports/verdict/verdict.py), the report's header's counts
CLOSING = re.compile(
    r"^(\d+) (runs?): (\d+) agrees, (\d+) disagrees, (\d+) diverged, (\d+) error, "
    r"(\d+) skipped, (\d+) unchecked( \(.*\))? in \d+\.\d s wall$"
)


def _closing(out: str) -> tuple:
    """(runs, agrees, disagrees, diverged, error, skipped, unchecked, the line)."""
    lines = [m for x in out.splitlines() if (m := CLOSING.match(x))]
    assert len(lines) == 1, out
    m = lines[0]
    n = int(m[1])
    counts = tuple(int(m[i]) for i in range(3, 9))
    assert m[2] == ("run" if n == 1 else "runs")
    assert sum(counts) == n
    return (n, *counts, m[0])


@pytest.mark.slow  # the CLI in a subprocess (a pseudo-terminal or a pipe)
def test_matrix_closing_line_one_run(tmp_path: Path) -> None:
    rc, out = piped_cli("matrix", "--scenario", "rp-stiffness", "--backend", "denoc",
                        "--out", str(tmp_path / "m"))  # fmt: skip
    assert rc == 0, out
    assert _closing(out)[:7] == (1, 1, 0, 0, 0, 0, 0)
    assert "matrix: 1 scenario x 1 backend (denoc) = 1 run;" in out


@pytest.mark.slow  # the CLI in a subprocess (a pseudo-terminal or a pipe)
def test_matrix_closing_line_counts_failures(tmp_path: Path) -> None:
    """rp-stiffness, and a copy of it started at a joint rate above the runaway limit (it
    diverges at once, a divergence no profile measured): 2 runs, 1 ok, 1 failed, named."""
    runaway = tmp_path / "runaway.toml"
    text = (ROOT / "scenarios" / "library" / "rp-stiffness.toml").read_text(encoding="utf-8")
    assert 'name = "rp-stiffness"' in text and "qd = [0.0, 0.0]" in text
    text = text.replace('name = "rp-stiffness"', 'name = "rp-runaway"')
    runaway.write_text(text.replace("qd = [0.0, 0.0]", "qd = [5000.0, 0.0]"), encoding="utf-8")
    rc, out = piped_cli("matrix", "--scenario", "rp-stiffness", "--scenario", str(runaway),
                        "--backend", "denoc", "--out", str(tmp_path / "m"))  # fmt: skip
    assert rc == 0, out  # without --gate a failed run is reported, not an exit code
    assert _closing(out)[:7] == (2, 1, 0, 1, 0, 0, 0)
    assert "matrix: 2 scenarios x 1 backend (denoc) = 2 runs;" in out
    assert "1 run failed (1 diverged); their reasons are in the report" in out


@pytest.mark.slow  # the CLI in a subprocess (a pseudo-terminal or a pipe)
def test_matrix_counts_a_measured_divergence_ok(tmp_path: Path) -> None:
    """kuka-impedance on pybullet-native diverges (the law's task-space damping held over each
    step, docs/native.md), as the shipped tolerance profile measured: counted ok (the gate
    passes it too), and said so on its own line."""
    rc, out = piped_cli("matrix", "--scenario", "kuka-impedance", "--backend",
                        "pybullet-native", "--out", str(tmp_path / "m"), "--gate")  # fmt: skip
    assert rc == 0, out
    assert re.search(r"^  diverged kuka-impedance +pybullet-native ", out, re.M), out
    assert _closing(out)[:7] == (2, 1, 0, 1, 0, 0, 0)  # denoc, the reference, is added
    assert "(1 diverged as the tolerance profile records for the library)" in _closing(out)[7]
    assert "1 run diverged as the tolerance profile measured (counted ok)" in out
    assert "gate: PASS: 2 runs: 1 agrees, 0 disagrees, 1 diverged" in out
