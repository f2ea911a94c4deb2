"""Added mass on the relative acceleration (Fossen 2011 relative-velocity form) in a time-varying current:
M_RB nu_dot + M_A nu_r_dot + ... with nu_c_dot = [R_IB^T a_c - omega_B x (R_IB^T v_c); 0] for the vehicle and
-m_a,k (a_cob - a_c) for the isotropic link added masses (model.current_inertia_force, README "Current")."""

import math

import numpy as np
import yaml
from uvms_model_testutil import random_config, random_velocity

from uvms_model.contact import ContactModel
from uvms_model.current import ConstantCurrent, FunctionCurrent, SinusoidalCurrent
from uvms_model.initial import solve_initial_contact
from uvms_model.model import UVMSModel
from uvms_model.model_params import default_params_path, params_from_dict
from uvms_model.plant import Plant
from uvms_model.rnea_oracle import RigidBodyOracle, quat_to_R


def _neutral_raw(link_drag=True, link_added_mass=True, quadratic_damping=True):
    """Parameter dict of a neutrally buoyant UVMS with COB = COG on every body (g(q) = 0)."""
    raw = yaml.safe_load(open(default_params_path()))
    raw["vehicle"]["r_b_B"] = raw["vehicle"]["r_g_B"]
    raw["vehicle"]["volume"] = raw["vehicle"]["mass"] / raw["environment"]["rho"]
    for b in raw["arm"]["bodies"]:
        b["cob"] = b["com"]
        b["volume"] = b["mass"] / raw["environment"]["rho"]
        if not link_drag:
            b["drag_cd"] = [0.0, 0.0, 0.0]
    if not link_added_mass:
        raw["arm"]["link_added_mass_coeff"] = 0.0
    if not quadratic_damping:
        raw["vehicle"]["quadratic_damping"] = [0.0] * 6
    return raw


class _Ramp:
    """v_c(t) = v0 + a (t - t0) e_x of {I}, exact acceleration a e_x."""

    def __init__(self, v0, a, t0):
        self.v0, self.a, self.t0 = v0, a, t0

    def __call__(self, t):
        return np.array([self.v0 + self.a * (t - self.t0), 0.0, 0.0])

    def acceleration(self, t):
        return np.array([self.a, 0.0, 0.0])


class _NoAccel:
    """The same current velocity, acceleration forced to zero (the term 'dropped')."""

    def __init__(self, cur):
        self.cur = cur

    def __call__(self, t):
        return self.cur(t)

    def acceleration(self, t):
        return np.zeros(3)


def _exp_oracle(q, dz):
    """q (+) dz by the exponential map of a constant body twist (numpy, independent of Pinocchio)."""
    import pinocchio as pin

    v, w = dz[:3], dz[3:6]
    th = np.linalg.norm(w)
    S = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-12:
        Rexp, V = np.eye(3) + S, np.eye(3) + 0.5 * S
    else:
        Rexp = np.eye(3) + np.sin(th) / th * S + (1 - np.cos(th)) / th**2 * S @ S
        V = np.eye(3) + (1 - np.cos(th)) / th**2 * S + (th - np.sin(th)) / th**3 * S @ S
    R0 = quat_to_R(q[3:7])
    qn = q.copy()
    qn[:3] = q[:3] + R0 @ (V @ v)
    qn[3:7] = pin.Quaternion(R0 @ Rexp).coeffs()
    qn[7:] = q[7:] + dz[6:]
    return qn


