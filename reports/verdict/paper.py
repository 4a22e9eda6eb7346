"""Numbers of Udai & Saha (2018) that the report sets beside ours (shared/paper/NOTES.md).

Table 2: CPU times (s) of the MATLAB 2013a models on an Intel i7 at 2.667 GHz.  The RP runs
simulate 1 s; the KUKA KR5 Arc runs 0.5 s of simulated time.
"""

from __future__ import annotations

CONTROLLERS = ("stiffness", "impedance", "admittance", "hybrid")

#: (robot family, controller) -> (DeNOC CPU s, SimMechanics CPU s)
TABLE2: dict[tuple[str, str], tuple[float, float]] = {
    ("rp", "stiffness"): (1.63, 2.58),
    ("rp", "impedance"): (1.09, 1.80),
    ("rp", "admittance"): (2.84, 4.03),
    ("rp", "hybrid"): (34.47, 39.00),
    ("kuka", "stiffness"): (36.39, 62.44),
    ("kuka", "impedance"): (18.14, 20.09),
    ("kuka", "admittance"): (18.52, 17.84),
    ("kuka", "hybrid"): (208.23, 314.23),
}

#: simulated time (s) behind the Table 2 numbers
TABLE2_SIM_S = {"rp": 1.0, "kuka": 0.5}

ROBOT_TITLES = {"rp": "RP robot", "kuka": "KUKA KR5 Arc"}


def robot_family(robot: str) -> str:
    """'rp' or 'kuka' for the built-in robots; the robot's own name otherwise."""
    r = str(robot).lower()
    if r.startswith("kuka"):
        return "kuka"
    if r == "rp" or r.startswith("rp_") or r.startswith("rp-"):
        return "rp"
    return r


def report_order(robot: str, controller: str, name: str) -> tuple:
    """Sort key of a scenario in the report: RP, then KUKA, then others; controllers in the
    paper's order (stiffness, impedance, admittance, hybrid), then by name."""
    fam = robot_family(robot)
    fam_i = {"rp": 0, "kuka": 1}.get(fam, 2)
    ctrl_i = CONTROLLERS.index(controller) if controller in CONTROLLERS else len(CONTROLLERS)
    return (fam_i, fam, ctrl_i, str(name))


#: results the paper reports beyond contact time and forces, computed from our trajectories:
#: (robot family, controller) -> [(label, paper value, quantity)], quantities as in
#: :func:`trajectory_quantity`.  Sources: section 5.1 (RP: "moves the end-effector to the left of
#: X by 0.032 m at 1 s") and section 6 (KUKA: joints 4-6 "within +-1.0 Nm with initial surge of
#: +-8.0 Nm", means 0.142, -0.534 and 0.0 Nm).  The KUKA's start pose and plane motion are not
#: given by the paper (ours are docs/scenarios.md's choice): those rows compare shapes, not
#: numbers.
PAPER_EXTRA: dict[tuple[str, str], list[tuple[str, float, str]]] = {
    ("rp", "stiffness"): [("EE pushed along -x by the end (m)", 0.032, "ee_dx")],
    ("kuka", "stiffness"): [
        ("mean tau4 (Nm)", 0.142, "mean_tau4"),
        ("mean tau5 (Nm)", -0.534, "mean_tau5"),
        ("mean tau6 (Nm)", 0.0, "mean_tau6"),
        ("peak |tau4..6| (Nm)", 8.0, "peak_tau456"),
    ],
}


def trajectory_quantity(df, quantity: str) -> float:
    """One reported quantity of a trajectory DataFrame: ``ee_dx`` = x(0) - x(end) (m),
    ``mean_tauK`` the time mean of tauK over the output samples, ``peak_tau456`` the largest
    |tau4|, |tau5|, |tau6| (Nm)."""
    import numpy as np

    if quantity == "ee_dx":
        return float(df["ee_x"].iloc[0] - df["ee_x"].iloc[-1])
    if quantity.startswith("mean_tau"):
        return float(df[quantity[5:]].mean())
    if quantity == "peak_tau456":
        return float(np.max(np.abs(df[["tau4", "tau5", "tau6"]].to_numpy())))
    raise KeyError(quantity)
