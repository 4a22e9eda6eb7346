"""Each law declares its own starting gains: ``init-scenario --controller`` for a new law file.

A plug-in law (a file on the law path, or ``module:Class`` next to the output) that declares
``starting_gains`` gets a scenario through the real CLI, and that scenario runs; one that does
not gets a one-line error naming the law and what to add.  Reference for the gains: the
task-row inertia 1 / (J M^-1 J^T)_ii recomputed here from the robot's mass matrix and Jacobian
(not from the starter's code).
"""

from __future__ import annotations

import math
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from cli_helpers import ROOT, cli

import denoc
import scenarios.controllers as controllers
from reports.cli.main import main
from scenarios import load_scenario, run_scenario
from scenarios.controllers.base import has_starting_gains

PUSHER = '''
"""A plug-in law: task-space spring-damper, with its own starting gains."""
import numpy as np

from scenarios.controllers.base import Controller, Gain, StartingGains, sig


class Pusher(Controller):
    name = "pusher"
    description = "task-space spring-damper that starts its own scenarios"
    gains = {
        "K": Gain("task", "N/m", "stiffness", None),
        "B": Gain("task", "N s/m", "damping", 0.0),
    }

    def law(self, u):
        e = self.task.error(self.setup.x_D, u.x)
        return u.J.T @ (self.K["K"] @ e - self.K["B"] @ u.xd), np.empty(0)

    @classmethod
    def starting_gains(cls, start):
        K = np.array([sig(2.0 * m * start.omega**2) for m in start.m_task])
        B = np.array([sig(3.0 * start.omega * m) for m in start.m_task])
        J = start.J
        return StartingGains(
            gains={"K": K, "B": B, "K_vq": start.joint_damping(0.2)},
            equation="tau = J^T (K (x_D - x) - B xd) - K_vq qd + g",
            rules={"K": "2 m_i omega^2", "B": "3 omega m_i"},
            zeta_q=0.2,
            loop_stiffness=J.T @ np.diag(K) @ J,
            loop_damping=J.T @ np.diag(B) @ J,
        )
'''

SILENT = """
import numpy as np

from scenarios.controllers.base import Controller


class Silent(Controller):
    name = "silent"
    description = "a law that cannot start a scenario"

    def law(self, u):
        return np.zeros(len(u.q)), np.empty(0)
"""

#: puts the directory argv[1] on the law path, then runs the CLI's own main on the rest
WITH_LAW_DIR = (
    "import sys; import scenarios.controllers as c; c.__path__.append(sys.argv[1]); "
    "from reports.cli.main import main; sys.exit(main(sys.argv[2:]))"
)


@pytest.fixture
def law_dir(tmp_path, monkeypatch):
    d = tmp_path / "laws"
    d.mkdir()
    (d / "pusher.py").write_text(PUSHER)
    (d / "silent.py").write_text(SILENT)
    monkeypatch.setattr(controllers, "__path__", [*controllers.__path__, str(d)])
    yield d
    for m in ("pusher", "silent"):
        sys.modules.pop(f"scenarios.controllers.{m}", None)


def _expected_gains(path) -> dict[str, np.ndarray]:
    """The Pusher's K and B for the RP at the file's own start pose and rows, from M and J."""
    data = tomllib.loads(path.read_text())
    robot = denoc.load_robot("rp")
    q0 = np.array(data["initial"]["q"])
    rows = data["task"]["rows"]
    Jv = robot.jacobian(q0)[3:]  # position rows: the analytic Jacobian is the geometric one
    J = Jv[["xyz".index(r) for r in rows]]
    m = 1.0 / np.diag(J @ np.linalg.inv(robot.mass_matrix(q0)) @ J.T)
    w = 2.0 * math.pi * 5.0  # the default 5 Hz bandwidth
    return {
        "K": np.array([float(f"{2.0 * mi * w * w:.4g}") for mi in m]),
        "B": np.array([float(f"{3.0 * w * mi:.4g}") for mi in m]),
    }


def _runs(path) -> None:
    res = run_scenario(load_scenario(path), "denoc")
    assert res.status == "ok", res.reason
    assert res.stats["contact_events"] >= 1 and res.stats["peak_force"] > 1.0


@pytest.mark.slow  # the CLI in a fresh interpreter, then the run
def test_a_new_law_file_on_the_law_path_starts_a_scenario(tmp_path, law_dir):
    names = [c["name"] for c in controllers.list_controllers()]
    assert "pusher" in names and has_starting_gains(controllers.load_controller("pusher"))
    out = tmp_path / "push.toml"
    argv = ["init-scenario", "rp", "--controller", "pusher", "--duration", "0.3", "-o", str(out)]
    r = subprocess.run(
        [sys.executable, "-c", WITH_LAW_DIR, str(law_dir), *argv],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert 'law = "pusher"   # tau = J^T (K (x_D - x) - B xd) - K_vq qd + g' in text
    assert "#     K: 2 m_i omega^2" in text and "zeta_q = 0.2 " in text
    gains = tomllib.loads(text)["controller"]["gains"]
    assert set(gains) == {"K", "B", "K_vq"}
    for g, want in _expected_gains(out).items():
        np.testing.assert_allclose(gains[g], want, rtol=1e-12, err_msg=g)
    _runs(out)


@pytest.mark.slow  # the CLI in a fresh interpreter, then the run
def test_a_module_class_law_next_to_the_output_starts_a_scenario(tmp_path):
    (tmp_path / "mylaws.py").write_text(PUSHER)
    out = tmp_path / "mine.toml"
    r = cli(
        "init-scenario", "rp", "--controller", "mylaws:Pusher", "--duration", "0.3", "-o", str(out)
    )
    assert r.returncode == 0, r.stderr
    assert tomllib.loads(out.read_text())["controller"]["law"] == "mylaws:Pusher"
    _runs(out)  # the scenario finds mylaws.py next to itself, as init-scenario did


def test_a_law_without_starting_gains_is_named(tmp_path, capsys, law_dir):
    out = tmp_path / "x.toml"
    assert main(["init-scenario", "rp", "--controller", "silent", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "'silent'" in err and "starting_gains" in err and "--controller" in err, err
    assert not out.exists()


def test_every_library_law_declares_its_starting_gains():
    # whatever laws the package holds, each can start a scenario
    for name, cls in controllers.registry().items():
        assert has_starting_gains(cls), name
