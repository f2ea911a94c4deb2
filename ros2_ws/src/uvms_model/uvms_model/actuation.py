"""What the true plant's actuators deliver from a commanded generalized force (pure numpy): the vehicle
wrench through the true thrusters' allocation within their limits, the joint torques within the true arm's
effort limits. No controller, filtered or not, gets thrust that does not exist (derivation note D30).

A command the thrusters can give (the minimum-norm thrusts inside their limits) passes unchanged, bit for
bit; otherwise the nearest achievable wrench in the least-squares sense (ThrusterAllocation.allocate) acts.
"""

from __future__ import annotations

import numpy as np

from .thrusters import ThrusterAllocation

N_VEHICLE = 6


class Actuation:
    """__call__(tau) -> (tau_applied, saturated); the last command is cached (tau is held over the control
    period while the plant steps at its own rate)."""

    def __init__(self, params):
        self.allocation = ThrusterAllocation(params)
        self.effort = np.asarray(params.arm.effort_limit, float)
        self._last = (None, None, False)

    def __call__(self, tau):
        tau = np.asarray(tau, float)
        key = tau.tobytes()
        if key == self._last[0]:
            return self._last[1], self._last[2]
        out = tau.copy()
        _, wrench_B, thrust_saturated = self.allocation.allocate(tau[:N_VEHICLE])
        if thrust_saturated:
            out[:N_VEHICLE] = wrench_B
        arm = out[N_VEHICLE:]
        joint_saturated = bool(np.any(np.abs(arm) > self.effort))
        out[N_VEHICLE:] = np.clip(arm, -self.effort, self.effort)
        saturated = bool(thrust_saturated or joint_saturated)
        self._last = (key, out, saturated)
        return out, saturated
