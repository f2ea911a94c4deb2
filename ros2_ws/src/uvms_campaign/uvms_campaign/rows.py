"""A campaign row: a run's status and its metric columns (what the store keeps for every run)."""

from __future__ import annotations

import enum

from uvms_scenario.task import ERROR_NAMES


class RunStatus(enum.Enum):
    OK = "ok"  # ran to the end (safe or not)
    REJECTED = "rejected"  # the scenario validator refused the sample (reason recorded)
    ERROR = "error"  # the run raised (reason: exception type and message)
    DIVERGED = "diverged"  # the plant state stopped being finite before the end


METRIC_COLUMNS = (
    "force_min_N",
    "force_max_N",
    "max_error_ratio",
    *(f"ratio_{n}" for n in ERROR_NAMES),
    "max_xi",
    "min_barrier",
    "slack_max",
    "slack_cycles",
    "qp_failures",
    "contact_lost",
    "k_outside_range",
    "safe",
    "violations",  # JSON list of the violated verdict conditions (uvms_analysis.verdict.Condition values)
    "unsafe_reasons",
    "sim_s",
)
