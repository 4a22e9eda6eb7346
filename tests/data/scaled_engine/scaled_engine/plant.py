"""Two plug-in engines built on denoc's model, with a dense solve instead of denoc's O(n)
forward dynamics (so they differ from denoc by rounding):

* ``RoundedPlant``: the robot as it is;
* ``HeavyPlant``: the robot with link :data:`HEAVY_LINK` 3 % heavier (mass and inertia: the
  same shape, denser), the kind of modelling error a cross-validation bench must catch.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from backends.denoc_backend import DenocPlant

#: the link (0-based) made heavier, and by how much
HEAVY_LINK = 2
HEAVY_FACTOR = 1.03


class _Dense(DenocPlant):
    """denoc's plant on the (scaled) model, with a dense forward dynamics."""

    factor = 1.0
    engine_version = "0.1.0"

    def __init__(self, model) -> None:
        links = list(model.links)
        lk = links[HEAVY_LINK]
        links[HEAVY_LINK] = dataclasses.replace(
            lk, mass=lk.mass * self.factor, inertia=np.asarray(lk.inertia) * self.factor
        )
        super().__init__(dataclasses.replace(model, links=tuple(links)))
        self._damping = np.array([j.damping for j in model.joints], dtype=float)

    def forward_dynamics(self, q, qd, tau):
        r = self.robot
        qd = np.asarray(qd, float)
        rhs = np.asarray(tau, float) - r.bias_forces(q, qd) - r.gravity_torques(q)
        rhs -= self._damping * qd  # M qdd + h + g + damping qd = tau, as denoc
        return np.linalg.solve(r.mass_matrix(q), rhs)


class RoundedPlant(_Dense):
    name = engine = "rounded"
    engine_name = "denoc-dense"


class HeavyPlant(_Dense):
    name = engine = "heavy"
    engine_name = "denoc-dense-heavy"
    factor = HEAVY_FACTOR
