"""Verdicts on robots the project does not ship (the UR5 and the Panda of example-robot-data,
made runnable by ``init-scenario``), with errors injected where a user's engine could have
them (issue 21):

* a plug-in engine (entry-point group ``denoc_bench.engines``, registered by a real
  distribution's metadata on the path) that is denoc's model with a dense solve agrees with
  denoc; the same engine with one link 3 % heavier disagrees by orders of magnitude over its
  bound, and the gate fails on it;
* on every native engine, a contact force of the wrong sign, a contact stiffness mapped at
  half its value and the torque of each joint sent to another disagree;
* no run whose deviation passes 1 cm or a quarter of the reference's peak force agrees
  (checked on every run of this module, and on the issue's example: kuka-stiffness on
  mujoco-native at dt 1e-3).
"""

from __future__ import annotations

import importlib
import shutil
from pathlib import Path

import pandas as pd
import pytest
from cli_helpers import ROOT
from robot_helpers import robot_data_file

from reports.cli import main
from reports.runs.record import RunRecord
from reports.verdict.bounds import CAP_EE, CAP_F_SHARE
from reports.verdict.summary import deviations
from reports.verdict.verdict import Judge
from scenarios import load_scenario, run_scenario

# slow: whole runs of 6- and 7-dof arms on the shared loop and on every native engine
pytestmark = pytest.mark.slow

ROBOTS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp"),
}
NATIVE = ["mujoco", "pybullet", "drake"]


@pytest.fixture(scope="module")
def scenario_files(tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("robots")
    out = {}
    for name, (suffix, ee) in ROBOTS.items():
        shutil.copy(robot_data_file(suffix), base / f"{name}.urdf")
        scen = base / f"{name}-stiffness.toml"
        rc = main(["init-scenario", str(base / f"{name}.urdf"), "--ee-link", ee,
                   "--duration", "0.3", "-o", str(scen)])  # fmt: skip
        assert rc == 0
        out[name] = scen
    return out


@pytest.fixture
def plugins(tmp_path, monkeypatch):
    """The test engines ``rounded`` and ``heavy`` (tests/data/scaled_engine) installed as a
    distribution on sys.path: its dist-info declares the entry points."""
    src = ROOT / "tests" / "data" / "scaled_engine"
    site = tmp_path / "site"
    shutil.copytree(src / "scaled_engine", site / "scaled_engine")
    info = site / "denoc_bench_scaled_engine-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: denoc-bench-scaled-engine\nVersion: 0.1.0\n"
    )
    (info / "entry_points.txt").write_text(
        "[denoc_bench.engines]\nrounded = scaled_engine.plant:RoundedPlant\n"
        "heavy = scaled_engine.plant:HeavyPlant\n"
    )
    monkeypatch.syspath_prepend(str(site))
    import backends.registry as reg

    reg._plugins.cache_clear()
    reg._plugin_class.cache_clear()
    yield
    reg._plugins.cache_clear()
    reg._plugin_class.cache_clear()


def _no_agreement_past_the_caps(summary: pd.DataFrame) -> None:
    """No run whose deviation passes 1 cm or a quarter of the reference's peak agrees."""
    for _, rows in summary.groupby("scenario"):
        ref = rows[rows["backend"] == "denoc"]
        peak = float(ref["peak_force"].iloc[0])
        agree = rows[rows["verdict"] == "agrees"]
        assert (agree["dev_ee_max"] <= CAP_EE).all(), agree
        assert (agree["dev_f_max"] <= CAP_F_SHARE * peak).all(), agree


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_a_heavier_link_disagrees_and_fails_the_gate(robot, scenario_files, plugins, tmp_path,
                                                     capsys):  # fmt: skip
    out = tmp_path / "out"
    rc = main(["run", str(scenario_files[robot]), "--backend", "denoc", "--backend", "rounded",
               "--backend", "heavy", "--out", str(out)])  # fmt: skip
    assert rc == 0, capsys.readouterr().out
    s = pd.read_csv(out / "summary.csv").set_index("backend")
    # a dense solve instead of denoc's O(n) recursion: rounding only
    assert s.loc["rounded", "verdict"] == "agrees", s.loc["rounded", "verdict_reason"]
    assert s.loc["heavy", "verdict"] == "disagrees"

    def ratio(b: str) -> float:
        """The largest deviation over its bound (q, end-effector, force)."""
        return max(s.loc[b, f"dev_{x}_max"] / s.loc[b, f"bound_{x}"] for x in ("q", "ee", "f"))

    # orders of magnitude apart: the 3 % link far over its bound (third link, measured 80x on
    # the Panda, 470x on the UR5), the rounding-only engine far inside it (2e-5 of it)
    assert ratio("heavy") > 50, ratio("heavy")
    assert ratio("rounded") < 1e-3, ratio("rounded")
    _no_agreement_past_the_caps(s.reset_index())
    capsys.readouterr()
    assert main(["gate", str(out)]) == 1
    text = capsys.readouterr().out
    assert f"FAIL {robot}-stiffness / heavy / verdict: disagrees" in text
    assert "rounded" not in text.split("gate: FAIL")[1].split("FAIL", 1)[1]
    # without the heavy engine's run the folder passes
    for p in (out / f"{robot}-stiffness").glob("heavy.*"):
        p.unlink()
    (out / "summary.csv").unlink()
    assert main(["gate", str(out)]) == 0, capsys.readouterr().out


