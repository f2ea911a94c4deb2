"""The physical limit of current rejection a campaign is read against (derivation note D23): computed with
uvms_scenario.physical_limit for the campaign's base scenario when the campaign starts, recorded in its
store and passed to its report (summary within_limit).

The limit of a diagonal current, per {I} axis: the smaller of the steady currents +(1, 1, 1) and
-(1, 1, 1). The paper's sinusoidal shape A sin(omega t) (1, 1, 1) has the same limit within 1e-4 m/s for
omega in [0.1, 0.6] rad/s (D23's table: the inertia of the current's acceleration adds next to nothing),
at about a hundred times the cost, so the steady diagonals stand for it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from collections.abc import Mapping

import numpy as np

from uvms_scenario.assembly import assemble
from uvms_scenario.physical_limit import limit, limit_amplitude, problem_of
from uvms_scenario.scenario import Scenario, scenario_from_dict, thaw

TABLE_TOL = 1e-4  # m/s (the library default TOL = 1e-3 would leave the 4th decimal to the bisection grid)
DIAGONALS = ((1.0, 1.0, 1.0), (-1.0, -1.0, -1.0))


def current_limit_mps(scenario: Scenario, tol: float = TABLE_TOL) -> float:
    """The largest amplitude per {I} axis of a diagonal current the scenario's true plant rejects while it
    holds station at its contact posture, pressing with f_d (m/s, bisected to tol)."""
    problem = problem_of(assemble(scenario))
    return min(limit(problem, direction, 0.0, tol=tol).amplitude for direction in DIAGONALS)


# ---------------------------------------------------------------------------------- along each direction
# A current drawn along the limit (law along_limit, uvms_campaign.spec): its amplitude is a fraction of the
# limit along its own direction u at its own omega, uvms_scenario.physical_limit.limit_amplitude on the
# assembly of the base scenario with the spec's `set` applied (the library's bisection tolerance, 1e-3 m/s:
# the recorded fraction is then exact for the limit recorded with it, which is within 1e-3 m/s below the
# true one). About 5 s each: the runner computes them in its pool, once per (u, omega), and keeps them in
# the store (table limits).


def limit_scenario_source(base_source: Mapping, set_overrides: Mapping) -> dict:
    """The scenario source the limits are computed on: the base with the spec's `set` applied."""
    from .sampler import apply_overrides  # noqa: PLC0415 - the sampler imports nothing of the models

    return apply_overrides(base_source, {k: thaw(v) for k, v in set_overrides.items()})


def source_digest(source: Mapping) -> str:
    """A short digest of the scenario source the limits are computed on (part of every limit's key, so
    a store's limits are never read for another base or `set`)."""
    text = json.dumps(source, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def limit_key_text(digest: str, direction, omega: float) -> str:
    """The store key of one limit: the source digest and the exact floats of (u, omega), as JSON."""
    return json.dumps([digest, [float(c) for c in direction], float(omega)])


@dataclasses.dataclass(frozen=True)
class LimitJob:
    """One limit to compute (picklable: the pool's workers assemble the scenario themselves)."""

    key: str  # limit_key_text(direction, omega)
    source: Mapping  # limit_scenario_source(...)
    path: str  # the base scenario's path (relative files of the scenario)
    direction: tuple[float, float, float]
    omega: float


_ASSEMBLIES: dict = {}  # per worker process: the assembly of a source (one campaign: one entry)


def _assembly_of(source: Mapping, path: str):
    text = json.dumps(source, sort_keys=True, default=str)
    if text not in _ASSEMBLIES:
        _ASSEMBLIES.clear()
        _ASSEMBLIES[text] = assemble(scenario_from_dict(thaw(source), path))
    return _ASSEMBLIES[text]


def compute_limit(job: LimitJob) -> dict:
    """{key, direction, omega, limit_mps, wall_s} of one job (the pool's function for limits)."""
    t0 = time.perf_counter()
    a = limit_amplitude(_assembly_of(job.source, job.path), np.asarray(job.direction, dtype=float), job.omega)
    return {
        "key": job.key,
        "direction": list(job.direction),
        "omega": job.omega,
        "limit_mps": float(a),
        "wall_s": time.perf_counter() - t0,
    }
