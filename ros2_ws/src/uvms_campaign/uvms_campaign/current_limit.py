"""The physical limit of current rejection a campaign is read against (derivation note D23): computed with
uvms_scenario.physical_limit for the campaign's base scenario when the campaign starts, recorded in its
store and passed to its report (summary within_limit).

The limit of a diagonal current, per {I} axis: the smaller of the steady currents +(1, 1, 1) and
-(1, 1, 1). The paper's sinusoidal shape A sin(omega t) (1, 1, 1) has the same limit within 1e-4 m/s for
omega in [0.1, 0.6] rad/s (D23's table: the inertia of the current's acceleration adds next to nothing),
at about a hundred times the cost, so the steady diagonals stand for it.
"""

from __future__ import annotations

from uvms_scenario.assembly import assemble
from uvms_scenario.physical_limit import limit, problem_of
from uvms_scenario.scenario import Scenario

TABLE_TOL = 1e-4  # m/s (the library default TOL = 1e-3 would leave the 4th decimal to the bisection grid)
DIAGONALS = ((1.0, 1.0, 1.0), (-1.0, -1.0, -1.0))


def current_limit_mps(scenario: Scenario, tol: float = TABLE_TOL) -> float:
    """The largest amplitude per {I} axis of a diagonal current the scenario's true plant rejects while it
    holds station at its contact posture, pressing with f_d (m/s, bisected to tol)."""
    problem = problem_of(assemble(scenario))
    return min(limit(problem, direction, 0.0, tol=tol).amplitude for direction in DIAGONALS)
