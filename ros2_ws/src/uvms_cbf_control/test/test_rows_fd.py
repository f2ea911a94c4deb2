"""QP rows' tau-coefficients and constants vs finite differences of b_dot along the model's forward dynamics.

Real uvms_model (nominal parameters, plant = controller model, delta = 0, delta_bar = 0, current 0).
For the energy row Phi' is known exactly in the test (dPhi_lo = dPhi_hi = Phi'(chi) of the state), so
the row must predict b_d_dot exactly. Central differences with h = 1e-6 s; tolerance 1e-5 relative to
the size of the terms (stated, not widened).
"""

import numpy as np

from uvms_cbf_control.errors import soft_min_barrier
from uvms_scenario.assembly import resolve_plane
from uvms_scenario.reference import Reference
from uvms_scenario.scenario import load_scenario
from uvms_scenario.task import task_errors


def _setup():
    from uvms_cbf_control.dynamic_cbf import DynamicCBF
    from uvms_model.contact import ContactModel
    from uvms_model.initial import solve_initial_contact
    from uvms_model.model import UVMSModel
    from uvms_model.model_params import load_model_params

    sc = load_scenario("paper")
    sc = sc.with_overrides({"controller": "paper", "dynamic.delta_bar": [0.0] * 10, "trajectory.ramp": 0.0})
    m = UVMSModel(load_model_params())
    plane = resolve_plane(sc, m)
    contact = ContactModel(plane.p_s_I, plane.n_s_I, "quadratic", sc.contact.k)
    q0 = solve_initial_contact(m, contact, 0.8, sc.trajectory.R_d_IE, np.array(sc.plant.q_guess))
    reference = Reference.of(sc, plane.tangential(m.forward_kinematics(q0)[0]) + 0.01)
    return sc, m, contact, q0, DynamicCBF, plane, reference


def test_velocity_and_energy_rows_vs_fd():
    sc, m, contact, q0, DynamicCBF, plane, reference = _setup()
    rng = np.random.default_rng(5)
    h = 1e-6
    for trial in range(20):
        q = m.integrate_configuration(q0, rng.normal(size=10) * 0.01, 1.0)
        zeta = rng.normal(size=10) * 0.05
        tau = rng.normal(size=10) * 2.0
        t = rng.uniform(0, 30)
        zr, zr_dot = rng.normal(size=10) * 0.05, rng.normal(size=10) * 0.1
        p_e, _ = m.forward_kinematics(q)
        chi = contact.deformation(p_e)
        dphi = contact.dforce(chi)
        sc2 = sc.with_overrides({"contact.k_range": None, "contact.dphi_lo": dphi, "contact.dphi_hi": dphi})
        dyn = DynamicCBF(sc2, m, plane, reference, np.zeros(10), (dphi, dphi), actuator_limits=False)
        J = m.jacobian(q)
        lam = contact.wrench_I(p_e, J @ zeta)
        terms = m.terms(q, zeta, np.zeros(3))
        R = dyn.rows(t, zeta, lam, zr, zr_dot, terms)

        def barrier_values(s):
            qd = m.forward_dynamics(q, zeta, tau, lam, np.zeros(3))
            qs = m.integrate_configuration(q, zeta, s)
            zs = zeta + s * qd
            p, Rm = m.forward_kinematics(qs)
            f = contact.force(contact.deformation(p))
            f_d, _, p_d, _, R_d, _ = reference.at(t + s)
            e = task_errors(f, p, Rm, f_d, p_d, R_d, plane)
            bk, _ = soft_min_barrier(e, sc.M_lo, sc.M_hi, dyn.eta)
            Ms = m.terms(qs, zs, np.zeros(3)).M
            xi = (zs - (zr + s * zr_dot)) / dyn.prologue.rho
            return 0.5 * (1 - xi @ xi), -0.5 * zs @ Ms @ zs + dyn.prologue.gamma_d * bk

        bp, bm = barrier_values(h), barrier_values(-h)
        fd_v, fd_d = (bp[0] - bm[0]) / (2 * h), (bp[1] - bm[1]) / (2 * h)
        a, l = R.a, R.l
        pred_v = a[0] @ tau - l[0] - dyn.row_strategy.a_v * R.b_v
        pred_d = a[1] @ tau - l[1] - dyn.prologue.a_d * R.b_d
        scale_v = abs(a[0]) @ abs(tau) + abs(l[0]) + 1e-3
        scale_d = abs(a[1]) @ abs(tau) + abs(l[1]) + 1e-3
        assert abs(pred_v - fd_v) < 1e-5 * scale_v, (trial, pred_v, fd_v)
        assert abs(pred_d - fd_d) < 1e-5 * scale_d, (trial, pred_d, fd_d)
