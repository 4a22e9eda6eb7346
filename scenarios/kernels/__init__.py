"""The closed loop's arithmetic, written once as allocation-free numba kernels.

Both loops call these: the Python faces (:class:`scenarios.task.TaskSpace`,
:class:`scenarios.environment.Plane`, the :class:`~scenarios.controllers.Controller` classes)
that the shared loop (scenarios/loops/shared.py) calls, and the compiled loop
(scenarios/compiled).  One job per module:

* :mod:`.linalg`: LU with partial pivoting (real, complex), one-sided Jacobi SVD, the damped
  solve ``J^-1 b`` (undamped iff square and s_min >= sigma_min, else Nakamura's damped least
  squares);
* :mod:`.task`: roll-pitch-yaw of a rotation, the task pose, the analytic Jacobian
  ``E(rpy)^-1 J_w`` with its singular fallback, the wrapped task error, the sensed wrench on
  the task rows, ``Ja^T f``;
* :mod:`.plane`: the plane's motion (packed segments), its penalty contact force and spring-part
  rate, the gap of the event function;
* :mod:`.law`: the law-kernel contract (LAW_SIG, the rows of X, the scratch sizes, the flags);
* :mod:`.control`: the common part of every law's torque, ``tau_law + g_hat - K_vq qd``.

They are decorated with the numba disk cache keyed on this package's sources
(denoc/kernels/cache.py): an edit of any of them compiles afresh.  The law kernels
(scenarios/controllers) and the compiled loop inline them and key their own caches on this
directory too (:data:`.jit.KERNELS_DIR`).
"""

from pathlib import Path

import denoc
from denoc.kernels.cache import keyed_cache

from .jit import JIT, KERNELS_DIR

_DENOC_DIR = Path(denoc.__file__).resolve().parent

# keyed on denoc/*.py too: these inline denoc.geometry.rpy_into
with keyed_cache("loopkernels-", [KERNELS_DIR, _DENOC_DIR], KERNELS_DIR):
    from . import control, law, linalg, plane, task  # noqa: F401

__all__ = ["JIT", "KERNELS_DIR", "control", "law", "linalg", "plane", "task"]
