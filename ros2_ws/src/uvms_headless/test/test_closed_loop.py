"""Headless closed loop on the real uvms_model (true = perturbed plant, nominal controller model).

Paper scenario (60 s, current 0.1 sin(pi t/25) on x, y, z, 5 % F/T noise), judged by THE verdict
(uvms_analysis.verdict on the headless report, as `headless` judges it: contact never lost (every 1 kHz
plant step), f in [f_min, f_max], every error strictly inside its bounds, |xi| < 1, barriers >= 0, no
slack, every QP solved), and beyond it on the TRUE plant at every 100 Hz sample, no tolerance added: every
true error (true force and pose) strictly inside (-Mlo_i, Mhi_i), b_i, b_k, b_d, b_v >= 0.
"""

import numpy as np
import pytest

from uvms_analysis.verdict import Condition, judge
from uvms_cbf_control.core import ControllerCore
from uvms_headless.loop import run_headless
from uvms_headless.report import headless_report
from uvms_scenario.assembly import assemble, build_plant, current_model
from uvms_scenario.scenario import load_scenario

OFF = dict(kinematic_cbf=False, velocity_cbf=False, energy_cbf=False)


def verdict_of(ts, sc):
    """THE safety verdict (uvms_analysis.verdict) of a headless run, as the `headless` tool judges it."""
    return judge(headless_report(ts, sc)[2])


def true_plant_violations(ts):
    """What the verdict does not look at, on the TRUE plant at every controller tick ({} when all hold):
    the true errors (true force, true pose) strictly inside their bounds ("error_bounds"), and the
    barriers of those true errors b_i, the soft-min b_k, the energy b_d and velocity b_v barriers >= 0."""
    v = {}
    if np.any(ts.e_true <= ts.e_lo) or np.any(ts.e_true >= ts.e_hi):
        v["error_bounds"] = True
    for name in ("b_i", "b_k", "b_d", "b_v"):
        if np.nanmin(getattr(ts, name)) < 0.0:
            v[name] = float(np.nanmin(getattr(ts, name)))
    return v


@pytest.fixture(scope="module")
def paper_run():
    sc = load_scenario("paper")
    return sc, run_headless(sc)


def test_paper_scenario_safe(paper_run):
    sc, ts = paper_run
    assert ts.t[-1] >= sc.duration - 0.011 and len(ts.t) == int(sc.duration * 100)
    verdict = verdict_of(ts, sc)
    assert verdict.safe, verdict.reasons
    assert true_plant_violations(ts) == {}, true_plant_violations(ts)
    assert np.all(ts.qp_ok), [s for s in ts.qp_status if s != "solved"][:5]
    assert np.nanmax(ts.slack) < 1e-9
    assert np.max(ts.residual) <= 1e-6
    assert np.max(ts.kin_residual) < 1e-3  # J zeta_r realises x_dot_star (m/s, rad/s)
    print(ts.summary())


def test_paper_noise_and_current_are_on(paper_run):
    sc, ts = paper_run
    assert current_model(sc)(12.5)[0] == pytest.approx(0.1)
    # the raw F/T force the paper profile uses: 5 % of f_d = 0.05 N std
    raw = run_headless(sc.with_overrides({"controller": "paper"}), duration=5.0)
    assert np.std(raw.f_meas - raw.f_true) > 0.03
    # the robust profile's force estimate (derivation note D29): its error inside the stated bound at every
    # tick of the recorded run, and far below the raw noise
    err = np.abs(ts.f_meas - ts.f_true)
    assert np.all(err <= ts.force_bound), float(np.max(err - ts.force_bound))
    assert 0.0 < np.std(ts.f_meas - ts.f_true) < 0.3 * np.std(raw.f_meas - raw.f_true)


