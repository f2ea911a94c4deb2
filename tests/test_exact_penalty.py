"""The torque QP's slack is used only when its CBF rows cannot all be met (issue: robust safety, item 3).

The exact-penalty argument (a linear slack weight larger than the rows' Lagrange multipliers keeps s = 0
whenever the rows are feasible) is checked on the real model, where the objective weights 1/M_ii reach
~1.6e4 on the wrist: every torque cycle of a 5 s run in a strong current is re-posed as an LP (the rows
with the thrust and joint-effort box, no slack) and its best margin computed; wherever that LP is feasible
with a margin, the controller's QP must have returned zero slack."""

import numpy as np
from scipy.optimize import linprog

import uvms_cbf_control.dynamic_cbf as dynamic_cbf
from uvms_cbf_control.paper_rows import ROW_NAMES
from uvms_cbf_control.status import ControlStatus
from uvms_headless.loop import run_headless
from uvms_scenario.scenario import load_scenario

# The paper scenario in campaign sample 0's current (rounded): 0.38 m/s sinusoid at 0.17 rad/s with a
# bias and gusts, delta_bar derived from the current with a 20 % model-error margin.
STRONG_CURRENT = {
    "duration": 5.0,
    "dynamic.delta_bar": None,
    "dynamic.disturbance.current_max": "auto",
    "dynamic.disturbance.model_error": 0.2,
    "design.allow_outside": True,  # the paper rows' study of D24: a current beyond paper.yaml's design
    "current.amplitude": [0.38, 0.38, 0.38],
    "current.omega": 0.17,
    "current.bias": [0.09, -0.04, -0.015],
    "current.gusts.std": [0.025, 0.025, 0.025],
    "current.gusts.seed": 1,
    # The claim concerns the torque QP. With the joint-limit rows (D25) on, this run diverges earlier under
    # the staged policy and OSQP then solves the diverged state's QPs (|tau_des| ~ 1e6) with slack although
    # an LP finds them feasible (7 cycles measured): a numerical limit, stated in D24.
    "kinematic.joint_limit_cbf.enabled": False,
}


def hard_margin(dyn, R) -> float:
    """max over tau in the actuator box of min_j (a_j tau - l_j) / |a_j| over the rows that are on (LP)."""
    G, C, z_lo, z_hi, _ = dyn.qp_args
    nz = G.shape[1]
    A_ub, b_ub = [], []
    for j in range(len(dyn.rows_on)):
        nr = float(np.linalg.norm(R.a[j]))
        if dyn.rows_on[j] and nr > 1e-9:
            A_ub.append(np.concatenate([-(R.a[j] @ G) / nr, [1.0]]))
            b_ub.append(-R.l[j] / nr)
    if C is not None:
        for i in range(C.shape[0]):
            A_ub += [np.concatenate([C[i], [0.0]]), np.concatenate([-C[i], [0.0]])]
            b_ub += [z_hi[i], -z_lo[i]]
    cost = np.zeros(nz + 1)
    cost[-1] = -1.0
    bounds = [(None, None)] * nz + [(None, 1.0)]
    r = linprog(cost, A_ub=np.array(A_ub), b_ub=np.array(b_ub), bounds=bounds, method="highs")
    return -float(r.fun) if r.status == 0 else -np.inf


def _cycles(monkeypatch, policy):
    """(LP margin without slack, TorqueResult) of every torque cycle of the strong-current run."""
    cycles = []
    original = dynamic_cbf.DynamicCBF.solve_rows

    def recording(self, R):
        res = original(self, R)
        cycles.append((hard_margin(self, R), res))
        return res

    monkeypatch.setattr(dynamic_cbf.DynamicCBF, "solve_rows", recording)
    run_headless(
        load_scenario("paper").with_overrides(
            {"controller": "paper", **STRONG_CURRENT, "dynamic.slack_policy": policy}
        )
    )
    assert len(cycles) == 500  # 5 s at 100 Hz
    return cycles


def _slack_where_feasible(cycles, margin=0.05):
    """Cycles whose rows an LP keeps with at least `margin` (normalised row units) but whose QP used slack.
    (A margin below ~0.05 is nearly infeasible: OSQP then reaches max_iter in the hard stages.)"""
    return [(m, float(np.max(r.slack))) for m, r in cycles if m > margin and np.max(r.slack) > 1e-7]


def test_the_penalty_policy_buys_slack_where_the_rows_could_hold(monkeypatch):
    """The measured flaw of the one-solve penalty (the default, dynamic.slack_policy = penalty): with the
    wrist's objective weight ~1.6e4 the linear weight 1e3 is below the rows' multipliers."""
    cycles = _cycles(monkeypatch, "penalty")
    feasible = [c for c in cycles if c[0] > 0.05]
    assert len(feasible) > 400  # the rows can hold in nearly every cycle of this run
    bought = _slack_where_feasible(cycles)
    assert len(bought) >= 3, bought  # measured: 3 cycles (slack 11.0, 0.34, 3.0 in row units)


def test_the_staged_policy_uses_slack_only_where_no_solution_keeps_the_rows(monkeypatch):
    cycles = _cycles(monkeypatch, "staged")
    assert not _slack_where_feasible(cycles)
    relaxed = [r for m, r in cycles if r.ok and np.max(r.slack) > 1e-7]
    assert relaxed, "the run never needed slack: the check above would be vacuous"
    for r in relaxed:  # declared: which rows, and the status
        assert r.relaxed_rows and all(r.slack[ROW_NAMES.index(n)] > 1e-7 for n in r.relaxed_rows)
        assert r.status is ControlStatus.QP_RELAXED
