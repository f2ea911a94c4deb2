"""How far the simulator advances sim time on one of its wall-clock ticks, pure: numbers in, numbers out
(the simulator node keeps the clock state and calls these; the tests call them on constructed timelines).

Free-running (real_time_factor r > 0): sim time follows the wall clock, t_target = (now - wall_start) r.
When the machine was busy and sim time lags t_target by more than MAX_LAG_S, it slips (wall_start moves
forward) instead of racing to catch up: a burst of sim time would make the controllers, whose timers run
on /clock, skip ticks, while a slower sim-time second is harmless to them. Within the lag, it catches up
at most MAX_CATCHUP x real time: faster bursts would bunch /clock messages (10 ms of sim time a few ms of
wall apart) and a controller busy for those few ms would see its rcl timer skip the tick it was late for.

Lockstep: a control period runs once its tau is in, paced by the same slip rule (never ahead of the wall
clock at r, never a burst), and after lockstep_timeout wall s without its tau, without it. A tick of the
simulator's own that came more than STALL_S after the previous one means the simulator itself did not
run (descheduled, SIGSTOP): that wall time is not the controllers' to answer in.
"""

from __future__ import annotations

from typing import NamedTuple

MAX_CATCHUP = 1.25  # sim time runs at most this many times the wall time while catching up
MAX_LAG_S = 0.02  # sim s that sim time may lag the wall clock before it slips
STALL_S = 0.5  # wall s between two of the simulator's own ticks beyond which it was stalled itself


class FreeRunPace(NamedTuple):
    n_steps: int  # physics steps to run on this tick (>= 0)
    wall_start: float  # wall s at which sim time 0 is now taken to have been (moved on a slip)
    slipped: bool  # sim time lagged by more than MAX_LAG_S and slipped on this tick


class LockstepPace(NamedTuple):
    ahead: bool  # sim time is ahead of the wall clock at the real-time factor: run nothing this tick
    wall_start: float
    slipped: bool


def free_run_pace(
    now: float, wall_start: float, sim_t: float, wall_dt: float, rtf: float, dt: float
) -> FreeRunPace:
    """Free-running at real-time factor rtf > 0: the physics steps (of dt sim s) of a tick at wall time
    now (s, monotonic), wall_dt wall s after the previous tick, with the plant at sim_t."""
    target_t = (now - wall_start) * rtf
    lag = target_t - sim_t
    slipped = lag > MAX_LAG_S
    if slipped:
        wall_start += (lag - MAX_LAG_S) / rtf
        target_t = (now - wall_start) * rtf
    allowed = int(MAX_CATCHUP * wall_dt * rtf / dt) + 1
    n_steps = min(int((target_t - sim_t) / dt), allowed)
    return FreeRunPace(max(0, n_steps), wall_start, slipped)


def lockstep_pace(now: float, wall_start: float, sim_t: float, rtf: float) -> LockstepPace:
    """Lockstep paced at rtf > 0 (or at 1 while running on without a tau): whether sim_t is ahead of the
    wall clock, and the slip when it lags by more than MAX_LAG_S."""
    target_t = (now - wall_start) * rtf
    if sim_t > target_t:
        return LockstepPace(True, wall_start, False)
    if target_t - sim_t > MAX_LAG_S:
        return LockstepPace(False, wall_start + (target_t - sim_t - MAX_LAG_S) / rtf, True)
    return LockstepPace(False, wall_start, False)


def stalled_s(wall_dt: float) -> float:
    """The wall s of a gap between two of the simulator's own ticks that it was stalled itself (0 for a
    gap up to STALL_S): added to the start of the controllers' lockstep wait."""
    return wall_dt if wall_dt > STALL_S else 0.0


def lockstep_timed_out(now: float, wait_since: float, timeout_s: float) -> bool:
    """The period's tau has been awaited for more than timeout_s wall s."""
    return now - wait_since > timeout_s
