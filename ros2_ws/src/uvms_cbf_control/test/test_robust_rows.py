"""The robust rows (derivation notes D28-D31): the tracking-error energy row against finite differences of
h_d along the model's forward dynamics, its authority at rest where the paper's energy row has none, the
disturbance claim and its one-period-late check, the first period's stated bound, the certificate's
flags - each on constructed cases where it must hold and where it must fail."""

import numpy as np
import pytest

from uvms_cbf_control.certificate import kinematic_certificate, torque_certificate
from uvms_cbf_control.errors import soft_min_barrier
from uvms_cbf_control.force_estimate import ForceEvidence
from uvms_cbf_control.period_disturbance import DisturbanceClaim, DisturbanceDesign, DisturbanceTracker
from uvms_cbf_control.robust_rows import RobustCycle
from uvms_cbf_control.status import ControlStatus, Uncertified
from uvms_scenario.assembly import resolve_plane
from uvms_scenario.reference import Reference
from uvms_scenario.scenario import load_scenario
from uvms_scenario.task import task_errors

N = 10


def no_error_claim(prediction=None):
    """A claim with an empty error set (the FD test checks the row's known part alone)."""
    z = np.zeros(N)
    return DisturbanceClaim(z if prediction is None else prediction, np.zeros((1, N)), z, z, 0.0, z, False)


def _setup():
    from uvms_cbf_control.dynamic_cbf import DynamicCBF
    from uvms_model.contact import ContactModel
    from uvms_model.initial import solve_initial_contact
    from uvms_model.model import UVMSModel
    from uvms_model.model_params import load_model_params

    sc = load_scenario("paper").with_overrides({"trajectory.ramp": 0.0})
    m = UVMSModel(load_model_params())
    plane = resolve_plane(sc, m)
    contact = ContactModel(plane.p_s_I, plane.n_s_I, "quadratic", sc.contact.k)
    q0 = solve_initial_contact(m, contact, 0.8, sc.trajectory.R_d_IE, np.array(sc.plant.q_guess))
    reference = Reference.of(sc, plane.tangential(m.forward_kinematics(q0)[0]) + 0.01)
    return sc, m, contact, q0, DynamicCBF, plane, reference


def _robust(sc, DynamicCBF, m, plane, reference, dphi):
    from uvms_cbf_control.force_estimate import ForceEstimatorConfig
    from uvms_cbf_control.robust_design import RobustDesign

    sc2 = sc.with_overrides({"contact.k_range": None, "contact.dphi_lo": dphi, "contact.dphi_hi": dphi})
    z = np.zeros(N)
    force = ForceEstimatorConfig(0.05, 5.0, 0.1, 2.0, 300.0, 300.0, dphi, dphi)  # not used by rows()
    design = RobustDesign(force, DisturbanceDesign(z, np.zeros((1, N)), z, z), np.ones(N), ())
    return sc2, DynamicCBF(
        sc2, m, plane, reference, np.zeros(N), (dphi, dphi), actuator_limits=False, robust=design
    )


def test_the_tracking_energy_row_is_the_derivative_of_h_d():
    """h_d = gamma_d b_k - 1/2 z~^T M z~ (z~ = zeta - zeta_r): the row's a tau - l - a_d h_d equals dh_d/dt
    (central differences along the nominal forward dynamics, zeta_r moving with zeta_r_dot; Phi' known
    exactly, empty error set). 20 random states; tolerance 1e-5 of the terms (as test_rows_fd)."""
    sc, m, contact, q0, DynamicCBF, plane, reference = _setup()
    rng = np.random.default_rng(7)
    h = 1e-6
    for trial in range(20):
        q = m.integrate_configuration(q0, rng.normal(size=N) * 0.01, 1.0)
        zeta = rng.normal(size=N) * 0.05
        tau = rng.normal(size=N) * 2.0
        t = rng.uniform(0, 30)
        zr, zr_dot = rng.normal(size=N) * 0.05, rng.normal(size=N) * 0.1
        p_e, _ = m.forward_kinematics(q)
        dphi = contact.dforce(contact.deformation(p_e))
        sc2, dyn = _robust(sc, DynamicCBF, m, plane, reference, dphi)
        lam = contact.wrench_I(p_e, m.jacobian(q) @ zeta)
        terms = m.terms(q, zeta, np.zeros(3))
        qd = m.forward_dynamics(q, zeta, tau, lam, np.zeros(3))
        M_dot = (m.terms(m.integrate_configuration(q, zeta, h), zeta, np.zeros(3)).M - terms.M) / h
        R = dyn.rows(t, zeta, lam, zr, zr_dot, terms, RobustCycle(no_error_claim(), M_dot))

        def h_d(s):
            qs = m.integrate_configuration(q, zeta, s)
            zs = zeta + s * qd
            p, Rm = m.forward_kinematics(qs)
            f = contact.force(contact.deformation(p))
            f_d, _, p_d, _, R_d, _ = reference.at(t + s)
            e = task_errors(f, p, Rm, f_d, p_d, R_d, plane)
            bk, _ = soft_min_barrier(e, sc2.M_lo, sc2.M_hi, dyn.eta)
            et = zs - (zr + s * zr_dot)
            return dyn.prologue.gamma_d * bk - 0.5 * et @ m.terms(qs, zs, np.zeros(3)).M @ et

        fd = (h_d(h) - h_d(-h)) / (2 * h)
        pred = R.a[0] @ tau - R.l[0] - dyn.prologue.a_d * R.b_d
        scale = abs(R.a[0]) @ abs(tau) + abs(R.l[0]) + 1e-3
        assert abs(pred - fd) < 1e-5 * scale, (trial, pred, fd)


