"""The default (robust) controller when its torque acts late, as in the free-running graph (derivation
note D32): the headless loop applies each command from its state's time + a delay (fixed, or jittered per
command) and reports what acts since when, as the simulator node does (uvms_msgs/AppliedCommand).

Measured with this loop on the paper scenario (10 s, `tools/with_env python` on run_headless with
actuation_delay_s / actuation_jitter_s): the robust rows without the delay compensation diverge at a fixed
10 ms (|xi| 4.1e3 within 5 s); with it every bound is kept up to a fixed 40 ms and with 10 + 0-20 ms of
jitter; beyond the design's max_delay (50 ms) the predictive damping fallback keeps every bound up to a
fixed 200 ms and with 30 + 0-60 ms of jitter, every such cycle DELAYED and uncertified."""

import numpy as np
import pytest

from uvms_cbf_control.status import ControlStatus, Uncertified
from uvms_headless.loop import run_headless
from uvms_headless.report import headless_report
from uvms_scenario.scenario import load_scenario

DURATION = 5.0


def run(delay, jitter=0.0, **overrides):
    sc = load_scenario("paper")
    if overrides:
        sc = sc.with_overrides(overrides)
    ts = run_headless(sc, duration=DURATION, actuation_delay_s=delay, actuation_jitter_s=jitter)
    _, _, rep = headless_report(ts, sc)
    return ts, rep


@pytest.mark.parametrize("delay,jitter", [(0.01, 0.02)])
def test_the_default_controller_keeps_every_bound_when_its_torque_acts_late_and_jittered(delay, jitter):
    ts, rep = run(delay, jitter)
    assert rep["bounds_kept"], rep["unsafe_reasons"]
    assert len(ts.t) == round(DURATION * 100)  # the plant stayed finite to the end
    status = np.array([int(s) for s in ts.status])
    # inside the design (lead <= 30 ms < 50 ms): DELAYED only before the first command's start is reported
    # (it starts at most delay + jitter after its state; until then no delay is measured: the damping)
    delayed_t = np.asarray(ts.t)[status == ControlStatus.DELAYED]
    assert len(delayed_t) >= 1 and np.all(delayed_t <= delay + jitter), delayed_t


def test_the_ablation_without_the_delay_compensation_diverges_at_ten_milliseconds():
    ts, rep = run(0.01, **{"dynamic.robust.delay_compensation": False})
    assert not rep["bounds_kept"]
    assert rep["max_xi"] is None or rep["max_xi"] > 10.0  # not a near miss: the loop runs away


def test_beyond_the_designed_delay_every_cycle_is_delayed_flagged_and_the_damping_keeps_the_bounds():
    ts, rep = run(0.06)  # > design.max_delay 0.05 s
    status = np.array([int(s) for s in ts.status])
    flags = np.asarray(ts.uncertified, dtype=np.int64)
    delayed = status == ControlStatus.DELAYED
    # from the first measured delay on (the first command acts 60 ms after its state), every cycle
    first = int(np.argmax(delayed))
    assert first <= 8 and delayed[first:].all()
    assert np.all(flags[delayed] & int(Uncertified.DELAY))
    assert rep["bounds_kept"], rep["unsafe_reasons"]
    # the verdict names it a timing failure, not a controller's
    assert rep["verdict"] == "TIMING FAILURE" and rep["delayed_cycles"] == int(delayed.sum())


def test_inside_the_designed_delay_the_default_controller_is_certified_and_beyond_its_margins_it_says_so():
    """5 ms + 0-5 ms of jitter (the free-running graph on a busy machine measures leads of 1-10 ms): the
    margins of D32 fit and the cycles are certified; at 10 ms + 0-20 ms they do not, and the controller
    says MARGIN instead of claiming a certificate (the check can fail), keeping the bounds."""
    ts, rep = run(0.005, 0.005)
    flags = np.asarray(ts.uncertified, dtype=np.int64)
    assert rep["bounds_kept"], rep["unsafe_reasons"]
    # after the start-up (before the first report the rows take the design's whole max_delay: MARGIN, and
    # the first measured periods' disturbance) only a command that started later than the delay bound its
    # cycle assumed is uncertified (DELAY, said one period late)
    after = flags[np.asarray(ts.t) >= 0.05]
    assert np.all(after & ~int(Uncertified.DELAY) == 0), sorted(set(after.tolist()))
    assert np.mean(after == 0) >= 0.99, np.mean(after == 0)
    ts, rep = run(0.01, 0.02)
    flags = np.asarray(ts.uncertified, dtype=np.int64)
    assert rep["bounds_kept"], rep["unsafe_reasons"]
    assert np.mean(flags & int(Uncertified.MARGIN) > 0) >= 0.9
