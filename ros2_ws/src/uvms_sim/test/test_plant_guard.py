"""The simulator's divergence guard (uvms_sim.plant_guard): a state beyond what a vehicle-manipulator
reaches, or a non-finite one, stops the run with a line naming the DOF; a physical state does not."""

import math

from uvms_sim.plant_guard import JOINT_RATE_MAX, VEHICLE_LINEAR_MAX, divergence, rate_limits

LIMITS = rate_limits(4)
Q = [0.0] * 11


def test_a_physical_state_is_not_diverging():
    assert divergence(Q, [1.0, -1.0, 0.5, 1.0, -1.0, 2.0, 10.0, -10.0, 20.0, -30.0], LIMITS) is None


def test_the_first_dof_beyond_its_limit_is_named():
    zeta = [0.0] * 10
    zeta[8] = -(JOINT_RATE_MAX + 1.0)
    d = divergence(Q, zeta, LIMITS)
    assert d.dof == "joint_3 rate" and d.value == JOINT_RATE_MAX + 1.0
    assert d.describe() == f"|joint_3 rate| = 51 > {JOINT_RATE_MAX:g}: the plant is diverging"
    zeta[1] = VEHICLE_LINEAR_MAX * 1.01
    assert divergence(Q, zeta, LIMITS).dof == "sway"


def test_a_non_finite_state_is_diverging():
    assert divergence(Q, [0.0] * 9 + [math.nan], LIMITS).describe() == "the plant state is not finite"
    assert divergence([math.inf] + Q[1:], [0.0] * 10, LIMITS).dof == "state"