def test_current_inertia_force_matches_independent_computation(params, model):
    """tau_c = [M_A,lin (R^T a_c - omega x R^T v_c); 0; 0] + sum_k J_cob,k^T m_a,k a_c against numpy: R from
    the quaternion (rnea_oracle.quat_to_R), m_a,k = ca rho V_k from the parameters, and J_cob,k^T a_c as
    central differences (h = 1e-6) of a_c . p_cob,k(q (+) h e_j) with the numpy oracle's kinematics.
    30 random states, 1e-9 abs. Consistency: forward_dynamics(..., a_current_I) satisfies
    M zeta_dot + c + d + g + J^T lambda = tau with terms(..., a_current_I) (residual < 1e-9)."""
    oracle = RigidBodyOracle(params)
    rng = np.random.default_rng(21)
    ca, rho = params.arm.link_added_mass_coeff, params.environment.rho
    ma = [ca * rho * params.arm.bodies[k].volume for k in range(1, 5)]
    h = 1e-6

    def a_dot_cobs(qq, ac):
        poses = oracle.poses(qq)
        return sum(
            ma[k - 1] * ac @ (poses[k][1] + poses[k][0] @ params.arm.bodies[k].cob) for k in range(1, 5)
        )

    for i in range(30):
        q, z = random_config(rng), random_velocity(rng, 0.5)
        vc, ac = rng.normal(scale=0.2, size=3), rng.normal(scale=0.1, size=3)
        R = quat_to_R(q[3:7])
        ref = np.zeros(10)
        ref[:3] = params.vehicle.added_mass[:3] * (R.T @ ac - np.cross(z[3:6], R.T @ vc))
        for j in range(10):
            e = np.zeros(10)
            e[j] = h
            ref[j] += (a_dot_cobs(_exp_oracle(q, e), ac) - a_dot_cobs(_exp_oracle(q, -e), ac)) / (2 * h)
        tc = model.current_inertia_force(q, z, vc, ac)
        assert np.allclose(tc, ref, atol=1e-9, rtol=0)
        assert np.max(np.abs(tc[6:])) > 1e-4  # the link part is really present
        if i < 10:
            tau, lam = rng.normal(size=10), rng.normal(size=6)
            zd = model.forward_dynamics(q, z, tau, lam, vc, a_current_I=ac)
            t = model.terms(q, z, vc, a_current_I=ac)
            assert np.max(np.abs(t.M @ zd + t.c + t.d + t.g + t.J.T @ lam - tau)) < 1e-9
            # and the term is really in there: without it the residual is tau_c
            t0 = model.terms(q, z, vc)
            assert np.allclose(t0.c - t.c, tc, atol=1e-12, rtol=0)


def test_accelerating_current_first_instant(params):
    """(a) Neutrally buoyant UVMS (COB = COG everywhere, link drag and link added mass off so the arm is
    inert), level, at rest, arm at the nominal posture, in a current accelerating uniformly along x_I:
    v_c = 0.1 m/s + 0.05 m/s^2 (t - t0). At the first instant the generalized force is
    F = [M_A[0,0] a_x + (X_u + X_u|u| v_c) v_c; 0 ...] (added mass on the relative acceleration plus the
    vehicle drag on nu_r = -v_c; C_A(nu_r) nu_r = 0 for nu_r along x_B). zeta_dot from one euler_si step
    (zeta_1 / dt) equals M^-1 F with M = numpy-oracle M_RB + diag(M_A) to 1e-10 rel; without the term
    (acceleration forced to 0) it differs by M^-1 [M_A[0,0] a_x; 0] (checked > 1e-3 m/s^2)."""
    pn = params_from_dict(_neutral_raw(link_drag=False, link_added_mass=False))
    m = UVMSModel(pn)
    q0 = m.neutral()
    q0[7:] = pn.tool.nominal_q_m
    assert np.max(np.abs(m.restoring_forces(q0))) < 1e-12
    t0, v0, ax, dt = 3.0, 0.1, 0.05, 1e-3
    cur = _Ramp(v0, ax, t0)
    pl = Plant(m, current=cur, dt=dt, q0=q0, t0=t0)
    pl.step(np.zeros(10))
    zd = pl.zeta / dt
    v = pn.vehicle
    F = np.zeros(10)
    F[0] = v.added_mass[0] * ax + (v.linear_damping[0] + v.quadratic_damping[0] * v0) * v0
    M = RigidBodyOracle(pn, link_added_mass=False).mass_matrix(q0)
    M[np.arange(6), np.arange(6)] += v.added_mass
    zd_ref = np.linalg.solve(M, F)
    assert np.allclose(zd, zd_ref, rtol=1e-10, atol=1e-13)
    pl0 = Plant(m, current=_NoAccel(cur), dt=dt, q0=q0, t0=t0)
    pl0.step(np.zeros(10))
    F0 = F.copy()
    F0[0] -= v.added_mass[0] * ax
    assert np.allclose(pl0.zeta / dt, np.linalg.solve(M, F0), rtol=1e-10, atol=1e-13)
    assert abs(zd[0] - pl0.zeta[0] / dt) > 1e-3


