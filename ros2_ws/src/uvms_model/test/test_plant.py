"""Integrated plant: energy conservation, rest, initial contact, contact in the loop."""

import numpy as np
import pytest

from uvms_model.contact import ContactModel
from uvms_model.current import ConstantCurrent, paper_current
from uvms_model.initial import solve_initial_contact
from uvms_model.model import UVMSModel
from uvms_model.model_params import load_model_params
from uvms_model.plant import Plant


def _energy_run(model, method, T=5.0, dt=1e-3):
    rng = np.random.default_rng(40)
    q0 = model.neutral()
    q0[7:] = [0.3, 0.8, 0.6, 1.0]
    z0 = np.concatenate([rng.normal(scale=0.2, size=6), rng.normal(scale=0.4, size=4)])
    pl = Plant(model, contact=None, current=None, dt=dt, q0=q0, zeta0=z0, method=method)
    E0 = model.kinetic_energy(pl.q, pl.zeta)
    Es = []
    for _ in range(int(round(T / dt))):
        pl.step(np.zeros(10))
        Es.append(model.kinetic_energy(pl.q, pl.zeta))
    Es = np.array(Es)
    return E0, Es, pl


@pytest.fixture(scope="module")
def conservative_model():
    return UVMSModel(load_model_params(), added_mass=True, damping=False, restoring=False)


def test_energy_conserved_rk4(conservative_model):
    """Damping, gravity/buoyancy, current off: kinetic energy (incl. added mass) over 5 s at 1 kHz,
    max |E - E0| / E0 < 1e-9 for the RK4 integrator (measured 5e-13)."""
    E0, Es, _ = _energy_run(conservative_model, "rk4")
    assert E0 > 0.05
    assert np.max(np.abs(Es - E0)) / E0 < 1e-9


def test_energy_semi_implicit_euler(conservative_model):
    """Same run with the default one-evaluation semi-implicit Euler. It is NOT exactly energy conserving
    (explicit velocity-dependent Coriolis terms): measured secular growth ~ +1.1e-3 E0 per second
    (first order in dt). Bounds: max |E - E0| / E0 < 1e-2 over 5 s and the 1-s mean energy growth rate
    between the first and last second < 2e-3 E0 / s."""
    E0, Es, _ = _energy_run(conservative_model, "euler_si")
    rel = np.abs(Es - E0) / E0
    assert rel.max() < 1e-2
    rate = (Es[-1000:].mean() - Es[:1000].mean()) / E0 / 4.0
    assert abs(rate) < 2e-3


def test_energy_test_detects_dissipation():
    """Non-vacuity: with damping on, the same run loses > 5 % of its kinetic energy in 5 s."""
    m = UVMSModel(load_model_params(), damping=True, restoring=False)
    E0, Es, _ = _energy_run(m, "rk4")
    assert Es[-1] < 0.95 * E0


def test_neutral_vehicle_stays_at_rest():
    """Every body neutrally buoyant with COB = COG: g(q) = 0 (1e-12) and the plant at rest stays at rest
    over 2 s: |p| < 1e-9 m, |zeta| < 1e-9 (current off)."""
    p = load_model_params()
    import yaml

    from uvms_model.model_params import default_params_path, params_from_dict

    raw = yaml.safe_load(open(default_params_path()))
    raw["vehicle"]["r_b_B"] = raw["vehicle"]["r_g_B"]
    raw["vehicle"]["volume"] = raw["vehicle"]["mass"] / raw["environment"]["rho"]
    for b in raw["arm"]["bodies"]:
        b["cob"] = b["com"]
        b["volume"] = b["mass"] / raw["environment"]["rho"]
    pn = params_from_dict(raw)
    m = UVMSModel(pn)
    q0 = m.neutral()
    q0[7:] = p.tool.nominal_q_m
    assert np.max(np.abs(m.restoring_forces(q0))) < 1e-12
    pl = Plant(m, dt=1e-3, q0=q0)
    for _ in range(2000):
        pl.step(np.zeros(10))
    assert np.linalg.norm(pl.q[:3] - q0[:3]) < 1e-9
    assert np.linalg.norm(pl.zeta) < 1e-9
    # non-vacuity: the nominal (slightly positive, arm off-centre) UVMS does move
    pl2 = Plant(UVMSModel(p), dt=1e-3, q0=q0)
    for _ in range(2000):
        pl2.step(np.zeros(10))
    assert np.linalg.norm(pl2.zeta) > 1e-3