# ------------------------------------------------------------------------- the native engines
def _sim_class(engine: str):
    mod = importlib.import_module(f"backends.{engine}_native")
    return mod, next(v for k, v in vars(mod).items() if k.endswith("Sim"))


def _inject(monkeypatch, engine: str, fault: str, sc) -> None:
    # the Python driver: the faults are injected into its stepper's methods (MuJoCo's compiled
    # driver calls MuJoCo itself, and is tested equal to this one: test_native_lean.py)
    monkeypatch.setenv("DENOC_NATIVE_DRIVER", "python")
    mod, cls = _sim_class(engine)
    if fault == "sign":
        right = cls.contact_force

        def flipped(self):
            f, active = right(self)
            return -f, active

        monkeypatch.setattr(cls, "contact_force", flipped)
    elif fault == "stiffness":
        if engine == "mujoco":
            right_ref = mod.solref_of
            monkeypatch.setattr(
                mod, "solref_of", lambda K, c, a, d=mod.IMPEDANCE: right_ref(0.5 * K, c, a, d)
            )
        else:  # K_E on the plane body too: Bullet and Drake put the two in series, K_E / 2
            monkeypatch.setattr(mod, "PLANE_STIFFNESS", sc.plane.stiffness)
    elif fault == "joint":
        right_step = cls.step
        monkeypatch.setattr(
            cls, "step", lambda self, t, tau, f: right_step(self, t, tau[::-1].copy(), f)
        )


def _judged(sc, path: Path, label: str, ref) -> dict:
    res = run_scenario(sc, label)
    engine, _, loop = label.partition("-")
    rec = RunRecord(scenario=sc.name, backend=label, engine=engine, loop=loop or "shared",
                    source=str(path), status=res.status, reason=res.reason)  # fmt: skip
    rec.dir = sc.name
    traj = res.trajectory if res.status == "ok" else None
    v = Judge().judge(rec, traj, ref.trajectory)
    d = deviations(traj, ref.trajectory) if traj is not None else {}
    v["ratio"] = max(d.get("dev_ee_max", 0.0) / v["bound_ee"], d.get("dev_f_max", 0.0) /
                     v["bound_f"]) if traj is not None else float("inf")  # fmt: skip
    if v["verdict"] == "agrees":  # never past the caps
        assert d["dev_ee_max"] <= CAP_EE
        assert d["dev_f_max"] <= CAP_F_SHARE * ref.stats["peak_force"]
    return v


@pytest.mark.parametrize("robot", list(ROBOTS))
@pytest.mark.parametrize("engine", NATIVE)
def test_native_faults_disagree(robot, engine, scenario_files, monkeypatch):
    from conftest import require_label

    label = f"{engine}-native"
    require_label(label)
    path = scenario_files[robot]
    sc = load_scenario(str(path))
    ref = run_scenario(sc, "denoc")
    assert ref.status == "ok", ref.reason
    right = _judged(sc, path, label, ref)
    for fault in ("sign", "stiffness", "joint"):
        with monkeypatch.context() as m:
            _inject(m, engine, fault, sc)
            v = _judged(load_scenario(str(path)), path, label, ref)
        assert v["verdict"] in ("disagrees", "diverged"), (fault, v)
        # the fault is seen beyond the engine's own error on this robot
        assert v["ratio"] > 1.5 * right["ratio"] or v["verdict"] == "diverged", (
            fault, v, right)  # fmt: skip


def test_the_issues_example_disagrees_and_says_which_setting():
    # kuka-stiffness on mujoco-native at dt 1e-3: 0.25 m off and no final force (issue 21)
    from scenarios.format.overrides import load_with_overrides

    ref = run_scenario(load_scenario("kuka-stiffness"), "denoc")
    sc = load_with_overrides("kuka-stiffness", ["native.mujoco.dt=1e-3"])
    path = Path(sc.source)
    res = run_scenario(sc, "mujoco-native")
    rec = RunRecord(scenario=sc.name, backend="mujoco-native", engine="mujoco", loop="native",
                    source=str(path), status=res.status, reason=res.reason,
                    overrides={"native.mujoco.dt": 1e-3})  # fmt: skip
    rec.dir = sc.name
    v = Judge().judge(rec, res.trajectory if res.status == "ok" else None, ref.trajectory)
    assert v["verdict"] in ("disagrees", "diverged"), v
    if v["verdict"] == "disagrees":
        assert "native.mujoco.dt" in v["verdict_reason"], v
    # and it is 1 cm or more off, or its force a quarter of the peak: never agrees
    d = deviations(res.trajectory, ref.trajectory)
    print(f"kuka-stiffness mujoco-native dt 1e-3: {v['verdict']}: {v['verdict_reason']}; {d}")
