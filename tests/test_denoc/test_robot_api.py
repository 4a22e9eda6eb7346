"""denoc.Robot's input handling: any array-like of the right length gives the same numbers as
contiguous float64 (the kernels' fast path), bad input raises ValueError naming it."""

from __future__ import annotations

import numpy as np
import pytest

import denoc

ROBOT = denoc.load_robot("kuka_kr5_arc")
RNG = np.random.default_rng(11)
Q, QD, X = (RNG.uniform(-1.0, 1.0, 6) for _ in range(3))

# name -> (method, arguments)
CALLS = {
    "forward_dynamics": (ROBOT.forward_dynamics, (Q, QD, X)),
    "inverse_dynamics": (ROBOT.inverse_dynamics, (Q, QD, X)),
    "mass_matrix": (ROBOT.mass_matrix, (Q,)),
    "bias_forces": (ROBOT.bias_forces, (Q, QD)),
    "gravity_torques": (ROBOT.gravity_torques, (Q,)),
    "ee_pose": (ROBOT.ee_pose, (Q,)),
    "jacobian": (ROBOT.jacobian, (Q,)),
}


def _strided(a: np.ndarray) -> np.ndarray:
    buf = np.zeros(2 * len(a))
    buf[::2] = a
    return buf[::2]


@pytest.mark.parametrize("name", list(CALLS))
@pytest.mark.parametrize(
    "convert",
    [list, tuple, _strided, lambda a: np.asfortranarray(a[:, None])[:, 0]],
    ids=["list", "tuple", "strided", "fortran-view"],
)
def test_other_array_likes_give_the_same_numbers(name, convert):
    fn, args = CALLS[name]
    want = fn(*args)
    got = fn(*[convert(a) for a in args])
    # the same kernel on the same float64 values: bit for bit
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("name", list(CALLS))
def test_bad_input_through_the_conversion_path_is_named(name):
    fn, args = CALLS[name]
    with pytest.raises(ValueError, match=r"has 6 joints: q has shape \(5,\)"):
        fn(list(args[0][:5]), *args[1:])
    with pytest.raises(ValueError, match="non-finite value in q"):
        fn(_strided(np.full(6, np.nan)), *args[1:])
    with pytest.raises(ValueError, match="q must be 6 numbers"):
        fn(["a"] * 6, *args[1:])
