"""Whether the simulated plant is diverging, pure: a state no vehicle-manipulator reaches physically is
an integration running away (a controller whose commands no longer fit the plant's time scale, e.g. far
too late on a busy machine). The simulator stops the run there, with a clear line and a readable bag,
instead of integrating on to a non-finite state."""

from __future__ import annotations

import math
from typing import NamedTuple

# |zeta_i| beyond which the plant is diverging (m/s for the vehicle's linear rates, rad/s for its angular
# rates and the joints): ten times what a work-class UVMS reaches
VEHICLE_LINEAR_MAX = 5.0
VEHICLE_ANGULAR_MAX = 5.0
JOINT_RATE_MAX = 50.0
ZETA_NAMES = ("surge", "sway", "heave", "roll rate", "pitch rate", "yaw rate")


class Divergence(NamedTuple):
    dof: str  # the first DOF beyond its limit ('state' for a non-finite state)
    value: float
    limit: float

    def describe(self) -> str:
        if self.dof == "state":
            return "the plant state is not finite"
        return f"|{self.dof}| = {self.value:.3g} > {self.limit:g}: the plant is diverging"


def rate_limits(n_joints: int) -> tuple[float, ...]:
    return (VEHICLE_LINEAR_MAX,) * 3 + (VEHICLE_ANGULAR_MAX,) * 3 + (JOINT_RATE_MAX,) * n_joints


def divergence(q: list, zeta: list, limits: tuple[float, ...]) -> Divergence | None:
    """None while the state (q, zeta as lists of floats) is finite and inside the limits."""
    if not all(map(math.isfinite, q)) or not all(map(math.isfinite, zeta)):
        return Divergence("state", math.nan, math.nan)
    for i, (v, lim) in enumerate(zip(zeta, limits)):
        if abs(v) > lim:
            name = ZETA_NAMES[i] if i < len(ZETA_NAMES) else f"joint_{i - len(ZETA_NAMES) + 1} rate"
            return Divergence(name, abs(v), lim)
    return None
