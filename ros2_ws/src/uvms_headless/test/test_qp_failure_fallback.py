"""The torque layer's fallback when no QP has a checked solution (derivation note D17): OSQP capped at one
iteration, so every cycle's QP fails, on the default controller and the paper scenario headless. The
fallback damps the velocity error toward the kinematic layer's zeta_r; the earlier zero-acceleration
fallback (tau = h + J^T lambda) lost contact within 4 s (force 41 N, |xi| 574), which is what this test
would see again if the damping were lost."""

import numpy as np

from uvms_cbf_control.status import ControlStatus
from uvms_headless.loop import run_headless
from uvms_headless.report import headless_report
from uvms_scenario.scenario import load_scenario

DURATION = 4.0


def test_every_qp_failed_the_fallback_keeps_every_bound():
    sc = load_scenario("paper").with_overrides({"dynamic.osqp.max_iter": 1})
    ts = run_headless(sc, duration=DURATION)
    _, _, rep = headless_report(ts, sc)
    status = np.array([int(s) for s in ts.status])
    assert np.all(status == ControlStatus.QP_FAILED)  # the premise: no cycle had a checked solution
    assert rep["bounds_kept"], rep["unsafe_reasons"]
    assert rep["max_xi"] < 0.5
    assert not rep["safe"]  # the controller's own guarantee is not claimed: every QP failed
