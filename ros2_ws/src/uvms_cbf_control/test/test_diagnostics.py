"""The controllers' diagnosis (uvms_cbf_control.controller_diagnostics): each condition of a window of cycles
gives its documented level, decided from the ControlStatus of the cycles and numbers."""

import math

import pytest

from uvms_cbf_control.controller_diagnostics import (
    Condition,
    CycleWindow,
    TickCounter,
    diagnose_controller,
    missed_ticks,
)
from uvms_cbf_control.status import ControlStatus, DegradedMode
from uvms_ros_common.diagnostic_levels import Level

STALE_TIMEOUT = 0.1


def window(
    statuses=(ControlStatus.OK,) * 100,
    ages=None,
    rejected_total=0,
    before=None,
    ticks_missed_total=0,
    **record,
):
    """A ControllerWindow of one second of cycles with the given statuses and state ages."""
    w = before or CycleWindow(STALE_TIMEOUT)
    for i, status in enumerate(statuses):
        age = 0.0 if ages is None else ages[i]
        w.record(0.01 * i, status, age, **record)
    return w, w.close(1.0, rejected_total, ticks_missed_total)


def test_fresh_ok_cycles_are_ok_with_their_counts_and_rate():
    _, w = window()
    d = diagnose_controller(w)
    values = dict(d.values)
    assert d.level is Level.OK and d.conditions == ()
    assert values["cycles_in_window"] == 100 and values["cycle_rate_hz"] == pytest.approx(100.0)
    assert values["status_ok"] == 100 and values["status_qp_failed"] == 0
    assert values["sim_span_s"] == pytest.approx(0.99) and values["max_state_age_s"] == 0.0


@pytest.mark.parametrize(
    "status, condition",
    [
        (ControlStatus.QP_FAILED, Condition.QP_FAILED),
        (ControlStatus.MODEL_ERROR, Condition.MODEL_ERROR),
        (ControlStatus.NONFINITE_INPUT, Condition.NONFINITE_INPUT),
        (ControlStatus.STALE_STATE, Condition.STALE_INPUTS),
        (ControlStatus.STALE_REFERENCE, Condition.STALE_INPUTS),
    ],
)
def test_one_fallback_cycle_in_the_window_is_an_error(status, condition):
    _, w = window((ControlStatus.OK,) * 99 + (status,))
    d = diagnose_controller(w)
    assert d.level is Level.ERROR and d.conditions == (condition,)
    assert dict(d.values)[f"status_{status.name.lower()}"] == 1


def test_slack_used_is_a_warning_with_the_largest_slack():
    _, w = window((ControlStatus.QP_RELAXED,), slack=[0.0, 0.25, math.nan])
    d = diagnose_controller(w)
    assert d.level is Level.WARN and d.conditions == (Condition.SLACK_USED,)
    assert dict(d.values)["max_slack"] == 0.25


def test_a_capped_robust_margin_warns_and_the_worst_degraded_mode_is_reported():
    _, w = window(degraded=int(DegradedMode.VELOCITY_MARGIN))
    d = diagnose_controller(w)
    assert d.level is Level.WARN and d.conditions == (Condition.ROBUST_MARGIN_CAPPED,)
    assert dict(d.values)["max_degraded_mode"] == "velocity_margin"
    _, w = window(degraded=int(DegradedMode.NONE))
    assert diagnose_controller(w).level is Level.OK


def test_rejected_inputs_in_the_window_warn_and_only_in_that_window():
    cycles, w = window(rejected_total=3)
    assert diagnose_controller(w).conditions == (Condition.INPUTS_REJECTED,)
    assert dict(diagnose_controller(w).values)["rejected_in_window"] == 3
    _, w2 = window(rejected_total=3, before=cycles)  # no new rejection in the next window
    assert diagnose_controller(w2).level is Level.OK


