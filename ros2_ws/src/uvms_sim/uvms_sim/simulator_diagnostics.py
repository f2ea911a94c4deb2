"""The simulator's diagnosis (pure): what the last window (one wall second) says about the plant side.

ERROR  the safe command (tau = 0) is applied after the controller had been commanding (no valid tau
       for tau_timeout: the thruster watchdog fired)
WARN   tau rejected in the window (malformed commands), lockstep periods run without their tau,
       sim time slipped (the machine could not keep the real-time factor), tau late (older than half
       of tau_timeout), or still waiting: for the awaited nodes (sim time not started) or for the
       first tau (plant held at q0)
OK     otherwise, and once the run is finished
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from uvms_ros_common.diagnostic_levels import Diagnosis, Level, decide

LATE_FRACTION = 0.5  # a tau older than this fraction of tau_timeout is late (WARN)


class Condition(enum.Enum):
    SAFE_COMMAND = 1
    TAU_REJECTED = 2
    LOCKSTEP_TIMEOUT = 3
    SIM_TIME_SLIPPED = 4
    TAU_LATE = 5
    WAITING_FOR_NODES = 6
    WAITING_FOR_FIRST_TAU = 7


LEVEL = {
    Condition.SAFE_COMMAND: Level.ERROR,
    Condition.TAU_REJECTED: Level.WARN,
    Condition.LOCKSTEP_TIMEOUT: Level.WARN,
    Condition.SIM_TIME_SLIPPED: Level.WARN,
    Condition.TAU_LATE: Level.WARN,
    Condition.WAITING_FOR_NODES: Level.WARN,
    Condition.WAITING_FOR_FIRST_TAU: Level.WARN,
}


@dataclass(frozen=True)
class SimulatorWindow:
    window_s: float  # wall s the window lasted
    started: bool  # sim time runs
    finished: bool
    tau_received: bool  # a valid tau arrived since start
    safe_command_active: bool
    tau_age_s: float  # sim s since the last valid tau (inf before the first)
    tau_timeout_s: float
    taus_in_window: int  # valid tau accepted in the window
    rejected_in_window: int
    rejected_total: int
    lockstep: bool
    lockstep_timeouts_in_window: int
    lockstep_timeouts_total: int
    slips_in_window: int
    sim_time_s: float
    sim_advance_s: float  # sim time advanced in the window
    real_time_factor_target: float


def diagnose_simulator(w: SimulatorWindow) -> Diagnosis:
    conditions = set()
    if not w.finished:
        if not w.started:
            conditions.add(Condition.WAITING_FOR_NODES)
        elif not w.tau_received:
            conditions.add(Condition.WAITING_FOR_FIRST_TAU)
        elif w.safe_command_active:
            conditions.add(Condition.SAFE_COMMAND)
        elif w.tau_age_s > LATE_FRACTION * w.tau_timeout_s:
            conditions.add(Condition.TAU_LATE)
        if w.rejected_in_window > 0:
            conditions.add(Condition.TAU_REJECTED)
        if w.lockstep_timeouts_in_window > 0:
            conditions.add(Condition.LOCKSTEP_TIMEOUT)
        if w.slips_in_window > 0:
            conditions.add(Condition.SIM_TIME_SLIPPED)
    level, message, ordered = decide(conditions, LEVEL, ok_message="finished" if w.finished else "ok")
    window = max(w.window_s, 1e-9)
    values = (
        ("sim_time_s", w.sim_time_s),
        ("real_time_factor", w.sim_advance_s / window),
        ("real_time_factor_target", w.real_time_factor_target),
        ("tau_rate_hz", w.taus_in_window / window),
        ("tau_age_s", w.tau_age_s if math.isfinite(w.tau_age_s) else math.inf),
        ("tau_timeout_s", w.tau_timeout_s),
        ("safe_command_active", bool(w.safe_command_active)),
        ("rejected_in_window", w.rejected_in_window),
        ("rejected_total", w.rejected_total),
        ("lockstep", bool(w.lockstep)),
        ("lockstep_timeouts_in_window", w.lockstep_timeouts_in_window),
        ("lockstep_timeouts_total", w.lockstep_timeouts_total),
        ("slips_in_window", w.slips_in_window),
        ("started", bool(w.started)),
        ("finished", bool(w.finished)),
        ("window_s", w.window_s),
    )
    return Diagnosis(level, message, values, ordered)
