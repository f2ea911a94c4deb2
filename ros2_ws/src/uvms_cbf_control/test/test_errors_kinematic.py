"""Analytic derivatives vs finite differences; closed-form kinematic filter vs a general QP (OSQP)."""

import numpy as np
import osqp
import scipy.sparse as sp
from scipy.spatial.transform import Rotation

from uvms_cbf_control.errors import L_matrix, barrier_grads, barriers, soft_min_barrier, task_error_rates
from uvms_cbf_control.kinematic_cbf import kinematic_filter, weighted_damped_pinv
from uvms_scenario.task import Plane, orientation_error, task_errors

RNG = np.random.default_rng(1234)
M_LO = np.array([0.7, 0.1, 0.1, 0.3, 0.2, 0.2])
M_HI = np.array([0.5, 0.1, 0.1, 0.3, 0.2, 0.2])


def _expm_so3(w, h):
    return Rotation.from_rotvec(w * h).as_matrix()


def _rot_near_identity(max_angle=1.0):
    v = RNG.normal(size=3)
    return Rotation.from_rotvec(v / np.linalg.norm(v) * RNG.uniform(0, max_angle)).as_matrix()


def test_L_matrix_vs_finite_differences():
    """e_o_dot = L^T w_d - L w_e (derivation note D4), central differences, tol 1e-7 abs (h = 1e-5)."""
    h = 1e-5
    worst = 0.0
    for _ in range(200):
        Re, Rd = _rot_near_identity(1.2) @ _rot_near_identity(0.3), _rot_near_identity(1.0)
        we, wd = RNG.normal(size=3), RNG.normal(size=3)
        eo = lambda s: orientation_error(_expm_so3(we, s) @ Re, _expm_so3(wd, s) @ Rd)  # noqa: E731
        fd = (eo(h) - eo(-h)) / (2 * h)
        L = L_matrix(Re, Rd)
        worst = max(worst, np.max(np.abs(fd - (L.T @ wd - L @ we))))
    assert worst < 1e-7, worst


def test_paper_L_is_wrong():
    """The paper's printed L (eq. (10), e_o_dot = L w_e - L w_d) does NOT match (derivation note D4)."""
    h = 1e-6
    Re, Rd = _rot_near_identity(0.8), _rot_near_identity(0.8)
    we = RNG.normal(size=3)
    from uvms_cbf_control.errors import skew

    Lp = 0.5 * sum(skew(Re[:, k]) @ skew(Rd[:, k]) for k in range(3))
    fd = (orientation_error(_expm_so3(we, h) @ Re, Rd) - orientation_error(_expm_so3(we, -h) @ Re, Rd)) / (
        2 * h
    )
    assert np.max(np.abs(fd - Lp @ we)) > 1e-2


def test_error_rate_map_vs_finite_differences():
    """Full e_dot map (force, general plane, orientation) along an analytic motion; tol 1e-6 abs, h = 1e-6."""
    h = 1e-6
    k = 300.0
    worst = 0.0
    for _ in range(100):
        n = RNG.normal(size=3)
        plane = Plane(RNG.normal(size=3) * 0.1, n, RNG.normal(size=3))
        p0 = plane.point(RNG.normal(size=2) * 0.05, chi=RNG.uniform(0.02, 0.08))
        v = RNG.normal(size=3) * 0.1
        w = RNG.normal(size=3) * 0.5
        Re0, Rd = _rot_near_identity(0.5), _rot_near_identity(0.5)
        wd = RNG.normal(size=3) * 0.2
        f_d0, f_d_dot = 1.0, RNG.normal()
        pd0, pd_dot = RNG.normal(size=2) * 0.05, RNG.normal(size=2) * 0.1

        def e_at(s):
            p = p0 + v * s
            chi = plane.deformation(p)
            return task_errors(
                k * chi**2,
                p,
                _expm_so3(w, s) @ Re0,
                f_d0 + f_d_dot * s,
                pd0 + pd_dot * s,
                _expm_so3(wd, s) @ Rd,
                plane,
            )

        fd = (e_at(h) - e_at(-h)) / (2 * h)
        chi0 = plane.deformation(p0)
        an = task_error_rates(v, w, Re0, Rd, plane, 2 * k * chi0, f_d_dot, pd_dot, wd)
        worst = max(worst, np.max(np.abs(fd - an)))
    assert worst < 1e-6, worst


def test_L_condition_number_closed_form_equals_svd():
    """L_condition_number (closed form on the rotation R_e R_d^T) = np.linalg.cond(L): 1e-10 relative for
    cond < 1e4 (the guard's range: L_cond_max 1e3), over random and near-90-degree relative rotations."""
    from uvms_cbf_control.errors import L_condition_number

    for k in range(2000):
        Rd = _rot_near_identity(3.0)
        Re = _rot_near_identity(3.0) @ Rd if k % 2 else _expm_so3(RNG.normal(size=3), 1.0) @ Rd
        if k % 5 == 0:  # relative rotation close to 90 deg (L near singular)
            a = RNG.normal(size=3)
            Re = _expm_so3(a / np.linalg.norm(a), np.pi / 2 + RNG.normal(scale=1e-3)) @ Rd
        L = L_matrix(Re, Rd)
        ref = np.linalg.cond(L)
        if ref < 1e4:
            assert abs(L_condition_number(L) - ref) <= 1e-10 * ref


