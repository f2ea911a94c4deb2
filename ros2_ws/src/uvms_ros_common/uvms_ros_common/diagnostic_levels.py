"""What a node's diagnosis is: a level (the diagnostic_msgs levels), a message and key values (pure).

Each node's level decision is a pure function in the node's own package
(uvms_cbf_control.controller_diagnostics, uvms_sim.simulator_diagnostics,
uvms_bringup.recorder_diagnostics) that returns a ``Diagnosis``, decided from enums and numbers, never
from text; uvms_ros_common.diagnostic_messages converts it to the ROS message.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass


class Level(enum.IntEnum):
    """diagnostic_msgs/DiagnosticStatus levels (same values)."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclass(frozen=True)
class Diagnosis:
    level: Level
    message: str
    values: tuple  # ((key, number or bool or str), ...)
    conditions: tuple = ()  # the node's condition enum members that decided the level, worst first


def decide(conditions, level_of, ok_message="ok"):
    """(level, message, conditions sorted worst first) of a set of condition enum members: the level is
    the worst of ``level_of[c]``; the message names the conditions (generated from the enum names)."""
    ordered = tuple(sorted(conditions, key=lambda c: (-int(level_of[c]), c.value)))
    if not ordered:
        return Level.OK, ok_message, ()
    level = Level(max(int(level_of[c]) for c in ordered))
    return level, ", ".join(c.name.lower() for c in ordered), ordered


def format_value(value) -> str:
    """A key value as text: booleans true/false, floats with 6 significant digits, nan/inf as such."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if not math.isfinite(value) else f"{value:.6g}"
    return str(value)
