"""The simulator's pacing (uvms_sim.pacing) on constructed wall-clock timelines: free-running sim time is
never ahead of the wall clock, never lags it by more than MAX_LAG_S after a tick (it slips instead), and
never advances faster than MAX_CATCHUP x the wall time between ticks (plus one step); lockstep waits when
ahead and slips when behind; a stall of the simulator's own is credited to the controllers' wait."""

from hypothesis import given, settings
from hypothesis import strategies as st

from uvms_sim.pacing import (
    MAX_CATCHUP,
    MAX_LAG_S,
    STALL_S,
    free_run_pace,
    lockstep_pace,
    lockstep_timed_out,
    stalled_s,
)

DT = 1.0 / 1024  # a physics step (s) that is exact in binary, so the step counts below are exact


def test_on_time_nothing_runs_and_behind_within_the_lag_it_catches_up_at_most_max_catchup():
    on_time = free_run_pace(now=10.0, wall_start=0.0, sim_t=10.0, wall_dt=0.01, rtf=1.0, dt=DT)
    assert on_time == (0, 0.0, False)
    # 15 ms behind (15 steps) after a gap of 4 steps: 1.25 x 4 + 1 = 6 steps allowed
    behind = free_run_pace(now=10.0, wall_start=0.0, sim_t=9.985, wall_dt=4 * DT, rtf=1.0, dt=DT)
    assert behind == (int(MAX_CATCHUP * 4) + 1, 0.0, False)
    # the same lag after a long gap: the 15 steps it is behind, no more
    assert free_run_pace(now=10.0, wall_start=0.0, sim_t=9.985, wall_dt=0.1, rtf=1.0, dt=DT).n_steps == 15


def test_behind_by_more_than_the_lag_it_slips_to_the_lag():
    p = free_run_pace(now=10.0, wall_start=0.0, sim_t=9.0, wall_dt=1.0, rtf=2.0, dt=DT)
    assert p.slipped
    assert abs((10.0 - p.wall_start) * 2.0 - 9.0 - MAX_LAG_S) < 1e-12  # the lag left is MAX_LAG_S
    assert p.n_steps == 20  # the 20.48 steps of the lag left, floored


def test_ahead_of_the_wall_clock_it_runs_nothing():
    assert free_run_pace(now=1.0, wall_start=0.0, sim_t=1.5, wall_dt=0.01, rtf=1.0, dt=DT).n_steps == 0


@settings(max_examples=300, deadline=None)
@given(
    gaps=st.lists(st.floats(0.0005, 0.3), min_size=1, max_size=200),
    step_cost=st.floats(0.0, 0.002),
    rtf=st.sampled_from([0.5, 1.0, 2.0]),
)
def test_on_any_timeline_sim_time_follows_the_wall_clock_within_the_lag_and_the_catch_up_rate(
    gaps, step_cost, rtf
):
    """gaps: wall s the simulator waits between ticks (a busy machine: up to 0.3 s); step_cost: wall s a
    physics step takes (up to twice a step of sim time: a machine too slow to keep up)."""
    now, wall_start, sim_t, last_tick = 100.0, 100.0, 0.0, 100.0
    for gap in gaps:
        now += gap
        wall_dt, last_tick = now - last_tick, now
        p = free_run_pace(now, wall_start, sim_t, wall_dt, rtf, DT)
        wall_start = p.wall_start
        advance = p.n_steps * DT
        assert p.n_steps >= 0
        assert advance <= MAX_LAG_S + 1e-9  # a tick never runs more than the lag: beyond it, it slipped
        assert advance <= MAX_CATCHUP * wall_dt * rtf + DT + 1e-12  # nor faster than the catch-up rate
        sim_t += advance
        target_t = (now - wall_start) * rtf
        assert sim_t <= target_t + 1e-9  # never ahead of the wall clock
        assert target_t - sim_t <= MAX_LAG_S + 1e-9  # never further behind than the lag
        now += p.n_steps * step_cost  # running the steps takes wall time


def test_lockstep_waits_when_ahead_and_slips_when_behind():
    assert lockstep_pace(now=1.0, wall_start=0.0, sim_t=1.01, rtf=1.0) == (True, 0.0, False)
    assert lockstep_pace(now=1.0, wall_start=0.0, sim_t=0.99, rtf=1.0) == (False, 0.0, False)
    late = lockstep_pace(now=1.0, wall_start=0.0, sim_t=0.5, rtf=1.0)
    assert late.slipped and not late.ahead
    assert abs((1.0 - late.wall_start) - 0.5 - MAX_LAG_S) < 1e-12


def test_a_stall_of_the_simulator_is_credited_and_the_lockstep_timeout_is_strict():
    assert stalled_s(STALL_S) == 0.0 and stalled_s(0.01) == 0.0
    assert stalled_s(2.0) == 2.0
    assert not lockstep_timed_out(now=5.0, wait_since=4.0, timeout_s=1.0)
    assert lockstep_timed_out(now=5.0, wait_since=3.9, timeout_s=1.0)
