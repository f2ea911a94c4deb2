"""Thrusters, contact, sensor, current, parameter validation."""

import math

import numpy as np
import pytest

from uvms_model.contact import ContactModel
from uvms_model.current import ConstantCurrent, FunctionCurrent, paper_current
from uvms_model.model_params import load_model_params, perturbed_params_path
from uvms_model.sensor import FTSensor
from uvms_model.thrusters import ThrusterAllocation


# ---------------------------------------------------------------- thrusters
def test_allocation_matrix_geometry(params):
    """B columns = [d_i; r_i x d_i] (1e-12), rank 6."""
    ta = ThrusterAllocation(params)
    assert ta.B.shape == (6, 8)
    r, d = params.thrusters.positions_B, params.thrusters.directions_B
    for i in range(8):
        assert np.allclose(ta.B[:3, i], d[i], atol=1e-12)
        assert np.allclose(ta.B[3:, i], np.cross(r[i], d[i]), atol=1e-12)
    assert np.linalg.matrix_rank(ta.B) == 6
    # T5..T8 push up (-z_B): a pure heave-up command uses positive vertical thrust
    u, w, sat = ta.allocate([0, 0, -40.0, 0, 0, 0])
    assert not sat and np.all(u[4:] > 0)


def test_allocation_feasible_and_saturated(params):
    """Feasible wrench (from thrusts drawn inside the limits) reproduced to 1e-6 (1+|w|) with thrusts
    within limits; infeasible wrench flagged, thrusts clipped to limits, residual >= that of pinv-clip."""
    ta = ThrusterAllocation(params)
    rng = np.random.default_rng(20)
    for _ in range(50):
        u0 = rng.uniform(0.9 * ta.f_min, 0.9 * ta.f_max)
        w = ta.B @ u0
        u, wa, sat = ta.allocate(w)
        assert not sat
        assert np.all(u >= ta.f_min - 1e-9) and np.all(u <= ta.f_max + 1e-9)
        assert np.linalg.norm(wa - w) < 1e-6 * (1 + np.linalg.norm(w))
    w_bad = np.array([500.0, 0, 0, 0, 0, 0])  # far above 4 * 51.4 * 0.707 N
    u, wa, sat = ta.allocate(w_bad)
    assert sat
    assert np.all(u >= ta.f_min - 1e-9) and np.all(u <= ta.f_max + 1e-9)
    u_clip = np.clip(np.linalg.pinv(ta.B) @ w_bad, ta.f_min, ta.f_max)
    assert np.linalg.norm(wa - w_bad) <= np.linalg.norm(ta.B @ u_clip - w_bad) + 1e-9
    assert wa[0] > 100.0 and np.all(np.abs(wa[1:]) < 1e-6)  # best effort is still a pure surge


# ---------------------------------------------------------------- contact
@pytest.mark.parametrize("law,p", [("quadratic", 2.0), ("hertz", 1.5), ("linear", 1.0)])
def test_contact_laws_and_derivative(law, p):
    """Phi = k chi^p (1e-12 rel), 0 for chi < 0, Phi' vs central FD (h = 1e-7, rel tol 1e-6),
    inverse_force(Phi(chi)) = chi (1e-12)."""
    k = 300.0
    c = ContactModel([0.0, 0, 0], [1.0, 0, 0], law=law, k=k)
    for chi in [1e-3, 0.01, 0.05, 0.2]:
        assert math.isclose(c.force(chi), k * chi**p, rel_tol=1e-12)
        h = 1e-7
        fd = (c.force(chi + h) - c.force(chi - h)) / (2 * h)
        assert math.isclose(c.dforce(chi), fd, rel_tol=1e-6)
        assert math.isclose(c.inverse_force(c.force(chi)), chi, rel_tol=1e-12)
    assert c.force(-1e-3) == 0.0 and c.dforce(-1e-3) == 0.0
    assert np.all(c.wrench_I(np.array([-0.01, 0.3, 0.2])) == 0.0)


def test_contact_wrench_and_friction():
    """lambda_I = f n (no friction); with friction mu the tangential force is mu f v_t/|v_t| for
    |v_t| >> eps (1e-6 rel) and its norm never exceeds mu f."""
    n = np.array([1.0, 0, 0])
    c = ContactModel([1.0, 0, 0], n, k=300.0)
    p = np.array([1.05, 0.2, -0.1])
    lam = c.wrench_I(p, np.array([0.0, 0.1, 0.0]))
    assert np.allclose(lam, [300 * 0.05**2, 0, 0, 0, 0, 0], atol=1e-12)
    cf = ContactModel([1.0, 0, 0], n, k=300.0, friction=0.3, friction_eps=1e-4)
    lam = cf.wrench_I(p, np.array([0.02, 1.0, 0.0]))
    f = 300 * 0.05**2
    assert math.isclose(lam[0], f, rel_tol=1e-12)
    assert math.isclose(lam[1], 0.3 * f, rel_tol=1e-6)
    lam2 = cf.wrench_I(p, np.array([0.0, 1e-5, 0.0]))
    assert np.linalg.norm(lam2[1:3]) < 0.3 * f


def test_wrench_in_sensor():
    """Force rotated into {S}; torque = R^T (M + (p_e - p_S) x F): pressing along x_S through the tip
    with the sensor behind the tip on x_S gives zero torque; a lateral force gives lever * F."""
    R_IS = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])  # x_S = y_I
    p_S = np.array([0.0, 0.0, 0.0])
    p_e = p_S + 0.12 * R_IS[:, 0]
    lam = np.array([0.0, 2.0, 0.0, 0, 0, 0])  # along x_S
    w = ContactModel.wrench_in_sensor(lam, p_e, R_IS, p_S)
    assert np.allclose(w, [2.0, 0, 0, 0, 0, 0], atol=1e-12)
    lam = np.array([0.0, 0.0, 1.0, 0, 0, 0])  # along z_S
    w = ContactModel.wrench_in_sensor(lam, p_e, R_IS, p_S)
    # r = 0.12 x_S, F = z_S -> M = 0.12 (x_S x z_S) = -0.12 y_S
    assert np.allclose(w, [0, 0, 1.0, 0, -0.12, 0], atol=1e-12)