def test_error_rates_block_form_equals_matrix_form():
    """task_error_rates (row blocks) = error_rate_matrix @ [v; w] + error_rate_ff, with and without a given L
    (1e-14 relative: the same sums in another order)."""
    from uvms_cbf_control.errors import error_rate_ff, error_rate_matrix

    for _ in range(100):
        plane = Plane(RNG.normal(size=3) * 0.1, RNG.normal(size=3), RNG.normal(size=3))
        v, w, wd = RNG.normal(size=3), RNG.normal(size=3), RNG.normal(size=3)
        Re, Rd = _rot_near_identity(1.0), _rot_near_identity(1.0)
        dphi, f_d_dot, pd_dot = RNG.uniform(10, 50), RNG.normal(), RNG.normal(size=2)
        ref = error_rate_matrix(Re, Rd, plane, dphi) @ np.concatenate([v, w]) + error_rate_ff(
            Re, Rd, f_d_dot, pd_dot, wd
        )
        for L in (None, L_matrix(Re, Rd)):
            an = task_error_rates(v, w, Re, Rd, plane, dphi, f_d_dot, pd_dot, wd, L)
            assert np.allclose(an, ref, rtol=1e-14, atol=1e-14)


def test_soft_min_gradient_vs_finite_differences():
    """grad_e b_k (scaled barriers, derivation note D10) vs central differences; tol 1e-6 abs, h = 1e-7."""
    h = 1e-7
    worst = 0.0
    for _ in range(300):
        e = RNG.uniform(-M_LO, M_HI) * 0.95
        bk, g = soft_min_barrier(e, M_LO, M_HI, 50.0)
        fd = np.array(
            [
                (
                    soft_min_barrier(e + h * np.eye(6)[i], M_LO, M_HI, 50.0)[0]
                    - soft_min_barrier(e - h * np.eye(6)[i], M_LO, M_HI, 50.0)[0]
                )
                / (2 * h)
                for i in range(6)
            ]
        )
        worst = max(worst, np.max(np.abs(fd - g)))
        s = barriers(e, M_LO, M_HI) / ((M_LO + M_HI) / 2) ** 2
        assert s.min() - np.log(6) / 50 - 1e-12 <= bk <= s.min() + 1e-12  # soft-min bounds
    assert worst < 1e-6, worst


def test_barrier_gradient():
    e = RNG.uniform(-M_LO, M_HI)
    h = 1e-7
    fd = (barriers(e + h, M_LO, M_HI) - barriers(e - h, M_LO, M_HI)) / (2 * h)
    assert np.max(np.abs(fd - barrier_grads(e, M_LO, M_HI))) < 1e-8


def test_closed_form_filter_equals_osqp_1000_instances():
    """Closed form (derivation note D5) vs OSQP (eps 1e-9, polishing) on 1,000 random instances;
    tol 1e-6 abs."""
    worst, n_active = 0.0, 0
    for _ in range(1000):
        e = RNG.uniform(-M_LO, M_HI) * RNG.uniform(0.0, 1.0)
        e_dot_c = RNG.normal(size=6) * RNG.choice([0.1, 1.0, 10.0])
        alpha = RNG.uniform(0.1, 10.0, size=6)
        cf, active = kinematic_filter(e, e_dot_c, M_LO, M_HI, alpha)
        n_active += int(active.any())
        db = barrier_grads(e, M_LO, M_HI)
        A = sp.csc_matrix(np.diag(db))
        lo = -alpha * barriers(e, M_LO, M_HI)
        prob = osqp.OSQP()
        prob.setup(
            sp.csc_matrix(2 * np.eye(6)),
            -2 * e_dot_c,
            A,
            lo,
            np.full(6, np.inf),
            verbose=False,
            eps_abs=1e-9,
            eps_rel=1e-9,
            polishing=True,
            max_iter=100000,
        )
        r = prob.solve(raise_error=False)
        assert r.info.status == "solved"
        worst = max(worst, np.max(np.abs(r.x - cf)))
    assert n_active > 200  # the constraint is exercised
    assert worst < 1e-6, worst


def test_weighted_damped_pinv_realises_task_and_nullspace():
    """J zeta_r = x_dot_star (residual < 1e-4 * |x|, damping 1e-4) and J N z0 ~ 0 on random J."""
    w = np.array([10.0] * 3 + [20.0] * 3 + [1.0] * 4)
    for _ in range(100):
        J = RNG.normal(size=(6, 10))
        x = RNG.normal(size=6)
        z0 = RNG.normal(size=10)
        Jp = weighted_damped_pinv(J, w, 1e-8)
        zr = Jp @ x + z0 - Jp @ (J @ z0)
        assert np.linalg.norm(J @ zr - x) < 1e-5 * (1 + np.linalg.norm(x))
        # undamped: equals W^-1 J^T (J W^-1 J^T)^-1
        Wi = np.diag(1 / w)
        ref = Wi @ J.T @ np.linalg.inv(J @ Wi @ J.T)
        assert np.allclose(Jp, ref, atol=1e-6)


def test_closed_form_orientation_error_and_L_match_literal_definitions():
    """The loop-free forms used in the 100 Hz path equal the literal definitions (paper eq. (8c),
    derivation note D4)."""
    from scipy.spatial.transform import Rotation

    from uvms_cbf_control.errors import L_matrix, L_matrix_reference, cross3
    from uvms_scenario.task import orientation_error, orientation_error_reference

    rng = np.random.default_rng(11)
    for _ in range(200):
        Re = Rotation.random(random_state=rng.integers(1e9)).as_matrix()
        Rd = Rotation.random(random_state=rng.integers(1e9)).as_matrix()
        assert np.allclose(orientation_error(Re, Rd), orientation_error_reference(Re, Rd), atol=1e-14)
        assert np.allclose(L_matrix(Re, Rd), L_matrix_reference(Re, Rd), atol=1e-14)
        a, b = rng.normal(size=3), rng.normal(size=3)
        assert np.allclose(cross3(a, b), np.cross(a, b), atol=1e-14)