def _old_euler_si(model, contact, current, q0, tau, n, dt=1e-3):
    """The plant step as it was before the current-inertia term and the contact time (reference)."""
    m = model.fork()
    q = np.array(q0, dtype=float)
    q[3:7] /= np.linalg.norm(q[3:7])
    zeta, t = np.zeros(10), 0.0
    p, _, J = m.kinematics(q)
    lam = contact.wrench_I(p, J @ zeta) if contact is not None else None
    for _ in range(n):
        tau_eff = tau - m.hydro_restoring(q, zeta, current(t))
        if lam is not None and (lam[0] != 0.0 or lam[1] != 0.0 or lam[2] != 0.0):
            tau_eff -= J.T @ lam
        zeta = zeta + dt * m.aba(q, zeta, tau_eff)
        q = m.integrate_configuration(q, zeta, dt)
        t += dt
        p, _, J = m.kinematics(q)
        lam = contact.wrench_I(p, J @ zeta) if contact is not None else None
    return q, zeta, lam


def test_term_vanishes_for_steady_or_absent_current(params, model):
    """(b) ConstantCurrent: acceleration exactly 0, so the plant sees exactly what a FunctionCurrent of the
    same constant gives (its central difference is exactly 0): bitwise equal trajectories (rk4, 300
    steps, vehicle turning). No current: the plant is bitwise equal to the former plant step (reference
    loop above) in the paper contact scenario (500 steps). Steady current and a non-rotating vehicle
    (omega_B = 0): forward_dynamics with a_current_I = 0 is bitwise equal to the former model (no
    a_current_I). With omega_B != 0 a steady current still has nu_c_dot = -omega_B x R^T v_c (the
    body-frame current turns with the vehicle): M (difference) = [M_A,lin (-omega x R^T v_c); 0] (1e-9;
    zeta_dot reaches 1e4 on the light wrist DOF), so for a constant current the plant is NOT
    bit-identical to before once the vehicle turns."""
    vc = np.array([0.1, -0.05, 0.02])
    c = ConstantCurrent(vc)
    assert np.array_equal(c.acceleration(1.0), np.zeros(3))
    q0 = model.neutral()
    q0[7:] = [0.3, 0.8, 0.6, 1.0]
    z0 = np.concatenate([np.zeros(3), [0.2, -0.1, 0.3], [0.4, -0.3, 0.2, 0.5]])
    a = Plant(model, current=c, q0=q0, zeta0=z0, method="rk4")
    b = Plant(model, current=FunctionCurrent(lambda t: vc), q0=q0, zeta0=z0, method="rk4")
    for _ in range(300):
        a.step(np.zeros(10))
        b.step(np.zeros(10))
    assert np.array_equal(a.q, b.q) and np.array_equal(a.zeta, b.zeta)
    # no current: bitwise equal to the former plant (contact without schedule, paper scenario)
    contact = ContactModel([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], k=300.0)
    qc = solve_initial_contact(model, contact, 0.45, np.eye(3), None)
    tau = model.restoring_forces(qc) + np.array([0.3, 0, 0.1, 0, 0.02, 0, 0.01, 0, 0, 0])
    pl = Plant(model, contact=contact, current=None, q0=qc)
    for _ in range(500):
        pl.step(tau)
    q_old, z_old, lam_old = _old_euler_si(model, contact, lambda t: np.zeros(3), qc, tau, 500)
    assert np.array_equal(pl.q, q_old) and np.array_equal(pl.zeta, z_old)
    assert np.array_equal(pl.lambda_I, lam_old)
    assert np.linalg.norm(pl.zeta[3:6]) > 1e-3  # the vehicle did turn
    # steady current, omega_B = 0: bitwise the former model; omega_B != 0: the transport term only
    rng = np.random.default_rng(22)
    for _ in range(10):
        q, z = random_config(rng), random_velocity(rng, 0.5)
        tau, lam = rng.normal(size=10), rng.normal(size=6)
        z[3:6] = 0.0
        old = model.forward_dynamics(q, z, tau, lam, vc)
        assert np.array_equal(model.forward_dynamics(q, z, tau, lam, vc, a_current_I=np.zeros(3)), old)
        z[3:6] = rng.normal(scale=0.5, size=3)
        old = model.forward_dynamics(q, z, tau, lam, vc)
        new = model.forward_dynamics(q, z, tau, lam, vc, a_current_I=np.zeros(3))
        R = quat_to_R(q[3:7])
        F = np.zeros(10)
        F[:3] = params.vehicle.added_mass[:3] * -np.cross(z[3:6], R.T @ vc)
        assert np.allclose(model.mass_matrix(q) @ (new - old), F, atol=1e-9, rtol=0)