def test_contact_validation():
    with pytest.raises(ValueError, match="unit vector"):
        ContactModel([0, 0, 0], [1.0, 1.0, 0])
    with pytest.raises(ValueError, match="law"):
        ContactModel([0, 0, 0], [1.0, 0, 0], law="cubic")
    with pytest.raises(ValueError, match="stiffness"):
        ContactModel([0, 0, 0], [1.0, 0, 0], k=0.0)


# ---------------------------------------------------------------- sensor
def test_ft_sensor_noise_statistics():
    """Sample std over 20000 draws within 3 % of sigma (sigma_F = 0.05 N, sigma_M = 0.006 N m); bias mean
    within 5 sigma/sqrt(N); same seed -> identical output."""
    s = FTSensor(noise_ratio=0.05, force_scale=1.0, lever=0.12, bias=[0.1, 0, 0, 0, 0, 0.01])
    rng = np.random.default_rng(30)
    w = np.array([1.0, 0, 0, 0, 0, 0])
    X = np.array([s.measure(w, rng) for _ in range(20000)])
    sig = np.array([0.05] * 3 + [0.006] * 3)
    assert np.allclose(X.std(axis=0), sig, rtol=0.03)
    assert np.all(np.abs(X.mean(axis=0) - (w + s.bias)) < 5 * sig / np.sqrt(20000))
    a = s.measure(w, np.random.default_rng(5))
    b = s.measure(w, np.random.default_rng(5))
    assert np.array_equal(a, b)


# ---------------------------------------------------------------- current
def test_currents():
    """paper_current(t) = 0.1 sin(pi t/25) on x, y, z (1e-15)."""
    for t in [0.0, 3.0, 12.5, 40.0]:
        assert np.allclose(paper_current(t), 0.1 * np.sin(np.pi * t / 25) * np.ones(3), atol=1e-15)
    assert np.allclose(paper_current(12.5), [0.1, 0.1, 0.1])
    assert np.allclose(ConstantCurrent([0.1, 0, 0])(5.0), [0.1, 0, 0])
    assert np.allclose(FunctionCurrent(lambda t: [t, 0, 0])(2.0), [2.0, 0, 0])
    with pytest.raises(ValueError):
        FunctionCurrent(lambda t: [0.0, 0.0])(0.0)


# ---------------------------------------------------------------- parameters
def test_params_load_and_overrides(params):
    """Default file loads; overrides merge; perturbed plant differs from nominal as documented."""
    assert params.vehicle.mass == 13.5
    p2 = load_model_params(overrides={"vehicle": {"mass": 14.0}})
    assert p2.vehicle.mass == 14.0 and p2.vehicle.volume == params.vehicle.volume
    pt = load_model_params(perturbed_params_path())
    assert math.isclose(pt.vehicle.mass, 1.05 * params.vehicle.mass, rel_tol=1e-9)
    assert np.allclose(pt.vehicle.quadratic_damping, 1.2 * params.vehicle.quadratic_damping, rtol=1e-3)
    assert pt.net_buoyancy < 0.0 < params.net_buoyancy
    # CAD products converted: tensor I_xy = -P_xy  (link 2: P_xy = -74.836 kg mm^2)
    assert math.isclose(params.arm.bodies[2].inertia[0, 1], 74.836e-6, rel_tol=1e-12)


@pytest.mark.parametrize(
    "over,msg",
    [
        ({"vehicle": {"mass": -1.0}}, "vehicle.mass must be a positive"),
        ({"vehicle": {"volume": 0.0}}, "vehicle.volume must be a positive"),
        ({"vehicle": {"inertia_diag": [0.26, -0.23, 0.37]}}, "not positive definite"),
        ({"vehicle": {"inertia_diag": [0.1, 0.1, 0.5]}}, "triangle inequality"),
        ({"vehicle": {"added_mass": [-6.36, 7.12, 18.68, 0.189, 0.135, 0.222]}}, "added_mass must be >= 0"),
        ({"vehicle": {"r_g_B": [0.0, 0.0]}}, r"r_g_B: expected shape \(3,\)"),
        ({"thrusters": {"f_min": 10.0}}, "f_min < 0 < f_max"),
        ({"thrusters": {"directions_B": [[1.0, 1.0, 0.0]] * 8}}, "unit vectors"),
        ({"arm": {"mount_R_BA": [[1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]]}}, "not a rotation"),
        ({"environment": {"rho": 0.0}}, "environment.rho must be a positive"),
        ({"vehicle": {"no_such_key": 1.0}}, "does not exist"),
    ],
)
def test_params_validation_errors(over, msg):
    with pytest.raises(ValueError, match=msg):
        load_model_params(overrides=over)


def test_params_bad_link_inertia():
    """A link inertia that is not positive definite is rejected naming the body."""
    p = load_model_params()
    import yaml

    from uvms_model.model_params import default_params_path

    raw = yaml.safe_load(open(default_params_path()))
    raw["arm"]["bodies"][3]["inertia"] = [1e-6, 1e-6, 1e-6, 5e-6, 0, 0]
    from uvms_model.model_params import params_from_dict

    with pytest.raises(ValueError, match=r"arm.bodies\[3\]\(elbow\).inertia"):
        params_from_dict(raw)
    assert p is not None