def test_vehicle_drifts_with_current():
    """Restoring off, constant current 0.1 m/s along x_I: after 40 s the vehicle velocity in {I}
    approaches the current (within 0.01 m/s), because drag acts on the relative velocity."""
    p = load_model_params()
    m = UVMSModel(p, restoring=False)
    pl = Plant(m, current=ConstantCurrent([0.1, 0.0, 0.0]), dt=2e-3)
    for _ in range(20000):
        pl.step(np.zeros(10))
    from uvms_model.rnea_oracle import quat_to_R

    v_I = quat_to_R(pl.q[3:7]) @ pl.zeta[:3]
    assert np.linalg.norm(v_I - [0.1, 0.0, 0.0]) < 0.01
    assert pl.q[0] > 2.0  # it really travelled (~0.1 m/s * 40 s minus the spin-up)


def test_initial_contact(params, model):
    """Paper scenario: wall normal x_I, k = 300 N/m^2, f0 = 0.45 N, R_d = I: tool tip force 0.45 N
    (1e-9 rel), R_IE = I (1e-9), vehicle level (R_IB = I since R_BE = I at the nominal posture)."""
    contact = ContactModel([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], law="quadratic", k=300.0)
    q0 = solve_initial_contact(model, contact, 0.45, np.eye(3), None)
    p, R = model.forward_kinematics(q0)
    f = contact.force(contact.deformation(p))
    assert abs(f - 0.45) < 1e-9 * 0.45
    assert np.allclose(R, np.eye(3), atol=1e-9)
    assert np.allclose(q0[3:7], [0, 0, 0, 1], atol=1e-9)
    # a tilted desired orientation is also reached exactly
    Rd = np.array([[np.cos(0.2), -np.sin(0.2), 0], [np.sin(0.2), np.cos(0.2), 0], [0, 0, 1]])
    q1 = solve_initial_contact(model, contact, 1.0, Rd, q0)
    p1, R1 = model.forward_kinematics(q1)
    assert np.allclose(R1, Rd, atol=1e-9) and abs(contact.force(contact.deformation(p1)) - 1.0) < 1e-9
    pl = Plant(model, contact=contact, current=paper_current, dt=1e-3, q0=q0)
    assert abs(pl.f - 0.45) < 1e-9
    assert np.allclose(pl.lambda_I, [0.45, 0, 0, 0, 0, 0], atol=1e-9)
    # sensor frame aligned with {E} = {I} and on the tool axis: reads [f, 0, 0, 0, 0, 0]
    from uvms_model.sensor import true_wrench_in_sensor

    assert np.allclose(
        true_wrench_in_sensor(model, contact, pl.q, pl.lambda_I), [0.45, 0, 0, 0, 0, 0], atol=1e-9
    )


def test_contact_in_the_loop_pushes_back(params, model):
    """tau = g(q0) and the tool pressing the wall with 1 N: after 20 ms the contact wrench
    (eq. (7): +J^T lambda)
    has pushed the tip out of the wall (n . v_e < -1e-4 m/s) and f < 1 N."""
    contact = ContactModel([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], law="quadratic", k=300.0)
    q0 = solve_initial_contact(model, contact, 1.0, np.eye(3), None)
    pl = Plant(model, contact=contact, dt=1e-3, q0=q0)
    g0 = model.restoring_forces(q0)
    for _ in range(20):
        pl.step(g0)  # cancel initial restoring forces (ZOH), contact force remains unbalanced
    v_e = model.jacobian(pl.q) @ pl.zeta
    assert v_e[0] < -1e-4  # tool tip moving out of the wall
    assert pl.f < 1.0
    # non-vacuity: without the contact model the tip does not move out (same tau)
    pl2 = Plant(model, contact=None, dt=1e-3, q0=q0)
    for _ in range(20):
        pl2.step(g0)
    assert abs((model.jacobian(pl2.q) @ pl2.zeta)[0]) < 1e-6


def test_plant_private_data(params, model):
    """The plant forks the model: using the caller's model in between steps (as a controller would)
    does not change the trajectory (bitwise identical to an undisturbed run)."""
    contact = ContactModel([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], k=300.0)
    q0 = solve_initial_contact(model, contact, 0.45, np.eye(3), None)
    tau = model.restoring_forces(q0)
    a = Plant(model, contact=contact, current=paper_current, q0=q0)
    b = Plant(model, contact=contact, current=paper_current, q0=q0)
    rng = np.random.default_rng(9)
    for _ in range(50):
        a.step(tau)
        model.terms(rng.normal(size=11) * 0 + model.neutral(), rng.normal(size=10), None)
        b.step(tau)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.zeta, b.zeta)


