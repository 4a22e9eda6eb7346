"""Force-control metrics of one run, defined once for every loop and backend (docs/sweeps.md).

From the uniform samples of a run (``t`` s, the contact force ``f`` (N, 3) on the end-effector,
its position ``ee`` (N, 3) m and ``plane_pos`` (N,) m along the plane's unit normal ``n``):

* ``settling_time`` (s): from the contact onset until the force norm |f| stays within
  ``SETTLE_BAND`` (2 %) of its target: the desired force where the scenario has one (the norm of
  the force rows of ``desired.wrench``, when not zero), else the final value |f(t_end)|.  The
  end of the last excursion outside the band is located by linear interpolation between the two
  samples around it.  NaN without contact, and when the force is outside the band at the end.
* ``overshoot`` (1): peak |f| over final |f|, minus 1 (the peak over the samples, as
  ``peak_force``; NaN without contact or with a zero final force).
* ``steady_force_err`` (N): final |f| minus the desired force (NaN without a desired force).
* ``max_penetration`` (m): the largest n . ee - plane_pos over the samples, 0 if never inside.
* ``stable`` (bool): true exactly when ``outcome`` is ``settled`` or ``tracking``.
* ``outcome`` (text, :data:`OUTCOMES`), from the end of the run:

  - ``diverged``, ``error``: the run ended so (its status; ``skipped`` reads ``error``);
  - ``no contact``: it never touched the plane;
  - ``lost contact``: it touched the plane and is out of contact at the end (zero force at
    the last sample);
  - ``settled``: the force stayed within ``SETTLE_BAND`` (2 %) of its target (the desired
    force, else its final value) over at least the last ``SETTLE_WINDOW`` (10 %) of the time
    in contact (the settling time's criterion);
  - ``tracking``: the plane is moving at the end and, over that same final window, the force
    follows a straight line in time (the least-squares line) to within the 2 % band of the
    final force: the steady response of a spring-damper loop to a plane at constant speed is
    a force ramp (docs/sweeps.md gives the closed form);
  - ``oscillating``: in contact at the end, neither settled nor tracking.
"""

from __future__ import annotations

import math

import numpy as np

from .environment import penetrations

#: relative band of the settling time (2 %, the usual control-engineering criterion)
SETTLE_BAND = 0.02
#: the force must have been in the band over this fraction of the time in contact, at the end
SETTLE_WINDOW = 0.10

#: the outcomes of a run (the sweep's ``outcome`` column); the first two are ``stable``
OUTCOMES = ("settled", "tracking", "oscillating", "lost contact", "no contact", "diverged", "error")

METRICS = (
    "settling_time",
    "overshoot",
    "steady_force_err",
    "max_penetration",
    "stable",
    "outcome",
)


def desired_force(w_D: np.ndarray, rows: list[str]) -> float | None:
    """The norm of the force rows (x, y, z) of the desired wrench ``w_D`` (N), None when zero."""
    f = [float(w) for w, r in zip(w_D, rows, strict=True) if r in ("x", "y", "z")]
    v = float(np.linalg.norm(f)) if f else 0.0
    return v if v > 0.0 else None


