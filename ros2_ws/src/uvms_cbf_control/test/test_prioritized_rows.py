"""The prioritized row set of the torque QP (dynamic.row_set: prioritized, derivation note D27).

* the sampled-data velocity rows keep the worst-case next-sample xi inside its interval, and flag a DOF
  whose robust margin had to be capped;
* on constructed infeasible QPs the rows are relaxed in the stated order (orientation, then position,
  then force, then velocity) and each level is reported as the cycle's DegradedMode;
* the exact-penalty property holds in the inertia metric on the real mass matrix, where the unit-tau-norm
  rows of the paper's set buy slack for a feasible wrist row.
(The closed-loop check is tests/test_prioritized_closed_loop.py.)
"""

import numpy as np
import pytest

from uvms_cbf_control import prioritized_rows as prio
from uvms_cbf_control.core import ControllerCore, Switches
from uvms_cbf_control.status import ControlStatus, DegradedMode
from uvms_cbf_control.torque_qp import TorqueQP
from uvms_model.sensor import true_wrench_in_sensor
from uvms_scenario.assembly import assemble, build_plant
from uvms_scenario.scenario import load_scenario

N = 10


def _scenario(**overrides):
    """The paper scenario with dotted-key overrides, validated."""
    return load_scenario("paper").with_overrides({"controller": "paper", **overrides})


def _worst_next_xi(rows, M_inv, hJd, xi, zr_dot, rho, dt, delta_bar, tau):
    """max and min over the disturbance box of the predicted xi(k+1) (the rows' own model)."""
    acc = M_inv @ (tau - hJd)
    nominal = xi + dt / rho * (acc - zr_dot)
    spread = dt / rho * (np.abs(M_inv) @ delta_bar)
    return nominal + spread, nominal - spread


def test_sampled_velocity_rows_keep_the_worst_case_next_xi_in_the_interval():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(N, N))
    M = A @ A.T + N * np.eye(N)  # a well-conditioned SPD "mass matrix"
    M_inv = np.linalg.inv(M)
    rho, dt = np.full(N, 0.5), 0.01
    delta_bar = np.full(N, 0.05)
    for _ in range(20):
        zeta, zeta_r, zr_dot, hJd = (rng.normal(scale=s, size=N) for s in (0.2, 0.2, 0.5, 1.0))
        rows = prio.sampled_velocity_rows(M_inv, hJd, zeta, zeta_r, zr_dot, rho, dt, delta_bar, 0.05, 0.5)
        assert not rows.margin_capped.any()  # small delta_bar: the full margin fits
        # a tau on the rows' boundary and one inside: both keep |xi(k+1)| <= r under the worst disturbance
        xi = (zeta - zeta_r) / rho
        target = np.clip(xi, -0.5 * rows.r, 0.5 * rows.r)  # predicted xi(k+1) inside the tightened interval
        tau = M @ (rho / dt * (target - xi) + zr_dot) + hJd
        assert np.all(rows.a @ tau >= rows.l - 1e-9)
        hi, lo = _worst_next_xi(rows, M_inv, hJd, xi, zr_dot, rho, dt, delta_bar, tau)
        assert np.all(hi <= rows.r + 1e-9) and np.all(lo >= -rows.r - 1e-9)
        # and a tau that leaves the interval violates a row
        bad = M @ (rho / dt * (rows.r + 0.1 - xi) + zr_dot) + hJd
        assert np.any(rows.a @ bad < rows.l)


def test_a_margin_larger_than_the_interval_is_capped_and_flagged():
    M_inv = np.diag([1.0] * 9 + [1.0e4])  # a very light last DOF (wrist-like)
    z = np.zeros(N)
    rows = prio.sampled_velocity_rows(M_inv, z, z, z, z, np.full(N, 0.5), 0.01, np.full(N, 0.01), 0.05, 0.5)
    assert rows.margin_capped.tolist() == [False] * 9 + [True]
    assert rows.mu_used[-1] == pytest.approx(0.5 * rows.r[-1])
    assert rows.mu_required[-1] == pytest.approx(0.01 / 0.5 * 1e4 * 0.01)


@pytest.fixture(scope="module")
def prioritized_dyn():
    """A prioritized DynamicCBF after one real cycle (its QP and metric are set up) and that cycle's rows."""
    asm = assemble(_scenario(**{"dynamic.row_set": "prioritized"}))
    core = ControllerCore(asm, Switches.of(None))
    plant = build_plant(asm)
    w = true_wrench_in_sensor(asm.model_true, asm.contact, plant.q, plant.lambda_I)
    kin = core.kinematic_step(0.0, plant.q, plant.zeta, w)
    res = core.torque_step(0.0, plant.q, plant.zeta, w, kin.zeta_r, kin.zeta_r_dot)
    assert res.ok
    dyn = core.dyn
    terms = dyn.terms(0.0, plant.q, plant.zeta)
    R = dyn.rows(0.0, plant.zeta, core.lambda_I_used(plant.q, w), kin.zeta_r, kin.zeta_r_dot, terms)
    return dyn, R