def test_semi_implicit_close_to_rk4(params, model):
    """Paper contact scenario (f0 = 0.45 N, paper current) under an inertia-scaled joint/vehicle PD at 1 kHz
    ZOH (omega = 5 rad/s on diag(M)), 3 s; the soft gains let the arm swing ~0.67 m, so this is a large-motion
    check. Semi-implicit Euler vs RK4 at the same dt and ZOH: force within 2e-3 N, tip within 3e-3 m
    (measured 4.3e-4 N / 8.8e-4 m; vs an RK4 dt = 1e-4 reference: euler_si 1.7e-3 m, RK4 dt = 1e-3 2.6e-3 m,
    i.e. the ZOH of the controller dominates). See README for the uncontrolled (free-joint) case."""
    contact = ContactModel([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], k=300.0)
    q0 = solve_initial_contact(model, contact, 0.45, np.eye(3), None)
    g0 = model.restoring_forces(q0)
    Md = np.diag(model.mass_matrix(q0))
    w = 5.0
    a = Plant(model, contact=contact, current=paper_current, q0=q0, method="euler_si")
    b = Plant(model, contact=contact, current=paper_current, q0=q0, method="rk4")
    df, dp = 0.0, 0.0
    for _ in range(3000):
        for pl in (a, b):
            tau = g0 - 2 * w * Md * pl.zeta
            tau[6:] -= w * w * Md[6:] * (pl.q[7:] - q0[7:])
            pl.step(tau)
        df = max(df, abs(a.f - b.f))
        dp = max(dp, np.linalg.norm(a.p_e_I - b.p_e_I))
    assert df < 2e-3 and dp < 3e-3
    assert b.f < 0.3  # non-vacuous: the force really evolved from 0.45 N


def test_spatial_momentum_conserved(conservative_model):
    """Free system (damping, restoring, current off): the total spatial momentum in {I} is conserved.
    h_B = (M zeta)[:6] is the system momentum in {B} about o_B (added mass included); P_I = R_IB h_lin,
    L_I = R_IB h_ang + p_IB x P_I. RK4, 5 s at 1 kHz: drift < 1e-6 relative. This checks the sign and
    form of the added-mass Coriolis term (energy alone cannot: any skew term conserves energy)."""
    from uvms_model.rnea_oracle import quat_to_R

    m = conservative_model

    def mom(pl):
        h = (m.mass_matrix(pl.q) @ pl.zeta)[:6]
        R = quat_to_R(pl.q[3:7])
        P = R @ h[:3]
        return np.concatenate([P, R @ h[3:] + np.cross(pl.q[:3], P)])

    rng = np.random.default_rng(41)
    q0 = m.neutral()
    q0[:3] = [0.3, -0.2, 0.1]
    q0[7:] = [0.3, 0.8, 0.6, 1.0]
    z0 = np.concatenate([rng.normal(scale=0.2, size=6), rng.normal(scale=0.4, size=4)])
    pl = Plant(m, dt=1e-3, q0=q0, zeta0=z0, method="rk4")
    h0 = mom(pl)
    for _ in range(5000):
        pl.step(np.zeros(10))
    assert np.linalg.norm(mom(pl) - h0) < 1e-6 * np.linalg.norm(h0)
    assert np.linalg.norm(pl.q[:3] - q0[:3]) > 0.05  # it really moved


def test_momentum_check_detects_wrong_added_mass_coriolis(conservative_model):
    """Non-vacuity of the momentum test: flipping the sign of C_A breaks conservation (> 1e-4 relative)."""
    from uvms_model.rnea_oracle import quat_to_R

    m = conservative_model.fork()
    orig = m._added_mass_coriolis
    m._added_mass_coriolis = lambda nu: -orig(nu)

    def mom(pl):
        h = (m.mass_matrix(pl.q) @ pl.zeta)[:6]
        R = quat_to_R(pl.q[3:7])
        P = R @ h[:3]
        return np.concatenate([P, R @ h[3:] + np.cross(pl.q[:3], P)])

    rng = np.random.default_rng(41)
    q0 = m.neutral()
    q0[7:] = [0.3, 0.8, 0.6, 1.0]
    z0 = np.concatenate([rng.normal(scale=0.2, size=6), rng.normal(scale=0.4, size=4)])
    pl = Plant(m, dt=1e-3, q0=q0, zeta0=z0, method="rk4")
    pl.model._added_mass_coriolis = m._added_mass_coriolis
    h0 = mom(pl)
    for _ in range(2000):
        pl.step(np.zeros(10))
    assert np.linalg.norm(mom(pl) - h0) > 1e-4 * np.linalg.norm(h0)
