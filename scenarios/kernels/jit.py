"""The numba options of every kernel of the closed loop (scenarios/kernels, the law kernels,
scenarios/compiled).

``_nrt: False`` drops numba's reference counting (an atomic increment and decrement per array
view and per call): no kernel allocates (all scratch is passed in), and the counting cost about
a third of a right-hand side of the RP (the DeNOC kernels run the same way,
denoc/kernels/kinematics.py).
"""

from __future__ import annotations

from pathlib import Path

JIT = {"cache": True, "_nrt": False}

#: this package's directory: the numba caches of the law kernels and of the compiled loop are
#: keyed on its sources (they inline these kernels)
KERNELS_DIR = Path(__file__).resolve().parent
