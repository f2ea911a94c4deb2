"""Sea-current models: accelerations of every current, SeaCurrent (wave + bias + Gauss-Markov gusts)."""

import math

import numpy as np
import pytest

from uvms_model.current import (
    ConstantCurrent,
    FunctionCurrent,
    PaperCurrent,
    SeaCurrent,
    SinusoidalCurrent,
    as_current,
    no_current,
    paper_current,
)


def _fd(cur, t, h):
    return (cur(t + h) - cur(t - h)) / (2.0 * h)


def test_every_current_has_its_acceleration():
    """ConstantCurrent / no_current: acceleration exactly 0. SinusoidalCurrent and paper_current: exact
    A omega cos(omega t) (1e-15 abs) and equal to a central difference (h = 1e-4, 1e-9 abs; truncation
    h^2/6 A omega^3 < 1e-10). paper_current(t) is bit-identical to the former plain function
    0.1 sin(pi t / 25) and is a SinusoidalCurrent(0.1 (1,1,1), pi/25). FunctionCurrent: central difference
    with h = 1e-4 (1e-9 abs for a sine), or the exact accel_fn if given; plain callables are wrapped by
    as_current."""
    c = ConstantCurrent([0.1, -0.2, 0.05])
    for t in (0.0, 1.5, 100.0):
        assert np.array_equal(c.acceleration(t), np.zeros(3))
        assert np.array_equal(no_current(t), np.zeros(3)) and np.array_equal(
            no_current.acceleration(t), np.zeros(3)
        )
    s = SinusoidalCurrent([0.1, -0.05, 0.02], 0.7)
    assert isinstance(paper_current, PaperCurrent) and isinstance(paper_current, SinusoidalCurrent)
    assert np.array_equal(paper_current.amplitude, [0.1, 0.1, 0.1]) and paper_current.omega == math.pi / 25
    for t in np.linspace(0.0, 60.0, 241):
        assert np.allclose(s.acceleration(t), s.amplitude * 0.7 * np.cos(0.7 * t), atol=1e-15, rtol=0)
        assert np.allclose(s.acceleration(t), _fd(s, t, 1e-4), atol=1e-9, rtol=0)
        sp = 0.1 * math.sin(math.pi * t / 25.0)
        assert np.array_equal(paper_current(t), np.array([sp, sp, sp]))
        a_ref = 0.1 * math.pi / 25 * math.cos(math.pi * t / 25)
        assert np.allclose(paper_current.acceleration(t), [a_ref] * 3, atol=1e-15, rtol=0)
        assert np.allclose(paper_current.acceleration(t), _fd(paper_current, t, 1e-4), atol=1e-9, rtol=0)
    f = FunctionCurrent(lambda t: [0.2 * math.sin(1.3 * t), 0.0, 0.1 * t])
    assert FunctionCurrent.FD_STEP == 1e-4
    for t in (0.0, 0.4, 7.0):
        assert np.allclose(f.acceleration(t), [0.26 * math.cos(1.3 * t), 0.0, 0.1], atol=1e-9, rtol=0)
    fe = FunctionCurrent(lambda t: [t * t, 0, 0], accel_fn=lambda t: [2 * t, 0, 0])
    assert np.array_equal(fe.acceleration(3.0), [6.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="shape"):
        FunctionCurrent(lambda t: [0.0, 0.0]).acceleration(0.0)
    w = as_current(lambda t: [0.1, 0.0, 0.0])
    assert isinstance(w, FunctionCurrent) and np.array_equal(w.acceleration(2.0), np.zeros(3))
    assert as_current(None) is no_current and as_current(s) is s


def _sea(**kw):
    base = dict(
        amplitude=[0.1, 0.05, 0.02],
        omega=[0.3, 0.5, 1.1],
        phase=[0.2, -1.0, 2.0],
        bias=[0.05, -0.02, 0.01],
        gust_std=[0.04, 0.02, 0.01],
        gust_tau=1.5,
        gust_seed=7,
        gust_dt=0.05,
    )
    base.update(kw)
    return SeaCurrent(**base)


def test_sea_current_acceleration_matches_finite_differences():
    """SeaCurrent.acceleration vs central differences of __call__ (h = 1e-5 s) at 400 random times in
    (0, 120) s that are more than 2h away from a gust grid point: < 1e-6 m/s^2 (the piecewise cubic's
    truncation error is h^2/6 |v'''| ~ 1e-8, round-off ~ 1e-11; |a| ~ 0.1-1 m/s^2). Across the grid
    points the interpolant is C1: value and acceleration jump < 1e-6 over +-1e-9 s. Without gusts the
    wave part is exact: bias + A sin(omega t + phase) and A omega cos(omega t + phase) to 1e-15."""
    sc = _sea()
    rng = np.random.default_rng(3)
    h = 1e-5
    n = 0
    for t in rng.uniform(0.0, 120.0, 600):
        u = t / sc.gust_dt
        if min(u - math.floor(u), math.ceil(u) - u) * sc.gust_dt < 2 * h:
            continue
        n += 1
        assert np.max(np.abs(sc.acceleration(t) - _fd(sc, t, h))) < 1e-6
    assert n > 400
    for k in range(1, 200):
        tk = k * sc.gust_dt
        assert np.max(np.abs(sc(tk + 1e-9) - sc(tk - 1e-9))) < 1e-6
        assert np.max(np.abs(sc.acceleration(tk + 1e-9) - sc.acceleration(tk - 1e-9))) < 1e-6
    # the gusts are really there: |a| of the gust part dominates the wave's here
    assert np.max(np.abs(sc.gust_rate(10.01))) > 0.01
    w = _sea(gust_std=0.0)
    for t in (0.0, 3.3, 50.0):
        ref = w.bias + w.amplitude * np.sin(w.omega * t + w.phase)
        assert np.allclose(w(t), ref, atol=1e-15, rtol=0)
        dref = w.amplitude * w.omega * np.cos(w.omega * t + w.phase)
        assert np.allclose(w.acceleration(t), dref, atol=1e-15, rtol=0)
    # scalar omega broadcasts; t <= 0 holds the first grid value with zero rate
    s1 = SeaCurrent(amplitude=0.1, omega=2.0)
    assert np.allclose(s1(0.3), 0.1 * np.sin(0.6) * np.ones(3), atol=1e-15)
    g = _sea()
    assert np.array_equal(g.gust(-1.0), g.gust(0.0)) and np.array_equal(g.gust_rate(-1.0), np.zeros(3))


def test_sea_current_reproducible_and_query_order_independent():
    """Same seed -> bitwise identical values whatever the order and times of the queries (one instance
    queried forward on a 2 ms grid over 40 s, one queried first far ahead (t = 3000 s) and then in a
    random order); a different seed gives a different gust; gust_std = 0 uses no RNG and has no gust;
    deep copies and pickles continue the same sequence."""
    ts = np.arange(0.0, 40.0, 2e-3)
    a = _sea()
    va = np.array([a(t) for t in ts])
    aa = np.array([a.acceleration(t) for t in ts])
    b = _sea()
    far = b(3000.0)
    perm = np.random.default_rng(0).permutation(len(ts))
    vb = np.empty_like(va)
    ab = np.empty_like(aa)
    for i in perm:
        vb[i] = b(ts[i])
        ab[i] = b.acceleration(ts[i])
    assert np.array_equal(va, vb) and np.array_equal(aa, ab)
    assert np.array_equal(a(3000.0), far)
    c = _sea(gust_seed=8)
    assert np.max(np.abs(np.array([c(t) for t in ts[::100]]) - va[::100])) > 1e-3
    d = _sea(gust_std=[0.0, 0.0, 0.0])
    assert d._rng is None and np.array_equal(d.gust(5.0), np.zeros(3))
    assert d._rng is None and not d._coef
    # copies (pickle / deepcopy, e.g. of a scenario assembly) continue the same sequence
    import copy
    import pickle

    e = _sea()
    e(10.0)
    for f in (copy.deepcopy(e), pickle.loads(pickle.dumps(e))):
        assert np.array_equal(f(200.0), a(200.0)) and np.array_equal(f(5.0), a(5.0))
    assert SeaCurrent.from_dict({"bias": [0.1, 0, 0], "gust_std": 0.01})(1.0).shape == (3,)
    with pytest.raises(ValueError, match="unknown key"):
        SeaCurrent.from_dict({"bias": [0.1, 0, 0], "gusts": 0.01})


def test_sea_current_validation():
    with pytest.raises(ValueError, match="gust_std"):
        SeaCurrent(gust_std=[0.1, -0.1, 0.0])
    with pytest.raises(ValueError, match="gust_tau"):
        SeaCurrent(gust_std=0.1, gust_tau=0.0)
    with pytest.raises(ValueError, match="gust_dt"):
        SeaCurrent(gust_dt=-1.0)
    with pytest.raises(ValueError, match="omega"):
        SeaCurrent(omega=[1.0, 2.0])
    with pytest.raises(ValueError, match="amplitude"):
        SeaCurrent(amplitude=[np.nan, 0, 0])


def test_sea_current_gust_statistics():
    """Gauss-Markov gusts, std (0.05, 0.02, 0.1) m/s, tau = 2 s, grid 0.05 s, 10^4 s (2e5 grid points,
    5000 correlation times), sampled at the grid points through __call__ (bias 0, no wave):
      per-axis std within 5 % (estimator sd ~1 %: the AR(1) has ~2500 independent samples),
      tau from the lag-1 autocorrelation -dt / ln(rho_1) within 10 % (estimator sd ~2 %),
      autocorrelation at lag tau within 0.05 of exp(-1), cross-axis correlation |r| < 0.05,
      and at 2e4 random off-grid times the std within 5 % (the interpolant is 0.3 % smoother at
      dt/tau = 0.025). The seed is fixed, so the test is deterministic (cannot flake); the tolerances are
    ~5 sd of the estimators, so they would also hold for almost any other seed."""
    std = np.array([0.05, 0.02, 0.1])
    tau, dt = 2.0, 0.05
    sc = SeaCurrent(gust_std=std, gust_tau=tau, gust_dt=dt, gust_seed=11)
    n = 200_000
    x = np.array([sc(k * dt) for k in range(1, n + 1)])
    s = x.std(axis=0)
    assert np.all(np.abs(s / std - 1.0) < 0.05), s
    xc = x - x.mean(axis=0)
    r1 = (xc[1:] * xc[:-1]).mean(axis=0) / xc.var(axis=0)
    tau_hat = -dt / np.log(r1)
    assert np.all(np.abs(tau_hat / tau - 1.0) < 0.10), tau_hat
    lag = int(round(tau / dt))
    r_tau = (xc[lag:] * xc[:-lag]).mean(axis=0) / xc.var(axis=0)
    assert np.all(np.abs(r_tau - math.exp(-1.0)) < 0.05), r_tau
    cc = np.corrcoef(xc.T)
    assert np.max(np.abs(cc[np.triu_indices(3, 1)])) < 0.05
    ts = np.random.default_rng(12).uniform(0.0, n * dt, 20_000)
    so = np.array([sc(t) for t in ts]).std(axis=0)
    assert np.all(np.abs(so / std - 1.0) < 0.05), so
