"""The controller nodes' diagnosis (pure): what the cycles of the last window (one wall second) say
about a controller, from the ControlStatus of each cycle and numbers (ages, slack, solve times, counts).

  ERROR  a cycle with a safe fallback: QP_FAILED (documented fallback tau), MODEL_ERROR,
         NONFINITE_INPUT, STALE_STATE / STALE_REFERENCE (stale inputs: output held), or no cycle at all
         in the window after the node had computed (its inputs stopped)
  WARN   QP_RELAXED (slack used: a row's guarantee not kept), a robust velocity margin capped
         (DegradedMode.VELOCITY_MARGIN, derivation note D27), inputs rejected in the window (degraded),
         inputs late (older than half the stale timeout, not yet stale), control ticks missed (the timer
         ran late by more than a period: the node was descheduled or /clock came in a burst; the ticks
         in between never ran), a cycle that was not certified (UNCERTIFIED: one of the layer's stated
         conditions did not hold, uncertified_reasons names them; derivation note D28), or still waiting
         for the first complete set of inputs
  OK     otherwise

``CycleWindow`` accumulates the cycles (the node calls ``record`` per cycle); ``diagnose_controller`` is
the decision.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from uvms_ros_common.diagnostic_levels import Diagnosis, Level, decide

from .status import ControlStatus, DegradedMode, Uncertified, reasons_text

LATE_FRACTION = 0.5  # an input older than this fraction of stale_timeout is late (WARN)


class Condition(enum.Enum):
    QP_FAILED = 1
    MODEL_ERROR = 2
    NONFINITE_INPUT = 3
    STALE_INPUTS = 4
    INPUTS_STOPPED = 5
    SLACK_USED = 6
    INPUTS_REJECTED = 7
    INPUTS_LATE = 8
    WAITING_FOR_INPUTS = 9
    ROBUST_MARGIN_CAPPED = 10
    TICKS_MISSED = 11
    UNCERTIFIED = 12
    DELAYED = 13


LEVEL = {
    Condition.QP_FAILED: Level.ERROR,
    Condition.MODEL_ERROR: Level.ERROR,
    Condition.NONFINITE_INPUT: Level.ERROR,
    Condition.STALE_INPUTS: Level.ERROR,
    Condition.INPUTS_STOPPED: Level.ERROR,
    Condition.SLACK_USED: Level.WARN,
    Condition.INPUTS_REJECTED: Level.WARN,
    Condition.INPUTS_LATE: Level.WARN,
    Condition.WAITING_FOR_INPUTS: Level.WARN,
    Condition.ROBUST_MARGIN_CAPPED: Level.WARN,
    Condition.TICKS_MISSED: Level.WARN,
    Condition.UNCERTIFIED: Level.WARN,
    Condition.DELAYED: Level.WARN,
}

STATUS_CONDITION = {
    ControlStatus.QP_FAILED: Condition.QP_FAILED,
    ControlStatus.MODEL_ERROR: Condition.MODEL_ERROR,
    ControlStatus.NONFINITE_INPUT: Condition.NONFINITE_INPUT,
    ControlStatus.STALE_STATE: Condition.STALE_INPUTS,
    ControlStatus.STALE_REFERENCE: Condition.STALE_INPUTS,
    ControlStatus.QP_RELAXED: Condition.SLACK_USED,
    ControlStatus.DELAYED: Condition.DELAYED,
}


def missed_ticks(elapsed_ns, period_ns):
    """Ticks of a periodic timer that never ran between two that did, ``elapsed_ns`` apart: 0 up to 1.5
    periods, then round(elapsed / period) - 1."""
    return max(0, (int(elapsed_ns) + int(period_ns) // 2) // int(period_ns) - 1)


class TickCounter:
    """The control ticks missed between consecutive cycles (computed and published cycles; a tick that
    ran while the node still waited for its first complete set of inputs is not a cycle). The first cycle
    has no previous one and so reports 0 missed ticks and period 0: what came before it is the wait for
    inputs (Condition.WAITING_FOR_INPUTS), not a gap in the cycles' stamps."""

    def __init__(self, period_ns):
        self.period_ns = int(period_ns)
        self.last_cycle_ns = None
        self.total = 0  # ticks missed between cycles since start

    def before_cycle(self, now_ns):
        """(period_s since the previous cycle, ticks missed before a cycle at now_ns); 0, 0 for the first."""
        if self.last_cycle_ns is None:
            return 0.0, 0
        elapsed = int(now_ns) - self.last_cycle_ns
        return elapsed * 1e-9, missed_ticks(elapsed, self.period_ns)

    def count_cycle(self, now_ns, missed):
        """A cycle at now_ns was computed, ``missed`` ticks after the previous one (before_cycle's)."""
        self.last_cycle_ns = int(now_ns)
        self.total += int(missed)


@dataclass(frozen=True)
class ControllerWindow:
    """What one window of a controller's cycles amounts to (numbers only)."""

    window_s: float  # wall s the window lasted
    status_counts: tuple  # cycles per ControlStatus value (index = value)
    cycles_total: int  # cycles since start
    rejected_in_window: int  # input messages rejected in the window
    rejected_total: int
    max_state_age_s: float  # over the window's cycles (nan without a cycle)
    max_reference_age_s: float  # torque layer (nan for the kinematic layer or without a cycle)
    stale_timeout_s: float
    sim_span_s: float  # sim time between the window's first and last cycle
    last_solve_time_s: float = math.nan  # torque layer: QP + checks of the last cycle
    max_solve_time_s: float = math.nan
    max_slack: float = math.nan  # largest |slack| over the window's cycles (torque layer)
    max_degraded_mode: int = 0  # most severe DegradedMode value of the window's cycles (torque layer)
    ticks_missed_in_window: int = 0  # control ticks that never ran (missed_ticks) in the window
    ticks_missed_total: int = 0
    uncertified_in_window: int = 0  # cycles of the window that were not certified (derivation note D28)
    uncertified_flags: int = 0  # the union of their Uncertified flags