def force_metrics(
    t: np.ndarray,
    f: np.ndarray,
    ee: np.ndarray,
    plane_pos: np.ndarray,
    normal: np.ndarray,
    contact_t: float,
    desired: float | None = None,
    status: str = "ok",
) -> dict[str, float | bool]:
    """The :data:`METRICS` of one run's samples (shapes and units: module docstring).

    ``contact_t`` (s) the first contact onset (NaN: none); ``desired`` (N) the desired force
    or None; ``status`` the run's status (only ``ok`` can be stable)."""
    nan = math.nan
    out: dict[str, float | bool | str] = {
        "settling_time": nan,
        "overshoot": nan,
        "steady_force_err": nan,
        "max_penetration": nan,
        "stable": False,
        "outcome": status if status in ("diverged", "error") else "error",
    }
    t = np.asarray(t, dtype=float)
    if len(t) == 0:
        return out
    out.update(_outcome_and_stable(t, f, plane_pos, contact_t, desired, status))
    fn = np.sqrt(np.einsum("ij,ij->i", f, f))
    pen = penetrations(normal, ee, plane_pos)
    out["max_penetration"] = max(0.0, float(np.max(pen))) if np.all(np.isfinite(pen)) else nan
    final = float(fn[-1])
    if desired is not None:
        out["steady_force_err"] = final - desired
    touched = math.isfinite(contact_t) and contact_t <= t[-1]
    finite = bool(np.all(np.isfinite(fn)))
    if not touched or not finite:
        return out
    if final > 0.0:
        out["overshoot"] = float(np.max(fn)) / final - 1.0
    target = desired if desired is not None else final
    band = SETTLE_BAND * abs(target)
    k0 = int(np.searchsorted(t, contact_t, side="left"))
    dev = np.abs(fn[k0:] - target) - band  # > 0: outside the band
    outside = np.flatnonzero(dev > 0.0)
    if len(dev) == 0 or dev[-1] > 0.0:
        return out  # not settled (or no sample in contact)
    if len(outside) == 0:
        t_in = contact_t  # in the band from the first sample in contact on
    else:
        k = outside[-1]  # last sample outside; k + 1 is inside (dev <= 0)
        a, b = dev[k], dev[k + 1]
        ta, tb = t[k0 + k], t[k0 + k + 1]
        t_in = ta + (tb - ta) * a / (a - b)  # where |f - target| - band crosses 0
    out["settling_time"] = max(0.0, t_in - contact_t)
    return out


def _outcome_and_stable(t, f, plane_pos, contact_t: float, desired, status: str) -> dict:
    """``outcome`` and ``stable`` (module docstring) of a run's samples."""
    if status != "ok":
        return {"outcome": status if status == "diverged" else "error", "stable": False}
    fn = np.sqrt(np.einsum("ij,ij->i", f, f))
    if not (math.isfinite(contact_t) and contact_t <= t[-1]):
        return {"outcome": "no contact", "stable": False}
    if not np.all(np.isfinite(fn)):
        return {"outcome": "oscillating", "stable": False}
    if fn[-1] == 0.0:
        return {"outcome": "lost contact", "stable": False}
    final = float(fn[-1])
    target = desired if desired is not None else final
    t0 = t[-1] - SETTLE_WINDOW * (t[-1] - contact_t)
    k = t >= t0
    if np.count_nonzero(k) >= 1 and np.all(np.abs(fn[k] - target) <= SETTLE_BAND * abs(target)):
        return {"outcome": "settled", "stable": True}
    moving = len(t) >= 2 and abs(plane_pos[-1] - plane_pos[-2]) > 0.0
    if moving and np.count_nonzero(k) >= 3:
        a, b = np.polyfit(t[k], fn[k], 1)
        resid = np.abs(fn[k] - (a * t[k] + b))
        if np.all(resid <= SETTLE_BAND * final):
            return {"outcome": "tracking", "stable": True}
    return {"outcome": "oscillating", "stable": False}


def trajectory_metrics(traj, scenario, contact_t: float, status: str = "ok") -> dict:
    """:func:`force_metrics` of a trajectory DataFrame (scenarios.result.columns) of
    ``scenario`` (its plane normal and desired wrench)."""
    a = traj.to_numpy(dtype=float)  # one array: column look-ups by position (a sweep's hot path)
    col = {c: k for k, c in enumerate(traj.columns)}

    def block(*names):
        return a[:, [col[c] for c in names]]

    return force_metrics(
        a[:, col["t"]],
        block("f_x", "f_y", "f_z"),
        block("ee_x", "ee_y", "ee_z"),
        a[:, col["plane_pos"]],
        scenario.plane.normal,
        contact_t,
        desired_force(scenario.setup.w_D, scenario.task.names),
        status,
    )
