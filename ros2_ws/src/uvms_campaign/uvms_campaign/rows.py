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
    # the controller's certificate (derivation note D28; uvms_analysis.metrics.certificate) and the verdict
    "bounds_kept",  # every task bound kept (Verdict.bounds_kept)
    "certified",  # every cycle certified by both layers (Verdict.certified; null: no certificate)
    "certified_fraction",  # certified cycles / cycles
    "cycles",  # torque cycles (the report's qp_solves)
    "uncertified_cycles",
    "uncertified_s_by_reason",  # JSON {flag name: sim seconds not certified for it}
    # the design envelope (derivation note D30; uvms_scenario.scenario.Scenario properties)
    "outside_design",  # current or stiffness outside the design
    "current_outside_design",  # the true current's peak beyond design.current_max on an axis
    # the current along the physical limit (law along_limit; null for other currents)
    "limit_mps",  # the physical limit along the run's own direction at its omega, m/s
    "limit_fraction",  # the current's peak / limit_mps
)
BOOL_COLUMNS = (
    "contact_lost",
    "k_outside_range",
    "safe",
    "bounds_kept",
    "certified",
    "outside_design",
    "current_outside_design",
)
