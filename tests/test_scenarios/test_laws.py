"""A law is one file; plug-in laws on both loops; user law files and their errors.

References: the closed-form quasi-static contact force of a task-space spring-damper (not the
code), the shared loop for the compiled one (the same kernels, docs/compiled.md), Python's own
traceback for the reported file and line.
"""

from __future__ import annotations

import sys
import tomllib

import pytest
import tomli_w

import scenarios.controllers as controllers
from reports.verdict.summary import deviations
from scenarios import load_scenario, run_scenario, scenario_path

SPRING_DAMPER = '''
"""A fifth law: task-space spring-damper, tau = J^T (K (x_D - x) - B xd)."""
import numpy as np

from scenarios.controllers.base import Controller, Gain
from scenarios.controllers.kernel import X_POSE, X_POSE_D, X_RATE, gain_index, law_kernel
from scenarios.kernels.task import jt, wrap_row

GAINS = {
    "K": Gain("task", "N/m", "stiffness", None),
    "B": Gain("task", "N s/m", "damping", 0.0),
}
_K = gain_index(GAINS, "K")
_B = gain_index(GAINS, "B")


@law_kernel
def spring_damper_kernel(t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot):
    m = X.shape[1]
    f = W[0]
    for i in range(m):
        acc = 0.0
        for j in range(m):
            e = wrap_row(rows[j], X[X_POSE_D, j] - X[X_POSE, j])
            acc += K[_K, i, j] * e - K[_B, i, j] * X[X_RATE, j]
        f[i] = acc
    jt(Ja, f, tau)
    return 0


class SpringDamper(Controller):
    name = "spring-damper"
    description = "task-space spring-damper"
    gains = GAINS
    kernel = spring_damper_kernel

    def law(self, u):
        return self.run_kernel(u)
'''


def _scenario(tmp_path, law: str, gains: dict, duration: float = 1.0, name="plug.toml") -> str:
    data = tomllib.loads(scenario_path("rp-stiffness").read_text())
    data.pop("paper", None)
    data["duration"] = duration
    data["controller"] = {"law": law, "gains": gains}
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return str(path)


@pytest.fixture
def fifth_law(tmp_path, monkeypatch):
    d = tmp_path / "laws"
    d.mkdir()
    (d / "spring_damper.py").write_text(SPRING_DAMPER)
    monkeypatch.setattr(controllers, "__path__", [*controllers.__path__, str(d)])
    yield
    sys.modules.pop("scenarios.controllers.spring_damper", None)


def test_a_fifth_library_law_is_one_file(tmp_path, fifth_law):
    names = [c["name"] for c in controllers.list_controllers()]
    assert {"stiffness", "impedance", "admittance", "hybrid"} <= set(names)
    assert "spring-damper" in names and len(set(names)) == len(names)
    K, B = 300.0, 100.0
    sc = load_scenario(
        _scenario(tmp_path, "spring-damper", {"K": [K, K], "B": [B, B], "K_vq": [0.0, 0.0]})
    )
    ref = run_scenario(sc, "denoc")
    res = run_scenario(sc, "denoc-compiled")
    assert ref.status == "ok" and res.status == "ok", (ref.reason, res.reason)
    # the two loops call the same kernels, and the port is scipy's RK45 step for step: they
    # differ by round-off in the few numpy products left in the shared loop (J^T w_E, Ja qd),
    # which the 9e5 N/m plane multiplies; the library RP bounds (test_compiled.TOL["rp"])
    assert res.stats["steps"] == ref.stats["steps"]
    d = deviations(res.trajectory, ref.trajectory)
    assert d["dev_q_max"] <= 1e-13 and d["dev_ee_max"] <= 1e-13 and d["dev_f_max"] <= 5e-8, d
    # closed form: in contact the end-effector moves with the plane (v = -0.05 m/s, a = 0), so
    # along x the law's force balances the spring of the plane, k d = K (x_D - x) + B |v| with
    # x = s(t) + d:  f = (K (x_D - s) + B |v|) / (1 + K / k), s(1 s) = 0.35 - 0.05 = 0.30 m
    tr = ref.trajectory
    x_D, s, k = tr["ee_x"].iloc[0], 0.30, 9.0e5
    f_ref = (K * (x_D - s) + B * 0.05) / (1.0 + K / k)
    # residual transient of the y row and the arm's dynamics at 0.64 s after contact (measured
    # 1e-3 N); 0.02 N is 0.15 % of the 14.6 N, far below a wrong sign or gain (> 1 N)
    assert abs(-tr["f_x"].iloc[-1] - f_ref) < 0.02


