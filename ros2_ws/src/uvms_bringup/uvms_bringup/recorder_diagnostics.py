"""The recorder's diagnosis (pure): what the last window (one wall second) says about the recording.

ERROR  messages received but not written to the bag
WARN   topics asked for that have no publisher yet (not recorded), or no message at all in the window
       (the graph is not publishing)
OK     otherwise
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from uvms_ros_common.diagnostic_levels import Diagnosis, Level, decide


class Condition(enum.Enum):
    NOT_WRITTEN = 1
    TOPICS_PENDING = 2
    NOTHING_RECEIVED = 3


LEVEL = {
    Condition.NOT_WRITTEN: Level.ERROR,
    Condition.TOPICS_PENDING: Level.WARN,
    Condition.NOTHING_RECEIVED: Level.WARN,
}


@dataclass(frozen=True)
class RecorderWindow:
    window_s: float
    received_in_window: int
    written_total: int
    not_written_total: int  # received - written, since start
    topics_recorded: int
    topics_pending: int


def diagnose_recorder(w: RecorderWindow) -> Diagnosis:
    conditions = set()
    if w.not_written_total > 0:
        conditions.add(Condition.NOT_WRITTEN)
    if w.topics_pending > 0:
        conditions.add(Condition.TOPICS_PENDING)
    if w.received_in_window == 0:
        conditions.add(Condition.NOTHING_RECEIVED)
    level, message, ordered = decide(conditions, LEVEL)
    values = (
        ("message_rate_hz", w.received_in_window / max(w.window_s, 1e-9)),
        ("received_in_window", w.received_in_window),
        ("written_total", w.written_total),
        ("not_written_total", w.not_written_total),
        ("topics_recorded", w.topics_recorded),
        ("topics_pending", w.topics_pending),
        ("window_s", w.window_s),
    )
    return Diagnosis(level, message, values, ordered)
