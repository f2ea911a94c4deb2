"""RunParams: what the analysis takes from a run's scenario, read from the typed Scenario only.

A run without a valid scenario (a bag whose scenario.yaml is missing or does not validate) has none of
them: RunParams.of(None), every value None, f_d(t) unknown. Then the e_f ratio and barrier come from the
statuses' (measured) e_f, the error bounds from the status messages alone, and the verdict is UNSAFE
(unknown force limits).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_scenario import reference as scenario_reference
from uvms_scenario.scenario import Scenario


@dataclass(frozen=True)
class RunParams:
    scenario: Scenario | None  # None: no valid scenario
    name: str | None
    f_min: float | None  # force limits, N
    f_max: float | None
    M_lo: np.ndarray | None  # (6,) error bounds: -M_lo < e < M_hi
    M_hi: np.ndarray | None
    rho: np.ndarray | None  # (10,) velocity-error bounds
    k_outside_range: bool | None  # the true stiffness lies outside contact.k_range

    @classmethod
    def of(cls, scenario: Scenario | None) -> RunParams:
        if scenario is None:
            return cls(None, None, None, None, None, None, None, None)
        return cls(
            scenario=scenario,
            name=scenario.name,
            f_min=float(scenario.force.f_min),
            f_max=float(scenario.force.f_max),
            M_lo=np.asarray(scenario.M_lo, dtype=float),
            M_hi=np.asarray(scenario.M_hi, dtype=float),
            rho=np.asarray(scenario.dynamic.rho, dtype=float),
            k_outside_range=bool(scenario.k_outside_range),
        )

    def desired_force_at(self, stamp_ns) -> np.ndarray | None:
        """f_d (N) at sample stamps (int ns of sim time), None when f_d(t) is unknown. A stamp of s ns is the
        scenario's time t = s / 1e9 (the same origin, uvms_analysis.metrics)."""
        if self.scenario is None:
            return None
        t = np.asarray(stamp_ns, dtype=np.int64) / 1e9
        f_d = scenario_reference.desired_force(self.scenario, t)
        return np.asarray(f_d, dtype=float).reshape(np.shape(stamp_ns))