USER_LAWS = '''
import numpy as np

from scenarios.controllers import Controller, Gain
from scenarios.controllers.kernel import X_POSE, X_POSE_D, law_kernel
from scenarios.kernels.task import jt


@law_kernel
def spring_kernel(t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot):
    f = W[0]
    for i in range(X.shape[1]):
        f[i] = K[0, i, i] * (X[X_POSE_D, i] - X[X_POSE, i])
    jt(Ja, f, tau)
    return 0


class Spring(Controller):
    """Kernel only: the default law() calls it on the shared loop."""
    name = "spring"
    gains = {"K": Gain("task", "N/m", "stiffness", None)}
    kernel = spring_kernel


class PD(Controller):
    name = "pd"
    gains = {"K": Gain("task", "N/m", "stiffness", None)}

    def law(self, u):
        e = self.task.error(self.setup.x_D, u.x)
        if u.t > 0.1:
            return 1 / int(u.t * 0), np.empty(0)
        return u.J.T @ (self.K["K"] @ e), np.empty(0)


class Wrong(Controller):
    name = "wrong"
    gains = {}

    def law(self, u):
        return np.zeros(len(u.q) + 1), np.empty(0)
'''


@pytest.fixture
def user_dir(tmp_path):
    (tmp_path / "mylaws.py").write_text(USER_LAWS)
    # files that would shadow the project's packages if the directory were on sys.path
    (tmp_path / "scenarios.py").write_text("raise RuntimeError('shadowed scenarios')\n")
    (tmp_path / "numpy.py").write_text("raise RuntimeError('shadowed numpy')\n")
    return tmp_path


def test_user_law_next_to_the_scenario(user_dir):
    path_before = list(sys.path)
    sc = load_scenario(_scenario(user_dir, "mylaws:Spring", {"K": [300.0, 300.0]}, 0.5))
    assert sys.path == path_before  # the directory is never put on sys.path
    assert sc.controller_cls.__module__.startswith(controllers.USER_PACKAGE + ".")
    assert sc.controller_cls.__module__ in sys.modules  # so pickle finds the class
    import pickle

    assert pickle.loads(pickle.dumps(sc.controller_cls)) is sc.controller_cls
    # a kernel-only plug-in runs on both loops, and they agree as the library laws do
    a, b = run_scenario(sc, "denoc"), run_scenario(sc, "denoc-compiled")
    assert a.status == "ok" and b.status == "ok", (a.reason, b.reason)
    assert deviations(a.trajectory, b.trajectory)["dev_q_max"] <= 1e-13
    # loaded again (the matrix's workers re-load from the file): the same class
    sc2 = load_scenario(sc.source)
    assert sc2.controller_cls is sc.controller_cls


def test_user_law_error_names_file_line_and_time(user_dir):
    sc = load_scenario(_scenario(user_dir, "mylaws:PD", {"K": [300.0, 300.0]}, 0.3))
    r = run_scenario(sc, "denoc")
    assert r.status == "error"
    line = USER_LAWS.splitlines().index("            return 1 / int(u.t * 0), np.empty(0)") + 1
    assert r.reason.startswith("law 'mylaws:PD' raised ZeroDivisionError: "), r.reason
    assert f"at mylaws.py:{line} (at t = 0.1" in r.reason, r.reason
    # no kernel: the compiled loop skips it, naming the law and what to add
    c = run_scenario(sc, "denoc-compiled")
    assert c.status == "skipped" and "mylaws:PD" in c.reason and "kernel" in c.reason


def test_wrong_shape_names_law_and_shapes(user_dir):
    sc = load_scenario(_scenario(user_dir, "mylaws:Wrong", {}, 0.1))
    r = run_scenario(sc, "denoc")
    assert r.status == "error"
    assert "law 'mylaws:Wrong' returned tau_law of shape (3,), expected (2,)" in r.reason


def test_unknown_module_next_to_the_scenario(tmp_path):
    from scenarios.errors import ScenarioError

    with pytest.raises(ScenarioError, match="cannot import nolaws"):
        load_scenario(_scenario(tmp_path, "nolaws:PD", {}))


def test_law_kernel_signature_is_the_documented_one():
    from scenarios.controllers.kernel import LAW_SIG
    from scenarios.controllers.stiffness import stiffness_kernel

    assert stiffness_kernel.nopython_signatures == [LAW_SIG]
    assert len(LAW_SIG.args) == 14
