"""The deadline metrics of a recorded free-running run (uvms_analysis.metrics.deadlines, derivation note
D32) on constructed arrays: the measured actuation delays from the plant's reports, the commands that
never acted, the commands that started later than their cycle assumed, and whether the controller
flagged each of those (a late start nobody flagged is a defect of the certificate: the check must see it)."""

import numpy as np

from uvms_analysis.metrics import LATE_FLAG_CYCLES, deadlines
from uvms_analysis.run_arrays import (
    AppliedSamples,
    ContactSamples,
    ControllerSamples,
    RunArrays,
    TauSamples,
)
from uvms_cbf_control.status import ControlStatus, Uncertified

MS = 1_000_000
N = 40  # cycles, 10 ms apart


def arrays(start_ms, lead_hi_s, flags, status=None, never=()):
    """A run whose cycle k (stamp 10 k ms, state age 0) assumed lead_hi_s[k] and whose command started at
    10 k + start_ms[k] ms (never: cycles whose command never acted)."""
    stamps = np.arange(N, dtype=np.int64) * 10 * MS
    zeros = np.zeros(N)
    cs = ControllerSamples(
        stamp_ns=stamps,
        log_ns=None,
        e=np.zeros((N, 6)),
        e_lower=np.ones((N, 6)),
        e_upper=np.ones((N, 6)),
        b=np.ones((N, 6)),
        b_k=zeros + 1,
        b_d=zeros,
        b_v=zeros,
        xi=np.zeros((N, 10)),
        qp_ok=np.ones(N, bool),
        slack=np.zeros((N, 21)),
        degraded_mode=np.zeros(N, int),
        residual=zeros,
        solve_time=zeros,
        compute_time=None,
        e2e_latency=None,
        inputs_ok=np.ones(N, bool),
        uncertified=np.asarray(flags, dtype=np.int64),
        status=np.zeros(N, int) if status is None else np.asarray(status),
        state_age=zeros,
        lead_hi=np.asarray(lead_hi_s, float),
    )
    acted = [k for k in range(N) if k not in never]
    since = [int(stamps[k] + start_ms[k] * MS) for k in acted]
    applied = AppliedSamples(
        stamp_ns=np.array(since, dtype=np.int64),
        source=np.zeros(len(acted), int),
        command_ns=stamps[acted],
        since_ns=np.array(since, dtype=np.int64),
    )
    return RunArrays(
        contact=ContactSamples(stamp_ns=stamps, log_ns=None, f=zeros + 1, in_contact=np.ones(N, bool)),
        controller=cs,
        tau=TauSamples(stamp_ns=stamps, log_ns=None, source_ns=stamps, tau=np.zeros((N, 10))),
        wrench=None,
        kinematic=None,
        applied=applied,
    )


def test_delays_commands_that_never_acted_and_late_starts_are_counted_from_the_reports():
    start = np.full(N, 6.0)
    start[20] = 25.0  # cycle 20 assumed 10 ms and its command started 25 ms after its state
    flags = np.zeros(N, int)
    flags[23] = int(Uncertified.DELAY)  # the cycle that learnt it (its stamp 230 ms >= the start 225 ms)
    m = deadlines(arrays(start, np.full(N, 0.010), flags, never=(5, 6)))
    assert m["actuation_delay_ms_p50"] == 6.0 and m["actuation_delay_ms_max"] == 25.0
    assert m["commands_not_applied"] == 2
    assert m["late_applications"] == 1 and m["late_unflagged"] == 0
    assert m["delayed_cycles"] == 0 and m["delayed_fraction"] == 0.0


def test_the_check_sees_a_late_start_the_controller_did_not_flag():
    start = np.full(N, 6.0)
    start[20] = 25.0
    flags = np.zeros(N, int)
    flags[22 + LATE_FLAG_CYCLES + 1] = int(Uncertified.DELAY)  # too late to count as the flag of it
    m = deadlines(arrays(start, np.full(N, 0.010), flags))
    assert m["late_applications"] == 1 and m["late_unflagged"] == 1
    flags[:] = 0  # and with no flag at all
    assert deadlines(arrays(start, np.full(N, 0.010), flags))["late_unflagged"] == 1
    flags[20] = int(Uncertified.DELAY)  # nor by the late cycle's own flag (it said nothing of its start)
    assert deadlines(arrays(start, np.full(N, 0.010), flags))["late_unflagged"] == 1


def test_a_late_start_flagged_by_a_cycle_computed_after_it_counts_though_its_stamp_is_earlier():
    # a torque node that lags computes its tick 21 after the report of the start (at 225 ms) arrived
    start = np.full(N, 6.0)
    start[20] = 25.0
    flags = np.zeros(N, int)
    flags[21] = int(Uncertified.DELAY)
    m = deadlines(arrays(start, np.full(N, 0.010), flags))
    assert m["late_applications"] == 1 and m["late_unflagged"] == 0


def test_delayed_cycles_are_counted_and_claim_no_hold():
    start = np.full(N, 80.0)  # every command 80 ms late: beyond any assumed lead ...
    status = np.full(N, int(ControlStatus.DELAYED))  # ... but every cycle was the damping fallback
    m = deadlines(arrays(start, np.full(N, 0.010), np.full(N, int(Uncertified.DELAY)), status))
    assert m["delayed_cycles"] == N and m["delayed_fraction"] == 1.0 and m["late_applications"] == 0