def test_late_inputs_warn_before_they_are_stale():
    ages = [0.0] * 99 + [0.6 * STALE_TIMEOUT]
    d = diagnose_controller(window(ages=ages)[1])
    assert d.level is Level.WARN and d.conditions == (Condition.INPUTS_LATE,)
    assert diagnose_controller(window(ages=[0.4 * STALE_TIMEOUT] * 100)[1]).level is Level.OK


def test_no_cycle_after_having_run_is_an_error_before_the_first_a_warning():
    fresh = CycleWindow(STALE_TIMEOUT)
    d = diagnose_controller(fresh.close(1.0, 0))
    assert d.level is Level.WARN and d.conditions == (Condition.WAITING_FOR_INPUTS,)
    ran, _ = window()
    d = diagnose_controller(ran.close(1.0, 0))  # the next window: no cycle at all
    assert d.level is Level.ERROR and d.conditions == (Condition.INPUTS_STOPPED,)
    assert dict(d.values)["cycles_in_window"] == 0 and dict(d.values)["cycles_total"] == 100


def test_the_worst_condition_decides_and_comes_first():
    statuses = (ControlStatus.QP_RELAXED, ControlStatus.QP_FAILED)
    d = diagnose_controller(window(statuses, rejected_total=1)[1])
    assert d.level is Level.ERROR
    assert d.conditions == (Condition.QP_FAILED, Condition.SLACK_USED, Condition.INPUTS_REJECTED)


def test_solve_times_are_reported():
    _, w = window((ControlStatus.OK,) * 3, solve_time_s=0.002)
    values = dict(diagnose_controller(w).values)
    assert values["last_solve_time_s"] == 0.002 and values["max_solve_time_s"] == 0.002


def test_missed_control_ticks_warn_in_their_window_and_are_counted():
    assert [missed_ticks(ms * 1_000_000, 10_000_000) for ms in (0, 10, 14, 16, 20, 50)] == [0, 0, 0, 1, 1, 4]
    cycles, w = window()
    w = cycles.close(1.0, 0, ticks_missed_total=3)  # the node missed 3 ticks since the last window
    d = diagnose_controller(w)
    assert d.conditions == (Condition.INPUTS_STOPPED, Condition.TICKS_MISSED)
    _, w = window(before=cycles, ticks_missed_total=3)
    assert diagnose_controller(w).level is Level.OK  # none in the next window
    cycles, _ = window()
    _, w = window(before=cycles, ticks_missed_total=2)
    d = diagnose_controller(w)
    assert d.level is Level.WARN and d.conditions == (Condition.TICKS_MISSED,)
    assert dict(d.values)["ticks_missed_in_window"] == 2 and dict(d.values)["ticks_missed_total"] == 2


def test_ticks_are_counted_between_cycles_and_the_first_cycle_reports_none():
    """The first gap of a run has no previous stamp: a tick that ran while the node waited for inputs is
    not a cycle, so the first cycle reports 0 missed ticks whatever came before it (the free-running graph
    under a CPU hog: cycle 0 at 30 ms said 1 missed tick, after a waiting tick at 10 ms)."""
    ms = 1_000_000
    ticks = TickCounter(10 * ms)
    assert ticks.before_cycle(30 * ms) == (0.0, 0)  # no previous cycle, whatever the waiting ticks were
    ticks.count_cycle(30 * ms, 0)
    period, missed = ticks.before_cycle(40 * ms)
    assert missed == 0 and abs(period - 0.010) < 1e-12
    ticks.count_cycle(40 * ms, missed)
    period, missed = ticks.before_cycle(70 * ms)  # ticks at 50 and 60 ms never ran
    assert missed == 2 and abs(period - 0.030) < 1e-12
    assert ticks.total == 0  # counted only once the cycle is computed
    ticks.count_cycle(70 * ms, missed)
    assert ticks.total == 2
    # a tick that did not become a cycle (before_cycle without count_cycle) leaves the count alone
    ticks.before_cycle(90 * ms)
    assert ticks.before_cycle(100 * ms)[1] == 2 and ticks.total == 2
