"""Where a graph twin departs from its headless run (uvms_campaign.twins.tau_differences, departures), on
constructed tau series: the first sim time each |dtau| level is exceeded, periods the graph did not
record, a twin that never departs, and the slack of a cycle (its largest row's)."""

import math

import numpy as np

from uvms_campaign.twins import compare_tau, cycle_slack, departures, tau_differences

RATE = 100.0


def _series(n=500):
    t = np.arange(n) / RATE
    tau = np.outer(np.sin(t), np.ones(10))
    return t, tau


def test_a_difference_that_grows_is_found_at_each_level_where_it_first_exceeds_it():
    t, tau = _series()
    grow = 1e-14 * 10.0 ** (np.arange(len(t)) / 25.0)  # x10 per 0.25 s
    recorded = {k: tau[k] + np.r_[0.0, grow[k], np.zeros(8)] for k in range(len(t))}
    diff = tau_differences(recorded, t, tau, RATE)
    assert np.allclose(diff, grow, rtol=1e-6, atol=1e-16)
    got = dict(departures(t, diff, thresholds=(2e-12, 2e-6, 1e6)))
    # 1e-14 x 10^(k/25) > 2e-12 from k = 58 (k > 57.5), > 2e-6 from k = 208 (k > 207.5); never above 1e6
    assert got[2e-12] == t[58] and got[2e-6] == t[208] and got[1e6] is None


def test_periods_the_graph_did_not_record_are_not_compared():
    t, tau = _series(10)
    recorded = {k: tau[k] for k in range(10) if k != 3}
    recorded[7] = tau[7] + 2.0
    diff = tau_differences(recorded, t, tau, RATE)
    assert math.isnan(diff[3]) and diff[7] == 2.0 and np.nansum(diff) == 2.0
    assert compare_tau(recorded, t, tau, RATE) == (10, 9, 2.0)
    assert departures(t, diff, thresholds=(1.0,)) == [(1.0, float(t[7]))]


def test_an_equal_twin_never_departs():
    t, tau = _series(50)
    recorded = {k: tau[k].copy() for k in range(50)}
    diff = tau_differences(recorded, t, tau, RATE)
    assert np.all(diff == 0.0)
    assert all(first is None for _, first in departures(t, diff))
    assert compare_tau({}, t, tau, RATE) == (50, 0, None)


def test_the_slack_of_a_cycle_is_its_largest_row_slack_and_its_time_is_the_cycles():
    slack = np.array([[0.0, np.nan], [1e-12, 3.0], [np.nan, np.nan], [2.0, 0.5]])
    per_cycle = cycle_slack(slack)
    assert per_cycle.tolist() == [0.0, 3.0, 0.0, 2.0]
    t = np.arange(4) / RATE
    assert departures(t, per_cycle, thresholds=(1.0,)) == [(1.0, float(t[1]))]  # cycle 1, not entry 3


def test_a_non_finite_tau_is_a_disagreement_not_a_period_left_out():
    t, tau = _series(5)
    recorded = {k: tau[k].copy() for k in range(5)}
    recorded[2][4] = np.nan
    assert compare_tau(recorded, t, tau, RATE) == (5, 5, math.inf)
    tau = tau.copy()
    tau[3][0] = np.inf  # the headless side too
    assert tau_differences(recorded, t, tau, RATE).tolist() == [0.0, 0.0, math.inf, math.inf, 0.0]
