"""Torque QP: rows satisfied, zero slack when feasible, flagged (never raising) when infeasible, NaN rejected.

Synthetic model terms (random SPD M, random h, J) through a stub model with the contract's .terms();
thrust allocation = the real BlueROV2 Heavy B (uvms_model.thrusters) when available, else a random B.
Tolerances: row satisfaction 1e-6 (normalised rows, = dynamic.residual_tol); zero slack < 1e-7 (normalised)
on every instance that an independent LP finds strictly feasible with margin 1e-5.
"""

from types import SimpleNamespace

import numpy as np
from scipy.optimize import linprog

from uvms_cbf_control.dynamic_cbf import DynamicCBF
from uvms_cbf_control.status import ControlStatus
from uvms_scenario.reference import Reference
from uvms_scenario.scenario import load_scenario
from uvms_scenario.task import Plane

RNG = np.random.default_rng(99)


class StubModel:
    def __init__(self):
        A = RNG.normal(size=(10, 10))
        self.M = A @ A.T + np.diag([20, 20, 20, 1, 1, 1, 0.05, 0.05, 0.05, 0.05])
        self.J = RNG.normal(size=(6, 10)) * 0.3
        self.set_state()

    def set_state(self):
        self.c, self.d, self.g = (RNG.normal(size=10) for _ in range(3))

    def terms(self, q, zeta, v_current_I):
        return SimpleNamespace(
            M=self.M, c=self.c, d=self.d, g=self.g, J=self.J, p_e_I=np.array([0.0, 0.0, 0.0]), R_IE=np.eye(3)
        )


def _thrusters():
    try:
        from uvms_model.model_params import load_model_params
        from uvms_model.thrusters import ThrusterAllocation

        return ThrusterAllocation(load_model_params())
    except Exception:  # pragma: no cover
        return SimpleNamespace(
            B=RNG.normal(size=(6, 8)),
            f_min=-40 * np.ones(8),
            f_max=50 * np.ones(8),
            allocate=lambda w: (np.zeros(8), np.zeros(6), True),
        )


PLANE = Plane([0.0, 0, 0], [1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0])


def _scenario():
    return load_scenario("paper").with_overrides({"controller": "paper"})  # the paper's rows (D13, D17)


def _dyn(sc, model, reference=None, **kw):
    ref = reference or Reference.of(sc, np.zeros(2))
    return DynamicCBF(sc, model, PLANE, ref, sc.dynamic.delta_bar, sc.dphi_bounds(), **kw)


def _kin(zr, zrd):
    return zr, zrd


def _lam(f):
    return np.array([f, 0, 0, 0, 0, 0.0])


def _feasible(A_rows, l_rows, thr, tau_m_max, act, margin=1e-5):
    """Independent LP (HiGHS): exists tau (and thrusts) with the normalised rows A tau/|a| >= l/|a| + margin
    and the actuator box? (strict feasibility with a 1e-5 margin, i.e. 100 x the OSQP tolerance)"""
    na = np.maximum(np.linalg.norm(A_rows, axis=1), 1e-12)
    A_rows, l_rows = A_rows / na[:, None], l_rows / na + margin
    if act:
        B = thr.B
        G = np.zeros((10, 12))
        G[:6, :8] = B
        G[6:, 8:] = np.eye(4)
        bounds = [(lo, hi) for lo, hi in zip(thr.f_min, thr.f_max)] + [(-tau_m_max, tau_m_max)] * 4
    else:
        G = np.eye(10)
        bounds = [(None, None)] * 10
    res = linprog(np.zeros(G.shape[1]), A_ub=-(A_rows @ G), b_ub=-l_rows, bounds=bounds, method="highs")
    return res.status == 0