class CycleWindow:
    """Accumulates the cycles of one window; ``close`` returns the ControllerWindow and starts the next."""

    def __init__(self, stale_timeout_s):
        self.stale_timeout_s = float(stale_timeout_s)
        self.cycles_total = 0
        self._rejected_mark = 0
        self._missed_mark = 0
        self._reset()

    def _reset(self):
        self.counts = np.zeros(len(ControlStatus), dtype=int)
        self.max_state_age = math.nan
        self.max_reference_age = math.nan
        self.first_t = self.last_t = math.nan
        self.last_solve = self.max_solve = self.max_slack = math.nan
        self.max_degraded = 0
        self.uncertified = 0
        self.uncertified_flags = 0

    def record(
        self,
        t_s,
        status,
        state_age_s,
        reference_age_s=math.nan,
        solve_time_s=math.nan,
        slack=(),
        degraded=0,
        uncertified=0,
    ):
        self.counts[int(status)] += 1
        if uncertified:
            self.uncertified += 1
            self.uncertified_flags |= int(uncertified)
        self.cycles_total += 1
        self.max_state_age = float(np.fmax(self.max_state_age, state_age_s))
        self.max_reference_age = float(np.fmax(self.max_reference_age, reference_age_s))
        self.first_t = t_s if math.isnan(self.first_t) else self.first_t
        self.last_t = t_s
        self.last_solve = float(solve_time_s)
        self.max_solve = float(np.fmax(self.max_solve, solve_time_s))
        self.max_degraded = max(self.max_degraded, int(degraded))
        slack = np.abs(np.asarray(slack, dtype=float))
        if slack.size:
            self.max_slack = float(np.fmax(self.max_slack, np.fmax.reduce(slack)))  # NaN: row off

    def close(self, window_s, rejected_total, ticks_missed_total=0) -> ControllerWindow:
        out = ControllerWindow(
            window_s=float(window_s),
            status_counts=tuple(int(c) for c in self.counts),
            cycles_total=self.cycles_total,
            rejected_in_window=int(rejected_total) - self._rejected_mark,
            rejected_total=int(rejected_total),
            max_state_age_s=self.max_state_age,
            max_reference_age_s=self.max_reference_age,
            stale_timeout_s=self.stale_timeout_s,
            sim_span_s=0.0 if math.isnan(self.first_t) else float(self.last_t - self.first_t),
            last_solve_time_s=self.last_solve,
            max_solve_time_s=self.max_solve,
            max_slack=self.max_slack,
            max_degraded_mode=self.max_degraded,
            ticks_missed_in_window=int(ticks_missed_total) - self._missed_mark,
            ticks_missed_total=int(ticks_missed_total),
            uncertified_in_window=self.uncertified,
            uncertified_flags=self.uncertified_flags,
        )
        self._rejected_mark = int(rejected_total)
        self._missed_mark = int(ticks_missed_total)
        self._reset()
        return out


def diagnose_controller(w: ControllerWindow) -> Diagnosis:
    counts = np.asarray(w.status_counts, dtype=int)
    cycles = int(counts.sum())
    conditions = {STATUS_CONDITION[s] for s in ControlStatus if s in STATUS_CONDITION and counts[int(s)] > 0}
    if cycles == 0:
        conditions.add(Condition.WAITING_FOR_INPUTS if w.cycles_total == 0 else Condition.INPUTS_STOPPED)
    if w.rejected_in_window > 0:
        conditions.add(Condition.INPUTS_REJECTED)
    if w.ticks_missed_in_window > 0:
        conditions.add(Condition.TICKS_MISSED)
    if w.uncertified_in_window > 0:  # a stated condition of the layer did not hold (derivation note D28)
        conditions.add(Condition.UNCERTIFIED)
    if w.max_degraded_mode == DegradedMode.VELOCITY_MARGIN:  # higher modes used slack: SLACK_USED
        conditions.add(Condition.ROBUST_MARGIN_CAPPED)
    late = LATE_FRACTION * w.stale_timeout_s
    ages = [a for a in (w.max_state_age_s, w.max_reference_age_s) if not math.isnan(a)]
    if ages and max(ages) > late and Condition.STALE_INPUTS not in conditions:
        conditions.add(Condition.INPUTS_LATE)
    level, message, ordered = decide(conditions, LEVEL)
    window = max(w.window_s, 1e-9)
    values = (
        ("cycles_in_window", cycles),
        ("cycle_rate_hz", cycles / window),
        ("cycles_total", w.cycles_total),
        *((f"status_{s.name.lower()}", int(counts[int(s)])) for s in ControlStatus),
        ("max_state_age_s", w.max_state_age_s),
        ("max_reference_age_s", w.max_reference_age_s),
        ("stale_timeout_s", w.stale_timeout_s),
        ("sim_span_s", w.sim_span_s),
        ("rejected_in_window", w.rejected_in_window),
        ("rejected_total", w.rejected_total),
        ("ticks_missed_in_window", w.ticks_missed_in_window),
        ("ticks_missed_total", w.ticks_missed_total),
        ("uncertified_in_window", w.uncertified_in_window),
        ("uncertified_reasons", reasons_text(Uncertified(w.uncertified_flags))),
        ("last_solve_time_s", w.last_solve_time_s),
        ("max_solve_time_s", w.max_solve_time_s),
        ("max_slack", w.max_slack),
        ("max_degraded_mode", DegradedMode(w.max_degraded_mode).name.lower()),
        ("window_s", w.window_s),
    )
    return Diagnosis(level, message, values, ordered)