def _carried_along(model, current, T, dt=1e-3, w=20.0):
    """Run the plant from rest in `current`, holding attitude and arm posture by an inertia-scaled PD
    (omega = w rad/s on diag(M); no force on surge); return times and the surge velocity in {I}."""
    q0 = model.neutral()
    q0[7:] = model.params.tool.nominal_q_m
    Md = np.diag(model.mass_matrix(q0))
    pl = Plant(model, current=current, dt=dt, q0=q0)
    n = int(round(T / dt))
    ts, u = np.empty(n), np.empty(n)
    for i in range(n):
        z = pl.zeta
        tau = -2.0 * w * Md * z
        tau[0] = 0.0
        tau[3:6] -= w * w * Md[3:6] * 2.0 * pl.q[3:6]  # small-angle attitude error 2 quat_vec
        tau[6:] -= w * w * Md[6:] * (pl.q[7:] - q0[7:])
        pl.step(tau)
        ts[i] = pl.t
        u[i] = (quat_to_R(pl.q[3:7]) @ pl.zeta[:3])[0]
    return ts, u


def _surge_ode(m_tot, m_a, d, A, om, t):
    """u(t) of m_tot u' + d (u - v_c) = m_a v_c', v_c = A sin(om t), u(0) = 0 (exact)."""
    # steady state P sin + Q cos: d P - m_tot om Q = d A ; m_tot om P + d Q = m_a om A
    Mx = np.array([[d, -m_tot * om], [m_tot * om, d]])
    P, Q = np.linalg.solve(Mx, [d * A, m_a * om * A])
    return P * np.sin(om * t) + Q * np.cos(om * t) - Q * np.exp(-d * t / m_tot)


def test_carried_along_by_oscillating_current(params):
    """(c) Neutrally buoyant UVMS (COB = COG), linear damping only (vehicle quadratic damping and link
    drag off), link added mass on, attitude and arm posture held by a stiff inertia-scaled PD that exerts
    no surge force. In v_c = 0.1 sin(2 t) m/s along x_I the surge velocity in {I} follows the linear ODE
        m_tot u' + X_u (u - v_c) = m_a v_c',   m_tot = m_RB + m_a,  m_a = M_A[0,0] + sum_k ca rho V_k
    (everything from the parameters; exact solution from rest) within 1e-3 m/s over 8 s (measured
    5e-5). Dropping the term (same current, acceleration forced to 0) the response is the ODE with
    m_a v_c' = 0 instead: amplitude 0.030 instead of 0.043 m/s, phase lag 72 instead of 27 deg; the run
    then misses the prediction by > 0.02 m/s (measured 0.033, 20 x the tolerance) and matches the
    no-term ODE instead (measured 3e-5)."""
    pn = params_from_dict(_neutral_raw(link_drag=False, quadratic_damping=False))
    m = UVMSModel(pn)
    A, om, T = 0.1, 2.0, 8.0
    cur = SinusoidalCurrent([A, 0.0, 0.0], om)
    ca, rho = pn.arm.link_added_mass_coeff, pn.environment.rho
    m_link_a = sum(ca * rho * pn.arm.bodies[k].volume for k in range(1, 5))
    m_a = pn.vehicle.added_mass[0] + m_link_a
    m_tot = pn.vehicle.mass + sum(b.mass for b in pn.arm.bodies) + m_a
    d = pn.vehicle.linear_damping[0]
    ts, u = _carried_along(m, cur, T)
    pred = _surge_ode(m_tot, m_a, d, A, om, ts)
    pred0 = _surge_ode(m_tot, 0.0, d, A, om, ts)
    assert np.max(np.abs(pred - pred0)) > 0.02
    assert np.max(np.abs(u - pred)) < 1e-3
    _, u0 = _carried_along(m, _NoAccel(cur), T)
    assert np.max(np.abs(u0 - pred)) > 0.02
    assert np.max(np.abs(u0 - pred0)) < 1e-3
    assert math.isclose(np.max(np.abs(pred[ts > 5.0])), 0.043, abs_tol=1e-3)


