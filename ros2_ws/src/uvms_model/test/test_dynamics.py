"""Dynamics properties (derivation note D21). Tolerances stated per test."""

import numpy as np
from uvms_model_testutil import random_config, random_velocity

from uvms_model.model import UVMSModel
from uvms_model.rnea_oracle import RigidBodyOracle


def test_mass_matrix_spd(model):
    """M(q) symmetric (1e-12 abs) and positive definite (min eigenvalue > 1e-6) on 50 random configs."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = random_config(rng)
        M = model.mass_matrix(q)
        assert np.max(np.abs(M - M.T)) < 1e-12
        assert np.linalg.eigvalsh(M).min() > 1e-6
        Mt = model.terms(q, np.zeros(10)).M
        assert np.allclose(Mt, M, atol=1e-12)


def test_coriolis_power(model):
    """Energy identity of the Coriolis term at zero current (added-mass Coriolis included).

    Note (derivation note D3: the usual wording "zeta^T C zeta = 0" is too strong): for a multibody system
    zeta^T C zeta = 0 holds
    only when M is constant along the motion; in general zeta^T C zeta = 1/2 zeta^T M_dot zeta (equivalent
    to zeta^T (M_dot/2 - C) zeta = 0, which is what the energy CBF uses). In body-frame coordinates
    M depends on q_m only, so with qdot_m = 0 the exact statement zeta . c = 0 holds. Checks:
      (a) qdot_m = 0: |zeta . c| < 1e-10 * (|zeta| |c| + 1);
      (b) general zeta: zeta . c = 1/2 zeta^T M_dot zeta, M_dot by central FD (h = 1e-6), tol 1e-6;
      (c) C(q, zeta) zeta == c (1e-10) and zeta^T C_A zeta = 0 for the added-mass part (1e-12).
    """
    rng = np.random.default_rng(1)
    h = 1e-6
    for _ in range(50):
        q, z = random_config(rng), random_velocity(rng, 1.0)
        z0 = z.copy()
        z0[6:] = 0.0
        c0 = model.terms(q, z0, None).c
        assert abs(z0 @ c0) < 1e-10 * (np.linalg.norm(z0) * np.linalg.norm(c0) + 1.0)
        assert np.linalg.norm(c0) > 1e-3  # non-trivial
        c = model.terms(q, z, None).c
        Mdot = (
            model.mass_matrix(model.integrate_configuration(q, z, h))
            - model.mass_matrix(model.integrate_configuration(q, z, -h))
        ) / (2 * h)
        assert abs(z @ c - 0.5 * z @ Mdot @ z) < 1e-6
        C = model.coriolis_matrix(q, z)
        assert np.allclose(C @ z, c, atol=1e-10)
        CA = model.added_mass_coriolis_matrix(z[:6])
        assert abs(z[:6] @ CA @ z[:6]) < 1e-12 and np.allclose(CA, -CA.T)


def test_mdot_minus_2c_skew(model):
    """M_dot - 2C skew: M_dot by central differences along q(t) = q (+) t zeta, h = 1e-6.
    Tolerance 1e-6 abs on the symmetric part (FD error ~ h^2 |M'''| plus roundoff 1e-16/h^... ~1e-9)."""
    rng = np.random.default_rng(2)
    h = 1e-6
    for _ in range(20):
        q, z = random_config(rng), random_velocity(rng, 1.0)
        Mp = model.mass_matrix(model.integrate_configuration(q, z, h))
        Mm = model.mass_matrix(model.integrate_configuration(q, z, -h))
        Mdot = (Mp - Mm) / (2 * h)
        N = Mdot - 2 * model.coriolis_matrix(q, z)
        assert np.max(np.abs(N + N.T)) < 1e-6
        # and M_dot is not trivially zero (the test can fail)
        assert np.max(np.abs(Mdot)) > 1e-4


def test_rigid_body_matches_numpy_oracle(params):
    """Pinocchio engine vs independent numpy RNEA, added mass off: M and C_RB zeta to 1e-10 abs."""
    model = UVMSModel(params, added_mass=False)
    oracle = RigidBodyOracle(params, link_added_mass=False)
    rng = np.random.default_rng(3)
    for _ in range(30):
        q, z = random_config(rng), random_velocity(rng, 1.0)
        assert np.allclose(model.mass_matrix(q), oracle.mass_matrix(q), atol=1e-10, rtol=0)
        t = model.terms(q, z, None)
        assert np.allclose(t.c, oracle.bias(q, z), atol=1e-10, rtol=0)
        p_o, R_o = oracle.tool_pose(q)
        assert np.allclose(t.p_e_I, p_o, atol=1e-12) and np.allclose(t.R_IE, R_o, atol=1e-12)


def test_link_added_mass_matches_oracle(params):
    """With link added mass on (isotropic, rigid-body-like), M - diag(M_A) and c - c_A equal the oracle
    built with the augmented link inertias (1e-10 abs)."""
    model = UVMSModel(params, added_mass=True, damping=False)
    oracle = RigidBodyOracle(params, link_added_mass=True)
    rng = np.random.default_rng(4)
    for _ in range(10):
        q, z = random_config(rng), random_velocity(rng, 1.0)
        M = model.mass_matrix(q)
        M[np.arange(6), np.arange(6)] -= params.vehicle.added_mass
        assert np.allclose(M, oracle.mass_matrix(q), atol=1e-10)
        c = model.terms(q, z, None).c
        c[:6] -= model._added_mass_coriolis(z[:6])
        assert np.allclose(c, oracle.bias(q, z), atol=1e-10)


def test_restoring_is_gradient_of_potential(model):
    """g(q) = dU/dq along the 10 tangent directions (central FD h=1e-6, tolerance 1e-6 N or N m)."""
    rng = np.random.default_rng(5)
    h = 1e-6
    for _ in range(10):
        q = random_config(rng)
        g = model.restoring_forces(q)
        gfd = np.zeros(10)
        for k in range(10):
            e = np.zeros(10)
            e[k] = 1.0
            gfd[k] = (
                model.potential_energy(model.integrate_configuration(q, e, h))
                - model.potential_energy(model.integrate_configuration(q, e, -h))
            ) / (2 * h)
        assert np.allclose(g, gfd, atol=1e-6)
        assert np.max(np.abs(g)) > 1e-2


def test_net_buoyancy_sign(params, model):
    """Documented choice: whole UVMS very slightly positively buoyant, 0 < B - W < 1 N; vertical g matches."""
    assert 0.0 < params.net_buoyancy < 1.0
    q = model.neutral()
    g = model.restoring_forces(q)
    assert abs(g[2] - params.net_buoyancy) < 1e-9  # z down: net upward force appears as +g_z on the LHS


def test_damping_dissipative_and_current(model):
    """zeta_rel . d >= 0 (dissipation) and d depends only on zeta - zeta_c: a body drifting with the
    current feels no drag (|d| < 1e-12)."""
    rng = np.random.default_rng(6)
    for _ in range(30):
        q, z = random_config(rng), random_velocity(rng, 0.5)
        vc = rng.normal(scale=0.2, size=3)
        t = model.terms(q, z, vc)
        zc = model._current_twist(q, vc)
        assert (z - zc) @ t.d >= 0.0
        t2 = model.terms(q, zc, vc)
        assert np.max(np.abs(t2.d)) < 1e-12
        # vehicle translating with the current in {I}: zc[:3] = R_IB^T vc
        assert np.isclose(np.linalg.norm(zc[:3]), np.linalg.norm(vc))


def test_forward_dynamics_consistent(model):
    """M zeta_dot + c + d + g + J^T lambda = tau (residual < 1e-9)."""
    rng = np.random.default_rng(7)
    for _ in range(10):
        q, z = random_config(rng), random_velocity(rng, 0.5)
        tau = rng.normal(size=10)
        lam = rng.normal(size=6)
        vc = rng.normal(scale=0.1, size=3)
        zd = model.forward_dynamics(q, z, tau, lam, vc)
        t = model.terms(q, z, vc)
        r = t.M @ zd + t.c + t.d + t.g + t.J.T @ lam - tau
        assert np.max(np.abs(r)) < 1e-9


def _integrate_oracle(q, dz):
    """Independent SE(3) x R^4 update for the oracle checks (exp map of a constant body twist, numpy)."""
    from uvms_model.rnea_oracle import quat_to_R

    v, w = dz[:3], dz[3:6]
    th = np.linalg.norm(w)
    S = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-12:
        Rexp, V = np.eye(3) + S, np.eye(3) + 0.5 * S
    else:
        Rexp = np.eye(3) + np.sin(th) / th * S + (1 - np.cos(th)) / th**2 * S @ S
        V = np.eye(3) + (1 - np.cos(th)) / th**2 * S + (th - np.sin(th)) / th**3 * S @ S
    R0 = quat_to_R(q[3:7])
    R1 = R0 @ Rexp
    qn = q.copy()
    qn[:3] = q[:3] + R0 @ (V @ v)
    # rotation matrix -> quaternion (x, y, z, w)
    import pinocchio as pin

    qn[3:7] = pin.Quaternion(R1).coeffs()
    qn[7:] = q[7:] + dz[6:]
    return qn


def test_drag_matches_independent_computation(params, model):
    """d(q, zeta_rel) vs an independent evaluation: vehicle Fossen linear+quadratic on nu_r plus, for each
    link, F = -0.5 rho Cd A |v| v (per link axis) at the COB with the COB velocity and the generalized force
    from central finite differences of the numpy-oracle kinematics (h = 1e-6). Tolerance 1e-6 abs."""
    from uvms_model.rnea_oracle import RigidBodyOracle

    oracle = RigidBodyOracle(params)
    rng = np.random.default_rng(8)
    h = 1e-6
    rho = params.environment.rho
    for _ in range(5):
        q, z = random_config(rng), random_velocity(rng, 0.5)
        vc = rng.normal(scale=0.2, size=3)
        t = model.terms(q, z, vc)
        from uvms_model.rnea_oracle import quat_to_R

        zc = np.zeros(10)
        zc[:3] = quat_to_R(q[3:7]).T @ vc
        zr = z - zc
        nu = zr[:6]
        v = params.vehicle
        d_ref = np.zeros(10)
        d_ref[:6] = (v.linear_damping + v.quadratic_damping * np.abs(nu)) * nu

        def cob(qq, k):
            R, p = oracle.poses(qq)[k]
            return p + R @ params.arm.bodies[k].cob, R

        for k in range(1, 5):
            b = params.arm.bodies[k]
            _, R = cob(q, k)
            v_w = (cob(_integrate_oracle(q, h * zr), k)[0] - cob(_integrate_oracle(q, -h * zr), k)[0]) / (
                2 * h
            )
            v_l = R.T @ v_w
            F_w = R @ (-0.5 * rho * b.drag_cd * b.drag_area * np.abs(v_l) * v_l)
            for j in range(10):
                e = np.zeros(10)
                e[j] = h
                dp = (cob(_integrate_oracle(q, e), k)[0] - cob(_integrate_oracle(q, -e), k)[0]) / (2 * h)
                d_ref[j] -= dp @ F_w
        assert np.allclose(t.d, d_ref, atol=1e-6)
        assert np.max(np.abs(t.d[6:])) > 1e-4  # link drag really present