def test_nodes_and_loop_share_the_core():
    """ControllerCore methods reproduce the loop's numbers for the same inputs (determinism)."""
    sc = load_scenario("paper")
    a1, a2 = assemble(sc), assemble(load_scenario("paper"))
    c1, c2 = ControllerCore(a1), ControllerCore(a2)
    plant = build_plant(a1)
    q, z = plant.q, plant.zeta
    w_S = np.array([0.45, 0.01, -0.02, 0.0, 0.001, 0.0])
    k1, k2 = c1.kinematic_step(0.0, q, z, w_S), c2.kinematic_step(0.0, q, z, w_S)
    t1 = c1.torque_step(0.0, q, z, w_S, k1.zeta_r, k1.zeta_r_dot)
    t2 = c2.torque_step(0.0, q, z, w_S, k2.zeta_r, k2.zeta_r_dot)
    assert np.array_equal(k1.zeta_r, k2.zeta_r) and np.allclose(t1.tau, t2.tau, atol=1e-9)


def test_sensor_frame_round_trip():
    from uvms_cbf_control.core import lambda_I_from_sensor
    from uvms_model.contact import ContactModel

    rng = np.random.default_rng(3)
    from scipy.spatial.transform import Rotation

    for _ in range(50):
        lam = rng.normal(size=6)
        p_e, p_S = rng.normal(size=3), rng.normal(size=3)
        R = Rotation.random(random_state=rng.integers(1e9)).as_matrix()
        w_S = ContactModel.wrench_in_sensor(lam, p_e, R, p_S)
        assert np.allclose(lambda_I_from_sensor(w_S, R, p_S, p_e), lam, atol=1e-12)


@pytest.fixture(scope="module")
def hard_runs():
    """paper_hard.yaml (ablation variant, header of the file): fast 0.16 m / 11 s reference, nominal
    kinematic law without reference feed-forward, gamma = 0.2. Full duration (30 s) ON and OFF."""
    sc = load_scenario("paper_hard")
    ts_on = run_headless(sc)
    ts_off = run_headless(load_scenario("paper_hard"), switches=OFF)
    for tag, ts in (("ON", ts_on), ("OFF", ts_off)):
        print(tag, ts.summary())
    return sc, ts_on, ts_off


def test_ablation_cbf_off_violates(hard_runs):
    """Proof the checks can fail: with the three CBF layers off the nominal law lags the reference and
    e_y leaves its bound (TRUE values), so b_y < 0."""
    sc, _, ts_off = hard_runs
    assert ts_off.t[-1] >= sc.duration - 0.011
    v = true_plant_violations(ts_off)
    assert "error_bounds" in v and "b_i" in v, v
    verdict = verdict_of(ts_off, sc)
    assert not verdict.safe and Condition.E_Y in verdict.violated, verdict
    ratio = np.where(ts_off.e_true >= 0, ts_off.e_true / ts_off.e_hi, ts_off.e_true / ts_off.e_lo)
    assert np.max(ratio[:, 1]) > 1.2  # e_y beyond its bound by > 20 % (measured 1.53)
    assert not np.any(ts_off.kin_active)  # the filter really was off


def test_ablation_full_controller_safe(hard_runs):
    """Same variant, full controller: every check of test_paper_scenario_safe holds, no tolerance added,
    and the kinematic CBF is what made the difference (its e_y clip was active)."""
    sc, ts_on, _ = hard_runs
    assert ts_on.t[-1] >= sc.duration - 0.011 and len(ts_on.t) == int(sc.duration * 100)
    verdict = verdict_of(ts_on, sc)
    assert verdict.safe, verdict.reasons
    assert true_plant_violations(ts_on) == {}, true_plant_violations(ts_on)
    assert ts_on.f_phys.min() > 0.0
    assert np.all(ts_on.qp_ok), [s for s in ts_on.qp_status if s != "solved"][:5]
    assert np.nanmax(ts_on.slack) < 1e-9  # neither row needed slack on this run (reported)
    assert np.max(ts_on.residual) <= 1e-6
    assert np.max(ts_on.kin_residual) < 1e-3
    assert np.mean(ts_on.kin_active[:, 1]) > 0.1  # e_y clip active (measured ~46 % of the samples)
