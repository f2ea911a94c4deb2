"""The actuation timeline and the state predictor of the free-running torque layer (derivation note D32):
what the plant's reports say acted over a period, the delay bounds they give, the commands still pending,
and the nominal prediction to a command's application."""

import numpy as np
import pytest

from uvms_cbf_control.actuation_delay import ActuationTimeline, predict_state
from uvms_scenario.assembly import assemble
from uvms_scenario.scenario import load_scenario

MS = 1_000_000  # ns
N = 10


def tau(v):
    return np.full(N, float(v))


def timeline(max_delay=0.05):
    return ActuationTimeline(N, max_delay)


def test_before_any_report_the_delay_is_the_designs_and_then_the_measured_minimum_and_largest():
    tl = timeline()
    assert tl.delay_bounds() == (0.0, 0.05) and not tl.measured
    tl.issue(0, tau(1))
    tl.issue(10 * MS, tau(2))
    tl.report(3 * MS, 0, 3 * MS)  # stamp 0 acts from 3 ms: 3 ms
    tl.report(20 * MS, 10 * MS, 17 * MS)  # stamp 10 ms from 17 ms: 7 ms
    lo, hi = tl.delay_bounds()
    assert tl.measured and lo == pytest.approx(0.003) and hi == pytest.approx(0.007)


def test_the_mean_input_is_exact_up_to_the_newest_report_and_spans_the_possible_commands_after_it():
    tl = timeline()
    tl.issue(0, tau(1))
    tl.issue(10 * MS, tau(3))
    tl.report(5 * MS, 0, 3 * MS)
    tl.report(20 * MS, 10 * MS, 14 * MS)
    mean, half = tl.mean_input(10 * MS, 20 * MS)  # tau 1 for 4 ms, tau 3 for 6 ms
    assert np.allclose(mean, 0.4 * 1 + 0.6 * 3, rtol=0, atol=1e-12) and not half.any()

    tl = timeline()
    tl.issue(0, tau(1))
    tl.issue(10 * MS, tau(3))
    tl.report(12 * MS, 0, 3 * MS)  # the newest report: tau 1 still acts at 12 ms
    mean, half = tl.mean_input(10 * MS, 20 * MS)
    # 2 ms known (tau 1), then 8 ms of tau 1 or tau 3 (the one issued at 10 ms may have started)
    assert np.allclose(mean, (2 * 1 + 8 * 2) / 10) and np.allclose(half, 8 * 1 / 10)
    assert np.all(mean - half <= 0.2 * 1 + 0.8 * 3) and np.all(mean + half >= 1)  # both extremes inside


def test_what_acted_is_unknown_before_the_first_report_while_held_and_for_a_foreign_stamp():
    tl = timeline()
    tl.issue(0, tau(1))
    assert tl.mean_input(0, 10 * MS) is None  # no report yet
    tl.report(10 * MS, None, 0, held=True)  # the plant holds its state: nothing to measure
    assert tl.mean_input(0, 10 * MS) is None
    tl.report(20 * MS, 999, 15 * MS)  # a command this controller never issued
    assert tl.mean_input(10 * MS, 20 * MS) is None
    assert not tl.measured  # neither gives a delay


def test_the_safe_command_is_known_to_be_zero():
    tl = timeline()
    tl.report(10 * MS, None, 0)  # SOURCE_SAFE
    mean, half = tl.mean_input(0, 10 * MS)
    assert not mean.any() and not half.any()


def test_the_schedule_is_the_reported_actings_then_the_pending_commands_at_their_stamp_plus_the_delay():
    tl = timeline()
    tl.issue(0, tau(1))
    tl.issue(10 * MS, tau(2))
    tl.issue(20 * MS, tau(3))
    tl.report(8 * MS, 0, 4 * MS)
    tl.report(20 * MS, 10 * MS, 16 * MS)  # stamp 20 ms not acting yet
    sched = tl.schedule(10 * MS, 0.006)
    assert [(s, float(t[0])) for s, t in sched] == [(10 * MS, 1.0), (16 * MS, 2.0), (26 * MS, 3.0)]
    # a pending command's start is never before the newest report
    assert tl.schedule(20 * MS, 0.0)[-1][0] == 20 * MS
    # held: the schedule says so (tau None), then the pending command
    tl = timeline()
    tl.issue(0, tau(1))
    tl.report(5 * MS, None, 0, held=True)
    assert [(s, t if t is None else float(t[0])) for s, t in tl.schedule(5 * MS, 0.01)] == [
        (5 * MS, None),
        (10 * MS, 1.0),
    ]


