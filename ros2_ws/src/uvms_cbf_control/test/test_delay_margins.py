"""The free-running graph's margins (derivation note D32): the claim's multiple over the lead and the hold
is the mean over the interval (the velocity error is the disturbance error's integral), the inertia part
is capped by the design's acceleration bound, and that bound is checked on every measured period."""

import math

import numpy as np

from uvms_cbf_control.dynamic_cbf import mean_shift_periods, shift_periods
from uvms_cbf_control.period_disturbance import DisturbanceClaim, DisturbanceDesign, DisturbanceTracker

N = 10


def numerical_mean(n0, n1, k=200_001):
    n = np.linspace(n0, n1, k)
    f = np.maximum(n, np.sqrt(n))
    return float(np.sum((f[1:] + f[:-1]) * 0.5 * np.diff(n)) / (n1 - n0))


def test_the_mean_multiple_is_the_mean_of_shift_periods_over_the_interval():
    rng = np.random.default_rng(23)
    intervals = [(0.0, 1.0), (0.5, 1.5), (0.5, 0.9), (1.0, 2.5), (1.5, 4.0), (0.2, 1.0)]
    intervals += [tuple(sorted(rng.uniform(0.0, 6.0, 2))) for _ in range(20)]
    for n0, n1 in intervals:
        m = mean_shift_periods(n0, n1)
        assert math.isclose(m, numerical_mean(n0, n1), rel_tol=1e-6), (n0, n1)
        assert shift_periods(n0) - 1e-12 <= m <= shift_periods(n1) + 1e-12  # inside the end values
    assert mean_shift_periods(2.0, 2.0) == shift_periods(2.0)  # a point
    # a lead of one period: on average (2/3 + 5/8 - (2/3) 0.5^1.5) = 1.056 periods of change, not 1.5
    assert math.isclose(mean_shift_periods(0.5, 1.5), 31 / 24 - 0.5**1.5 * 2 / 3, rel_tol=1e-12)


def test_the_claim_over_a_shift_caps_the_inertia_part_at_the_designs_bound():
    step, cap = np.full(N, 2.0), np.full(N, 3.0)
    z = np.zeros(N)
    claim = DisturbanceClaim(z, np.zeros((1, N)), np.full(N, 0.1), z, 0.5, step, False, cap)
    for n in (0.3, 1.2, 1.5, 2.0, 4.0):
        c = claim.over(n)
        assert np.allclose(c.box, n * 0.1) and math.isclose(c.force_scale, n * 0.5)
        assert np.array_equal(c.inertia_step, np.minimum(n * step, cap))
    uncapped = DisturbanceClaim(z, np.zeros((1, N)), np.full(N, 0.1), z, 0.5, step, False)
    assert np.array_equal(uncapped.over(4.0).inertia_step, 4.0 * step)
    assert claim.over(1) is claim  # one period: the tracker's own claim


def test_the_tracker_checks_the_design_acceleration_bound_on_every_measured_period():
    a_max = np.full(N, 1.0)
    design = DisturbanceDesign(np.full(N, 0.1), np.zeros((1, N)), np.zeros(N), np.zeros(N), None, a_max)
    tracker = DisturbanceTracker(design)
    M, dt = np.eye(N), 0.01
    zeros = np.zeros(N)
    tracker.update(0.0, M, zeros, zeros, zeros, zeros, 0.0, 0.0)
    assert tracker.accel_within is None  # nothing measured yet
    zeta = np.full(N, 0.5 * dt)  # 0.5 per s^2 on every DOF: inside
    tracker.update(dt, M, zeta, zeros, zeros, zeros, 0.0, 0.0)
    assert tracker.accel_within is True
    zeta2 = zeta.copy()
    zeta2[7] += 1.5 * dt  # 1.5 on one DOF: outside
    tracker.update(2 * dt, M, zeta2, zeros, zeros, zeros, 0.0, 0.0)
    assert tracker.accel_within is False
    unchecked = DisturbanceTracker(DisturbanceDesign(np.full(N, 0.1), np.zeros((1, N)), zeros, zeros))
    unchecked.update(0.0, M, zeros, zeros, zeros, zeros, 0.0, 0.0)
    unchecked.update(dt, M, zeta2 * 100, zeros, zeros, zeros, 0.0, 0.0)
    assert unchecked.accel_within is None
