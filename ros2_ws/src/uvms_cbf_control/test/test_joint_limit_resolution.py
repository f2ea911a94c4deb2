"""joint_limited_resolution: eq. (20) with the arm rates kept inside the joint-limit rows (D25)."""

import numpy as np

from uvms_cbf_control.kinematic_cbf import (
    joint_limit_bounds,
    joint_limited_resolution,
    redundancy_resolution,
)

RNG = np.random.default_rng(3)
W = np.array([10.0] * 3 + [20.0] * 3 + [1.0] * 4)


def test_bounds_follow_the_barriers():
    lo, hi = joint_limit_bounds(np.array([0.0, 1.0]), np.array([-1.0, 0.0]), np.array([1.0, 1.5]), 2.0)
    assert np.allclose(lo, [-2.0, -2.0]) and np.allclose(hi, [2.0, 1.0])


def test_inactive_rows_leave_eq_20_unchanged_bit_for_bit():
    J, x, z0 = RNG.normal(size=(6, 10)), RNG.normal(size=6), RNG.normal(size=10)
    free = redundancy_resolution(J, W, 1e-4, x, z0)
    limited, which = joint_limited_resolution(J, W, 1e-4, x, z0, -np.full(4, 1e3), np.full(4, 1e3))
    assert np.array_equal(free, limited) and not which.any()


def test_active_rows_hold_exactly_and_the_task_moves_to_the_other_dofs():
    for _ in range(50):
        J, x, z0 = RNG.normal(size=(6, 10)), RNG.normal(size=6), np.zeros(10)
        free = redundancy_resolution(J, W, 0.0, x, z0)  # no damping: the task is met exactly
        hi = np.abs(free[6:]) * 0.5  # every arm rate of the free solution is out of its interval
        lo = -hi
        zr, which = joint_limited_resolution(J, W, 0.0, x, z0, lo, hi)
        assert which.all()
        assert np.all(zr[6:] >= lo - 1e-15) and np.all(zr[6:] <= hi + 1e-15)
        # the 6 vehicle DOFs still realise the 6-D task
        assert np.linalg.norm(J @ zr - x) < 1e-8 * max(1.0, np.linalg.norm(x))