def _conflict(dyn, R, high, low, gap=10.0):
    """R with every row off except `high` (a = +e_0) and `low` (a = -e_0) asking for surge force
    tau_0 >= tau_des_0 + gap/2 and tau_0 <= tau_des_0 - gap/2: they cannot both hold."""
    a = np.zeros((prio.N_ROWS, N))
    l = np.full(prio.N_ROWS, -1e12)
    t0 = float(R.tau_des[0])
    a[high, 0], l[high] = 1.0, t0 + gap / 2
    a[low, 0], l[low] = -1.0, -t0 + gap / 2
    return R._replace(a=a, l=l)


ORIENT, POS, FORCE = (prio.ROW_NAMES.index(f"energy_cbf.{g}") for g in ("orientation", "position", "force"))
VEL_U = prio.ROW_NAMES.index("velocity_cbf.u.upper")


@pytest.mark.parametrize(
    "high, low, mode",
    [
        (POS, ORIENT, DegradedMode.ORIENTATION),
        (FORCE, POS, DegradedMode.POSITION),
        (VEL_U, FORCE, DegradedMode.FORCE),
    ],
    ids=["position-over-orientation", "force-over-position", "velocity-over-force"],
)
def test_conflicting_rows_relax_the_lower_priority_one(prioritized_dyn, high, low, mode):
    dyn, R = prioritized_dyn
    res = dyn.solve_rows(_conflict(dyn, R, high, low))
    assert res.ok and res.status is ControlStatus.QP_RELAXED
    assert res.relaxed_rows == (prio.ROW_NAMES[low],)
    assert res.slack[high] < 1e-9 and res.slack[low] == pytest.approx(10.0, rel=1e-3)
    assert res.tau[0] >= R.tau_des[0] + 5.0 - 1e-6  # the higher-priority row holds exactly
    assert res.degraded is mode


def test_a_velocity_row_beyond_the_actuator_box_is_relaxed_last_and_reported(prioritized_dyn):
    dyn, R = prioritized_dyn
    a = np.zeros((prio.N_ROWS, N))
    l = np.full(prio.N_ROWS, -1e12)
    a[VEL_U, 0], l[VEL_U] = 1.0, 1.0e4  # 10 kN of surge force: beyond the thrusters
    a[FORCE, 0], l[FORCE] = 1.0, 0.0
    res = dyn.solve_rows(R._replace(a=a, l=l))
    assert res.ok and res.relaxed_rows == (prio.ROW_NAMES[VEL_U],)
    assert res.degraded is DegradedMode.VELOCITY
    assert res.slack[FORCE] < 1e-9


def test_exact_penalty_holds_in_the_inertia_metric_and_fails_in_the_tau_norm(prioritized_dyn):
    """One feasible row on the wrist roll (M_99 ~ 6e-5 kg m^2) asking 0.5 N m more than tau_des (inside
    the 9 N m effort box): its multiplier in the tau-norm is ~2 x 0.5 / M_99 = 1.7e4 > the 1e3 weight,
    so that QP buys slack; normalised in the inertia metric the multiplier is 2 x 0.5 / sqrt(M_99) = 130."""
    dyn, R = prioritized_dyn
    tau_des = np.asarray(R.tau_des, float)
    a = np.zeros((1, N))
    a[0, 9] = 1.0
    l = np.array([tau_des[9] + 0.5])
    W = dyn.qp.W
    slacks = {}
    for name, z_scale, norm in (
        ("tau_norm", None, 1.0),
        ("metric", dyn.qp.z_scale, float(np.sqrt((a[0] ** 2) @ (1.0 / W)))),
    ):
        qp = TorqueQP(*dyn.qp_args, W_diag=W, n_rows=1, z_scale=z_scale, **{**dyn.qp_kw, "slack_lin": 1.0e3})
        sol = qp.solve(tau_des, a / norm, l / norm)
        assert str(sol.info.status) == "solved"
        slacks[name] = float(sol.x[qp.nz]) * norm
    assert slacks["metric"] < 1e-6
    assert slacks["tau_norm"] > 0.1


def test_the_paper_rows_report_their_relaxation_as_a_degraded_mode_too():
    """row_set paper: a relaxed velocity row is VELOCITY, a relaxed energy row (every task bound) FORCE."""
    asm = assemble(_scenario())
    core = ControllerCore(asm, Switches.of(None))
    plant = build_plant(asm)
    w = true_wrench_in_sensor(asm.model_true, asm.contact, plant.q, plant.lambda_I)
    kin = core.kinematic_step(0.0, plant.q, plant.zeta, w)
    assert core.torque_step(0.0, plant.q, plant.zeta, w, kin.zeta_r, kin.zeta_r_dot).ok
    dyn = core.dyn
    R = dyn.rows(
        0.0,
        plant.zeta,
        core.lambda_I_used(plant.q, w),
        kin.zeta_r,
        kin.zeta_r_dot,
        dyn.terms(0.0, plant.q, plant.zeta),
    )
    for row, mode in ((0, DegradedMode.VELOCITY), (1, DegradedMode.FORCE)):
        a = np.zeros((2, N))
        l = np.full(2, -1e12)
        a[row, 0], l[row] = 1.0, 1.0e4  # 10 kN of surge force: beyond the thrusters
        res = dyn.solve_rows(R._replace(a=a, l=l))
        assert res.ok and res.relaxed_rows == (dyn.row_names[row],) and res.degraded is mode