class _SpyCurrent(SinusoidalCurrent):
    def __init__(self):
        super().__init__([0.1, 0.05, -0.02], 0.5)
        self.tv, self.ta = [], []

    def __call__(self, t):
        self.tv.append(t)
        return super().__call__(t)

    def acceleration(self, t):
        self.ta.append(t)
        return super().acceleration(t)


class _SpyContact(ContactModel):
    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.tw = []

    def wrench_and_force(self, p_e_I, v_e_I=None, t=None):  # wrench_I goes through it too
        self.tw.append(t)
        return super().wrench_and_force(p_e_I, v_e_I, t)


def test_plant_evaluates_current_and_contact_at_stage_times(model):
    """Every dynamics evaluation gets v_c, a_c and the contact stiffness at the same time: euler_si at t_k
    (contact re-evaluated at t_k+1 for the next step), rk4 at t_k, t_k + dt/2 (twice), t_k + dt."""
    contact = _SpyContact([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], k=300.0)
    q0 = solve_initial_contact(model, contact, 0.45, np.eye(3), None)
    tau = model.restoring_forces(q0)
    dt, t0 = 1e-3, 2.0
    for method, tv, tw in [
        ("euler_si", [t0], [t0, t0 + dt]),
        (
            "rk4",
            [t0, t0 + 0.5 * dt, t0 + 0.5 * dt, t0 + dt],
            [t0, t0 + 0.5 * dt, t0 + 0.5 * dt, t0 + dt, t0 + dt],
        ),
    ]:
        cur = _SpyCurrent()
        contact.tw = []
        pl = Plant(model, contact=contact, current=cur, dt=dt, q0=q0, t0=t0, method=method)
        pl.step(tau)
        assert cur.tv == tv and cur.ta == tv and contact.tw == tw


def test_plant_in_sea_current_reproducible(model):
    """A plant in a SeaCurrent with gusts (rk4, 1 s): two plants, each with its own SeaCurrent of the same
    seed, and a third sharing one SeaCurrent instance with a plant queried at other times (a 7 ms step)
    give bitwise identical trajectories; the gusts really move the vehicle (vs the gust-free current)."""
    from uvms_model.current import SeaCurrent

    kw = dict(amplitude=0.05, omega=0.4, bias=[0.05, 0.0, 0.0], gust_std=[0.05, 0.05, 0.02], gust_tau=0.5)
    shared = SeaCurrent(**kw, gust_seed=3)
    other = Plant(model, current=shared, dt=7e-3, method="rk4")
    runs = []
    for cur in (SeaCurrent(**kw, gust_seed=3), shared, SeaCurrent(**kw, gust_seed=3)):
        pl = Plant(model, current=cur, method="rk4")
        for i in range(1000):
            pl.step(np.zeros(10))
            if cur is shared and i % 3 == 0:
                other.step(np.zeros(10))
        runs.append((pl.q.copy(), pl.zeta.copy()))
    for q, z in runs[1:]:
        assert np.array_equal(q, runs[0][0]) and np.array_equal(z, runs[0][1])
    calm = Plant(model, current=SeaCurrent(**{**kw, "gust_std": 0.0}), method="rk4")
    for _ in range(1000):
        calm.step(np.zeros(10))
    assert np.linalg.norm(calm.zeta[:3] - runs[0][1][:3]) > 1e-3