def test_at_zeta_r_the_row_is_the_kinematic_condition_and_at_rest_keeps_the_authority_paper_eq_30_lacks():
    """Near the force bound (f = 0.315 N, f_d - Mlo_f = 0.311 N) with f_d rising (a ramp: e_f_dot = -f_d_dot
    drives the force barrier down), the kinematic layer's zeta_r pushes into the wall. (a) At zeta = zeta_r
    the tracking row has no tau-coefficients and reads the kinematic layer's condition: it holds (l <= 0).
    (b) At rest (zeta = 0) the row on zeta (the ablation tracking_energy false, paper eq. (30)) has no
    tau-coefficients either and l > 0: no tau keeps it (derivation note D12); the tracking row has
    a = zeta_r != 0 there, so a tau keeps it."""
    from uvms_cbf_control.kinematic_cbf import KinematicCBF
    from uvms_model.contact import ContactModel
    from uvms_model.initial import solve_initial_contact

    sc, m, _, _, DynamicCBF, plane, reference = _setup()
    sc = sc.with_overrides(
        {
            "force.f_d": {"type": "ramp", "start": 1.0, "end": 1.25, "t0": 0.0, "t1": 4.0},
            "trajectory.amplitude": [0, 0],
        }
    )
    reference = Reference.of(sc, reference.p_t0)
    contact = ContactModel(plane.p_s_I, plane.n_s_I, "quadratic", sc.contact.k)
    q = solve_initial_contact(m, contact, 0.315, sc.trajectory.R_d_IE, np.array(sc.plant.q_guess))
    p_e, _ = m.forward_kinematics(q)
    dphi = contact.dforce(contact.deformation(p_e))
    sc2, dyn = _robust(sc, DynamicCBF, m, plane, reference, dphi)
    _, dyn_zeta = _robust(
        sc.with_overrides({"dynamic.robust.tracking_energy": False}), DynamicCBF, m, plane, reference, dphi
    )
    kin = KinematicCBF(sc2, m, plane, reference, (dphi, dphi))
    t = 0.5  # the ramp is rising: f_d = 1.011 N, e_f = -0.696 N, 4 mN inside the bound
    lam = contact.wrench_I(p_e, np.zeros(6))
    out = kin.step(t, q, np.zeros(N), float(plane.n_s_I @ lam[:3]))
    zeta_r = out.zeta_r
    assert -0.7 < out.e[0] < -0.69 and abs(zeta_r).max() > 0  # near the bound; zeta_r presses in
    cycle = RobustCycle(no_error_claim(), np.zeros((N, N)))
    # (a) zeta = zeta_r: no tau-coefficients, the kinematic condition holds
    terms = m.terms(q, zeta_r, np.zeros(3))
    R = dyn.rows(t, zeta_r, lam, zeta_r, np.zeros(N), terms, cycle)
    assert np.all(R.a[0] == 0.0) and R.l[0] <= 1e-9, R.l[0]
    # (b) at rest
    terms0 = m.terms(q, np.zeros(N), np.zeros(3))
    R_zeta = dyn_zeta.rows(t, np.zeros(N), lam, zeta_r, np.zeros(N), terms0, cycle)
    assert np.all(R_zeta.a[0] == 0.0) and R_zeta.l[0] > 0.0, R_zeta.l[0]
    R_track = dyn.rows(t, np.zeros(N), lam, zeta_r, np.zeros(N), terms0, cycle)
    assert np.allclose(R_track.a[0], zeta_r) and np.linalg.norm(R_track.a[0]) > 0