def _run_random(act, n=150):
    sc = _scenario()
    thr = _thrusters()
    model = StubModel()
    dyn = _dyn(sc, model, thrusters=thr, actuator_limits=act)
    n_active = n_feas = 0
    for k in range(n):
        model.set_state()
        zeta = RNG.normal(size=10) * RNG.choice([0.01, 0.1, 0.3])
        zr = zeta + RNG.normal(size=10) * RNG.choice([0.01, 0.1, 0.2])
        zrd = RNG.normal(size=10) * RNG.choice([0.0, 1.0, 20.0])
        q = np.zeros(11)
        q[6] = 1
        lam = _lam(RNG.uniform(0.3, 1.7))
        dyn.sigma[:] = 0
        dyn.t_last = None
        r = dyn.step(0.0, q, zeta, lam, *_kin(zr, zrd))
        assert r.ok, r.status
        R = dyn.rows(0.0, zeta, lam, *_kin(zr, zrd), model.terms(q, zeta, None))
        na = np.linalg.norm(R.a, axis=1)
        margin = (R.a @ r.tau - R.l) / np.maximum(na, 1e-12)
        slack_n = r.slack / np.maximum(na, 1e-12)
        # every row holds up to its slack
        assert np.all(margin + slack_n >= -1e-6), (margin, slack_n)
        if act:
            assert np.all(np.abs(r.tau[6:]) <= dyn.tau_m_max + 1e-6)
            assert r.thrust is not None
            assert np.all(r.thrust >= thr.f_min - 1e-6) and np.all(r.thrust <= thr.f_max + 1e-6)
            assert np.allclose(thr.B @ r.thrust, r.tau[:6], atol=1e-6)
        n_active += bool(r.active)
        if _feasible(R.a, R.l, thr, dyn.tau_m_max, act):
            n_feas += 1
            assert np.max(slack_n) < 1e-7, (k, slack_n, r.status)  # normalised rows
            assert r.status is ControlStatus.OK and r.qp_status == "solved"
    assert n_active > 10 and n_feas > 50, (n_active, n_feas)


def test_rows_satisfied_and_zero_slack_when_feasible_unconstrained():
    _run_random(act=False)


def test_rows_satisfied_and_zero_slack_when_feasible_with_actuator_limits():
    _run_random(act=True)


def test_infeasible_instance_is_flagged_not_raised():
    """Energy row at zeta = 0 with a moving reference (derivation note D12): 0 >= l > 0 cannot hold."""
    sc = _scenario()
    model = StubModel()
    # force error close to the upper bound and reference moving fast: b_k small, b_k_dot < 0
    moving = SimpleNamespace(
        at=lambda t: (1.0, 0.0, np.zeros(2), np.array([5.0, 0.0]), np.eye(3), np.zeros(3))
    )
    dyn = _dyn(sc, model, moving, thrusters=_thrusters(), actuator_limits=True)
    q = np.zeros(11)
    q[6] = 1
    zeta = np.zeros(10)
    r = dyn.step(0.0, q, zeta, _lam(1.0), *_kin(np.zeros(10), np.zeros(10)))
    # rows: a_d = -zeta = 0 -> row is 0 >= l_d; construct a state where l_d > 0
    R = dyn.rows(0.0, zeta, _lam(1.0), *_kin(np.zeros(10), np.zeros(10)), model.terms(q, zeta, None))
    assert R.l[1] <= 0 or r.slack[1] > 0
    # force a clearly infeasible energy row: error beyond the bound -> b_d < 0 with zero authority
    r2 = dyn.step(0.0, q, zeta, _lam(1.6), *_kin(np.zeros(10), np.zeros(10)))
    assert r2.slack[1] > 1e-3
    assert r2.status is ControlStatus.QP_RELAXED and r2.qp_status == "solved_with_slack"
    assert np.all(np.isfinite(r2.tau))


def test_nan_inputs_rejected():
    sc = _scenario()
    model = StubModel()
    dyn = _dyn(sc, model, thrusters=_thrusters(), actuator_limits=True)
    q = np.zeros(11)
    q[6] = 1
    ok = dyn.step(0.0, q, np.zeros(10), _lam(1.0), *_kin(np.zeros(10), np.zeros(10)))
    assert ok.ok
    for bad in ("q", "zeta", "lam", "zr"):
        qq, zz, ll, zr = q.copy(), np.zeros(10), _lam(1.0), np.zeros(10)
        {"q": qq, "zeta": zz, "lam": ll, "zr": zr}[bad][0] = np.nan
        r = dyn.step(0.01, qq, zz, ll, *_kin(zr, np.zeros(10)))
        assert not r.ok and r.status is ControlStatus.NONFINITE_INPUT
        assert np.all(np.isfinite(r.tau))
    # non-finite model terms -> fallback flagged
    model.c = np.full(10, np.inf)
    r = dyn.step(0.02, q, np.zeros(10), _lam(1.0), *_kin(np.zeros(10), np.zeros(10)))
    assert not r.ok and r.status is ControlStatus.QP_FAILED


def test_one_persistent_osqp_object():
    sc = _scenario()
    model = StubModel()
    dyn = _dyn(sc, model, thrusters=_thrusters(), actuator_limits=True)
    q = np.zeros(11)
    q[6] = 1
    for k in range(20):
        model.set_state()
        dyn.step(0.01 * k, q, RNG.normal(size=10) * 0.05, _lam(1.0), *_kin(np.zeros(10), np.zeros(10)))
    assert dyn.qp.n_setups == 1
