"""A wall whose true stiffness changes during the run: ContactModel(k_schedule=((t_1, k_1), ...))."""

import math

import numpy as np
import pytest

from uvms_model.contact import ContactModel
from uvms_model.initial import solve_initial_contact
from uvms_model.plant import Plant

SCHED = [(1.0, 600.0), (2.0, 150.0)]


@pytest.mark.parametrize("law", ["quadratic", "hertz", "linear"])
def test_stiffness_schedule_jumps_by_the_ratio(law):
    """stiffness(t): base k before t_1 and for t=None, k_i from t_i on (at t_i exactly). At equal
    deformation force, dforce and the wrench (with friction) jump at t_i by k_i / k_{i-1} (1e-12 rel);
    inverse_force at t inverts force at t."""
    c = ContactModel([0.0, 0, 0], [1.0, 0, 0], law=law, k=300.0, friction=0.3, k_schedule=SCHED)
    for t, k in [(None, 300.0), (-5.0, 300.0), (0.999999, 300.0), (1.0, 600.0), (1.5, 600.0)]:
        assert c.stiffness(t) == k
    for t, k in [(2.0, 150.0), (1e9, 150.0)]:
        assert c.stiffness(t) == k
    eps = 1e-9
    for chi in (1e-3, 0.02, 0.1):
        for ti, ratio in [(1.0, 2.0), (2.0, 0.25)]:
            assert math.isclose(c.force(chi, ti) / c.force(chi, ti - eps), ratio, rel_tol=1e-12)
            assert math.isclose(c.dforce(chi, ti) / c.dforce(chi, ti - eps), ratio, rel_tol=1e-12)
            p, v = np.array([chi, 0.1, 0.0]), np.array([0.0, 0.2, 0.0])
            w1, w0 = c.wrench_I(p, v, ti), c.wrench_I(p, v, ti - eps)
            assert np.allclose(w1, ratio * w0, rtol=1e-12, atol=0)
            assert w0[0] > 0 and abs(w0[1]) > 0
            assert math.isclose(c.inverse_force(c.force(chi, ti), ti), chi, rel_tol=1e-12)
        assert c.force(chi) == c.force(chi, 0.5)  # base k before the first time and with t=None
        assert c.force(-chi, 1.5) == 0.0 and c.dforce(-chi, 1.5) == 0.0


def test_no_schedule_is_bit_identical(model):
    """Without a schedule the time argument changes nothing (force/dforce/wrench equal for any t), and a
    plant in contact with a schedule whose stiffnesses all equal the base k runs bitwise like the plant
    without one (rk4 and euler_si, 200 steps, paper contact scenario with paper current); the former
    plant (no time argument at all) is compared bitwise in test_current_inertia (no-current case)."""
    c = ContactModel([0.0, 0, 0], [1.0, 0, 0], k=300.0, friction=0.2)
    assert c.k_schedule == () and c.stiffness(3.0) == 300.0
    for chi in (1e-3, 0.05):
        for t in (0.0, 7.0, None):
            assert c.force(chi, t) == c.force(chi) and c.dforce(chi, t) == c.dforce(chi)
            p, v = np.array([chi, 0.1, 0.0]), np.array([0.0, 0.2, 0.0])
            assert np.array_equal(c.wrench_I(p, v, t), c.wrench_I(p, v))
    from uvms_model.current import paper_current

    plain = ContactModel([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], k=300.0)
    same = ContactModel([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], k=300.0, k_schedule=[(0.05, 300.0), (0.1, 300.0)])
    q0 = solve_initial_contact(model, plain, 0.45, np.eye(3), None)
    tau = model.restoring_forces(q0)
    for method in ("euler_si", "rk4"):
        a = Plant(model, contact=plain, current=paper_current, q0=q0, method=method)
        b = Plant(model, contact=same, current=paper_current, q0=q0, method=method)
        for _ in range(200):
            a.step(tau)
            b.step(tau)
        assert np.array_equal(a.q, b.q) and np.array_equal(a.zeta, b.zeta) and a.f == b.f


def test_plant_feels_the_stiffness_change(model):
    """Paper contact (f0 = 0.45 N, tau = g(q0)); the wall doubles its stiffness at t = 0.0195 s (between
    steps 19 and 20 of 1 ms). The plant's f after step 20 equals 600 chi^2 at its own tip (1e-12 rel) and
    is 2.0 x the force of step 19 within 2 % (measured 1.999: chi moves little in 1 ms); the harder wall
    pushes the tip out faster: after 40 steps n . v_e is more negative than without the change, and f
    differs by > 10 %. hold() re-evaluates the contact wrench at the new time."""
    base = ContactModel([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], k=300.0)
    hard = ContactModel([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], k=300.0, k_schedule=[(0.0195, 600.0)])
    q0 = solve_initial_contact(model, base, 0.45, np.eye(3), None)
    tau = model.restoring_forces(q0)
    a = Plant(model, contact=hard, q0=q0)
    b = Plant(model, contact=base, q0=q0)
    fs = []
    for _ in range(40):
        a.step(tau)
        b.step(tau)
        fs.append(a.f)
    a2 = Plant(model, contact=hard, q0=q0)
    for i in range(20):
        a2.step(tau)
        if i == 18:
            f19 = a2.f
    chi20 = hard.deformation(a2.p_e_I)
    assert math.isclose(a2.f, 600.0 * chi20 * chi20, rel_tol=1e-12)
    assert abs(a2.f / f19 / 2.0 - 1.0) < 0.02
    assert fs[18] == f19 and fs[19] == a2.f
    va = (model.jacobian(a.q) @ a.zeta)[0]
    vb = (model.jacobian(b.q) @ b.zeta)[0]
    assert va < vb < 0.0
    assert abs(a.f - b.f) > 0.1 * b.f
    # hold() across the change: the wrench follows the stiffness at the new time
    h = Plant(model, contact=hard, q0=q0)
    for _ in range(20):
        h.hold()
    assert math.isclose(h.f, 2.0 * 0.45, rel_tol=1e-9)


def test_schedule_validation():
    def mk(s, k=300.0):
        return ContactModel([0, 0, 0], [1.0, 0, 0], k=k, k_schedule=s)

    with pytest.raises(ValueError, match="strictly increasing"):
        mk([(2.0, 100.0), (1.0, 200.0)])
    with pytest.raises(ValueError, match="strictly increasing"):
        mk([(1.0, 100.0), (1.0, 200.0)])
    with pytest.raises(ValueError, match="stiffness k must be > 0"):
        mk([(1.0, 100.0), (2.0, 0.0)])
    with pytest.raises(ValueError, match="stiffness k must be > 0"):
        mk([(1.0, -5.0)])
    with pytest.raises(ValueError, match="stiffness k must be > 0"):
        mk([(1.0, float("nan"))])
    with pytest.raises(ValueError, match="time t must be finite"):
        mk([(float("inf"), 100.0)])
    with pytest.raises(ValueError, match="pair"):
        mk([(1.0, 100.0, 3.0)])
    with pytest.raises(ValueError, match="pairs"):
        mk(5.0)
    assert mk([]).k_schedule == () and mk(None).stiffness(1.0) == 300.0
    assert mk(np.array([[1.0, 100.0]])).stiffness(1.0) == 100.0