def test_the_claim_holds_while_the_disturbance_changes_within_its_rate_and_fails_on_a_jump():
    inc = np.full(N, 0.1)
    design = DisturbanceDesign(inc, np.array([np.full(N, 2.0), np.full(N, -2.0)]), np.zeros(N), np.zeros(N))
    tracker = DisturbanceTracker(design)
    M = np.eye(N)
    zeta, t, dt = np.zeros(N), 0.0, 0.01
    claim, held = tracker.update(t, M, zeta, np.zeros(N), np.zeros(N), np.zeros(N), 0.0, 0.0)
    assert held is None and claim.first and np.all(claim.prediction == 0) and np.all(claim.hull(M) == 2.0)
    # delta ramps by 0.05 per period (inside the increment 0.1): every claim holds
    delta = np.full(N, 1.0)
    for k in range(1, 20):
        delta = delta + 0.05
        zeta = zeta - dt * delta  # M dzeta = dt (tau - hJ - delta) with tau = hJ = 0
        t += dt
        claim, held = tracker.update(t, M, zeta, np.zeros(N), np.zeros(N), np.zeros(N), 0.0, 0.0)
        assert held, k
        assert not claim.first and np.allclose(claim.prediction, delta)
    # a jump of 0.5 (beyond the increment): the check one period later says so
    zeta = zeta - dt * (delta + 0.5)
    claim, held = tracker.update(t + dt, M, zeta, np.zeros(N), np.zeros(N), np.zeros(N), 0.0, 0.0)
    assert held is False


def test_the_claims_margins_are_its_worst_cases():
    """accel_bound and power_bound are the maxima of |M^-1 err| and |v^T err| over the error set's vertices
    (checked against brute-force sampling of the set)."""
    rng = np.random.default_rng(3)
    M = np.diag(rng.uniform(0.5, 2.0, N)) + 0.05 * np.ones((N, N))
    M_inv = np.linalg.inv(M)
    claim = DisturbanceClaim(
        np.zeros(N),
        rng.normal(size=(4, N)),
        rng.uniform(0, 0.2, N),
        rng.normal(size=N),
        0.3,
        rng.uniform(0, 0.1, N),
        True,
    )
    v = rng.normal(size=N)
    worst_acc, worst_pow = np.zeros(N), 0.0
    for _ in range(4000):  # points of the set: a vertex mix, box, force and inertia parts at their extremes
        w = rng.dirichlet(np.ones(4))
        err = (
            w @ claim.vertices
            + rng.choice([-1, 1], N) * claim.box
            + rng.choice([-1, 1]) * claim.force_scale * claim.force_direction
        )
        err = err + M @ (rng.choice([-1, 1], N) * claim.inertia_step)
        worst_acc = np.maximum(worst_acc, np.abs(M_inv @ err))
        worst_pow = max(worst_pow, abs(v @ err))
    assert np.all(worst_acc <= claim.accel_bound(M_inv) + 1e-12)
    assert worst_pow <= claim.power_bound(v, M) + 1e-12


def test_the_certificate_names_each_condition_that_did_not_hold():
    ok = torque_certificate(ControlStatus.OK, True, np.zeros(N, bool), True, ForceEvidence.CONSISTENT, 0.4)
    assert ok == Uncertified(0)
    cases = {
        Uncertified.SLACK: dict(status=ControlStatus.QP_RELAXED),
        Uncertified.QP_FAILED: dict(status=ControlStatus.QP_FAILED),
        Uncertified.INPUTS: dict(status=ControlStatus.STALE_STATE),
        Uncertified.MARGIN: dict(margin=np.eye(N, dtype=bool)[3]),
        Uncertified.DISTURBANCE: dict(held=False),
        Uncertified.FORCE_ESTIMATE: dict(evidence=ForceEvidence.MEASUREMENT_INCONSISTENT),
        Uncertified.STIFFNESS: dict(evidence=ForceEvidence.STIFFNESS_INCONSISTENT),
        Uncertified.BARRIER: dict(b_k=-0.01),
    }
    for flag, kw in cases.items():
        got = torque_certificate(
            kw.get("status", ControlStatus.OK),
            True,
            kw.get("margin", np.zeros(N, bool)),
            kw.get("held", True),
            kw.get("evidence", ForceEvidence.CONSISTENT),
            kw.get("b_k", 0.4),
        )
        assert got == flag, (flag, got)
    assert torque_certificate(ControlStatus.OK, False) == Uncertified.NOT_ROBUST
    assert kinematic_certificate(ControlStatus.OK, True, ForceEvidence.CONSISTENT, 0.2) == Uncertified(0)
    assert (
        kinematic_certificate(ControlStatus.OK, True, ForceEvidence.CONSISTENT, -0.1) == Uncertified.BARRIER
    )


@pytest.mark.parametrize("current, bound_joint_4", [(0.15, False), (0.4, True)])
def test_the_first_period_bound_is_stated_where_the_design_disturbance_exceeds_one_period(
    current, bound_joint_4
):
    """The first period (nothing measured): joint 4's margin under the 0.4 m/s design exceeds the interval
    (|xi| <= mu_4 > 1 stated, an ISS bound); under paper.yaml's 0.15 m/s design every DOF is certified."""
    from uvms_cbf_control.robust_design import robust_design
    from uvms_scenario.assembly import assemble

    sc = load_scenario("paper").with_overrides({"design.current_max": [current] * 3})
    d = robust_design(assemble(sc))
    assert bool(d.first_period_bound[9] > 1.0) is bound_joint_4
    assert bool(d.notes) is bound_joint_4 and all(n.startswith("joint_4:") for n in d.notes)
