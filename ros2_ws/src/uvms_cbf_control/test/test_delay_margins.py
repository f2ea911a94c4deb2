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


def test_a_state_newer_than_its_tick_gives_a_lead_from_zero_and_a_checked_command():
    """On a busy machine the torque tick can fire late, after a newer state arrived: the state's age is
    negative. The command still acts after the state (it is computed from it): the lead starts at 0, and
    the cycle computes a checked command (before: lead_lo < 0 made the mean multiple complex and the QP
    raise, QP_FAILED; found by tests/test_graph_cpu_hog.py)."""
    from uvms_cbf_control.core import ControllerCore
    from uvms_cbf_control.status import ControlStatus
    from uvms_cbf_control.switches import Switches
    from uvms_scenario.assembly import assemble
    from uvms_scenario.scenario import load_scenario

    asm = assemble(load_scenario("paper"))
    core = ControllerCore(asm, Switches.of(None), asynchronous=True)
    dyn, ms = core.dyn, 1_000_000
    for k in range(3):  # three commands acting 2, 12 and 7 ms after their stamps
        dyn.timeline.issue(10 * k * ms, np.zeros(N))
        dyn.timeline.report(10 * k * ms + 14 * ms, 10 * k * ms, 10 * k * ms + (2, 12, 7)[k] * ms)
    d = dyn.delay_cycle(0.03, -0.010, False)
    assert d.lead_lo == 0.0 and math.isclose(d.lead_hi, 0.002) and math.isclose(d.hold, 0.02)
    assert 0.0 < mean_shift_periods(0.5 + d.lead_lo / 0.01, 0.5 + (d.lead_lo + d.hold) / 0.01) < 3.0
    assert mean_shift_periods(-0.3, 1.5) == mean_shift_periods(0.0, 1.5)  # never outside its domain
    q0, zeta0 = np.asarray(asm.q0, float), np.zeros(N)
    res = None
    for k in range(4):  # the cycles at 30, 40, 50, 60 ms on states 10 ms newer than their ticks
        t = 0.03 + 0.01 * k
        dyn.timeline.report(int(t * 1e9) + 9 * ms, int((t - 0.01) * 1e9), int((t - 0.01) * 1e9) + 7 * ms)
        res = core.torque_step(t, q0, zeta0, np.zeros(6), np.zeros(N), np.zeros(N), state_age_s=-0.010)
        assert np.all(np.isfinite(res.tau))
        assert res.status is not ControlStatus.QP_FAILED, res.qp_status
