"""The kinematic force row under a time-varying f_d and an uncertain stiffness (derivation note D22).

Scalar error dynamics of the force coordinate as the real loop produces them: the filter picks e_dot*_f,
the wall answers e_f_dot = r e_dot*_f + (r - 1) f_d_dot with r = Phi'/Phi_hat' unknown in [r_lo, r_hi].
Explicit Euler at 1 kHz over 60 s, f_d = 1 + 0.3 sin(0.5 t) (f_d_dot up to 0.15 N/s), nominal law
e_dot_c = -gamma e_f pushed towards the upper bound by a constant offset (a nominal that wants to leave).
"""

import math

import numpy as np
import pytest

from uvms_cbf_control.errors import barriers
from uvms_cbf_control.kinematic_cbf import kinematic_filter

M_LO = np.array([0.7, 0.1, 0.1, 0.3, 0.2, 0.2])
M_HI = np.array([0.5, 0.1, 0.1, 0.3, 0.2, 0.2])
ALPHA = np.ones(6)


def _run(r_true, r_range, robust, T=60.0, dt=1e-3):
    e = np.zeros(6)
    e[0] = 0.45  # start close to the upper force bound (0.5)
    b_min = math.inf
    for k in range(int(T / dt)):
        t = k * dt
        f_d_dot = 0.3 * 0.5 * math.cos(0.5 * t)
        e_dot_c = -0.5 * e + np.array([0.5, 0, 0, 0, 0, 0])  # the nominal pushes e_f up
        if robust:
            e_star, _ = kinematic_filter(e, e_dot_c, M_LO, M_HI, ALPHA, f_d_dot, r_range)
        else:
            e_star, _ = kinematic_filter(e, e_dot_c, M_LO, M_HI, ALPHA)
        e = e.copy()
        e[0] += dt * (r_true * e_star[0] + (r_true - 1.0) * f_d_dot)
        b_min = min(b_min, float(barriers(e, M_LO, M_HI)[0]))
    return b_min


@pytest.mark.parametrize("r_true", [0.6, 1.41])
def test_robust_force_row_keeps_the_barrier_where_the_plain_row_fails(r_true):
    r_range = (0.6, 1.41)  # e.g. a wall between 0.36 and 2 x the assumed stiffness (quadratic law)
    plain = _run(r_true, r_range, robust=False)
    robust = _run(r_true, r_range, robust=True)
    assert plain < -1e-4, plain  # the constant-f_d row leaves the barrier (measured below -1e-4)
    assert robust >= -1e-6, robust  # the robust row keeps it (Euler discretisation: 1e-6 stated)


def test_robust_row_reduces_to_the_plain_row():
    rng = np.random.default_rng(3)
    for _ in range(200):
        e = rng.uniform(-0.3, 0.3, 6)
        e_dot_c = rng.normal(size=6)
        plain = kinematic_filter(e, e_dot_c, M_LO, M_HI, ALPHA)
        no_rate = kinematic_filter(e, e_dot_c, M_LO, M_HI, ALPHA, 0.0, (0.5, 2.0))
        unit_r = kinematic_filter(e, e_dot_c, M_LO, M_HI, ALPHA, rng.normal(), (1.0, 1.0))
        for other in (no_rate, unit_r):
            assert np.array_equal(plain[0], other[0]) and np.array_equal(plain[1], other[1])