def test_a_command_that_starts_later_than_its_cycle_assumed_is_counted_once():
    tl = timeline()
    tl.issue(0, tau(1), assumed_delay=0.005)
    tl.issue(10 * MS, tau(2), assumed_delay=0.005)
    tl.report(10 * MS, 0, 4 * MS)  # 4 ms: in time
    assert tl.take_late() == 0
    tl.report(20 * MS, 10 * MS, 17 * MS)  # 7 ms > 5 ms assumed
    tl.report(21 * MS, 10 * MS, 17 * MS)  # the same acting again: not counted twice
    assert tl.take_late() == 1 and tl.take_late() == 0


@pytest.fixture(scope="module")
def model_and_state():
    asm = assemble(load_scenario("paper"))
    q0 = np.asarray(asm.q0, float)
    zeta0 = np.array([0.05, -0.02, 0.01, 0.0, 0.01, -0.02, 0.1, -0.1, 0.2, 0.3])
    m = asm.model_nominal
    terms = m.terms(q0, zeta0)
    hold = terms.c + terms.d + terms.g  # the torque that holds zeta (zero acceleration)
    return m, q0, zeta0, hold


def test_the_prediction_holds_the_state_for_no_horizon_or_a_held_plant(model_and_state):
    m, q0, zeta0, _ = model_and_state
    lam = np.zeros(6)
    q, z = predict_state(m, q0, zeta0, 0, 0.0, [(0, tau(0))], np.zeros(N), lam)
    assert np.array_equal(q, q0) and np.array_equal(z, zeta0)
    q, z = predict_state(m, q0, zeta0, 0, 0.02, [(0, None)], np.zeros(N), lam)
    assert np.array_equal(q, q0) and np.array_equal(z, zeta0)


def test_the_prediction_follows_the_commands_and_a_switch_splits_it_exactly(model_and_state):
    m, q0, zeta0, hold = model_and_state
    lam, delta = np.zeros(6), np.zeros(N)
    push = hold.copy()
    push[6:] += 1e-3  # a small joint torque on top of the holding one
    # under the holding torque zeta changes only through the configuration's change (small)
    _, z_hold = predict_state(m, q0, zeta0, 0, 0.01, [(0, hold)], delta, lam)
    _, z_push = predict_state(m, q0, zeta0, 0, 0.01, [(0, push)], delta, lam)
    assert np.abs(z_hold - zeta0).max() < 0.05 * np.abs(z_push - zeta0).max()
    # the pushed joints accelerate in the direction of the push (M^-1 of a positive torque on them)
    accel = np.linalg.solve(m.terms(q0, zeta0).M, push - hold)
    assert np.all(np.sign(z_push - z_hold)[6:] == np.sign(accel[6:]))
    # a switch at 5 ms = predicting 5 ms under the first, then 5 ms under the second
    q_a, z_a = predict_state(m, q0, zeta0, 0, 0.005, [(0, hold)], delta, lam)
    q_b, z_b = predict_state(m, q_a, z_a, 5 * MS, 0.005, [(5 * MS, push)], delta, lam)
    q_s, z_s = predict_state(m, q0, zeta0, 0, 0.01, [(0, hold), (5 * MS, push)], delta, lam)
    assert np.array_equal(q_s, q_b) and np.array_equal(z_s, z_b)
    # the disturbance enters as paper eq. (7)'s delta: tau - delta
    _, z_d = predict_state(m, q0, zeta0, 0, 0.01, [(0, push)], push - hold, lam)
    assert np.allclose(z_d, z_hold, atol=1e-12)
