"""Hard joint limits as CBF rows on zeta_r (kinematic.joint_limit_cbf, derivation note D25).

The paper scenario with the null-space joint-limit gradient off (k_joint_limit = 0) and an upper limit on
joint 1 at 5 mrad, which the figure-8 reference pushes the joint past (to 14 mrad without the rows)."""

import numpy as np

from uvms_headless.loop import run_headless
from uvms_scenario.scenario import load_scenario

Q1_MAX = 0.005  # rad; joint 1 starts at 0
# The rows bound the joint RATE of zeta_r; the torque layer tracks zeta_r with a lag, so the joint itself
# may pass the limit by that lag: measured 1.8 mrad, allowed 2.5 mrad.
TRACKING_ALLOWANCE = 0.0025


def _q1_max(rows_on: bool) -> float:
    sc = load_scenario("paper").with_overrides(
        {
            "duration": 20.0,
            "kinematic.k_joint_limit": 0.0,
            "kinematic.joint_max": [Q1_MAX, 1.5, 1.5, 3.0708],
            "kinematic.joint_limit_cbf.enabled": rows_on,
        }
    )
    return float(np.max(run_headless(sc).q[:, 7]))


def test_joint_limit_rows_keep_a_pushed_joint_at_its_limit_and_without_them_it_leaves():
    with_rows, without = _q1_max(True), _q1_max(False)
    assert with_rows <= Q1_MAX + TRACKING_ALLOWANCE, with_rows
    assert without > Q1_MAX + 2 * TRACKING_ALLOWANCE, without  # measured 14.0 mrad: the check can fail
