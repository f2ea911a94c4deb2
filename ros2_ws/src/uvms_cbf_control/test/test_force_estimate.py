"""The force estimate with a stated error bound (derivation note D29): |f - f_hat| <= eps on constructed
runs where its assumptions hold (every sample, several seeds), the first sample bounded by the kinematics,
the steady bound well below the raw noise bound, and each assumption's failure said as such."""

import numpy as np
import pytest

from uvms_cbf_control.force_estimate import ForceEstimator, ForceEstimatorConfig, ForceEvidence

K_TRUE, LAW_P = 300.0, 2.0
DT = 0.01
SIGMA = 0.05
N_SIGMA = 5.0


def estimator(k_lo=240.0, k_hi=360.0, gain=0.1):
    return ForceEstimator(
        ForceEstimatorConfig(
            noise_std=SIGMA,
            n_sigma=N_SIGMA,
            gain=gain,
            law_exponent=LAW_P,
            k_lo=k_lo,
            k_hi=k_hi,
            dphi_lo=13.0,
            dphi_hi=52.0,
        )
    )


def trajectory(n, seed, v_amp=0.002, k=K_TRUE):
    """A pressing motion: chi(t) around 5.8 cm (f ~ 1 N), v_n a slow sinusoid; true f and noisy f_m."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    v = v_amp * np.sin(0.5 * t)
    chi = np.sqrt(1.0 / k) + np.concatenate([[0.0], np.cumsum(v[:-1]) * DT])
    f = k * chi**LAW_P
    return chi, v, f, f + rng.normal(0.0, SIGMA, n)


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_the_bound_holds_on_every_sample_and_settles_well_below_the_raw_noise_bound(seed):
    est = estimator()
    chi, v, f, f_m = trajectory(6000, seed)
    errors, eps = [], []
    for i in range(len(f)):
        out = est.update(f_m[i], chi[i], v[i], DT if i else 0.0)
        assert out.evidence is ForceEvidence.CONSISTENT, i
        errors.append(abs(f[i] - out.f_hat))
        eps.append(out.eps)
    errors, eps = np.array(errors), np.array(eps)
    assert np.all(errors <= eps), int(np.argmax(errors - eps))
    steady = est.cfg.steady_noise_bound
    lag = (1 - 0.1) / 0.1 * DT * (19.5 + 52.0 * 0.5 * DT) * 0.002  # the D part's limit at |v_n| <= 2 mm/s
    assert steady <= eps[-1] <= steady + lag and steady < 0.25 * N_SIGMA * SIGMA
    # the bound is not loose by orders: the largest error uses a good part of it
    assert errors.max() > 0.3 * eps[np.argmax(errors)]


def test_the_first_sample_is_bounded_by_the_kinematics():
    chi = np.sqrt(0.45 / K_TRUE)
    out = estimator().update(0.45 + 0.2, chi, 0.0, 0.0)  # a noisy first sample, 4 sigma high
    lo, hi = 0.45 + 0.2 - N_SIGMA * SIGMA, 360.0 * chi**2
    assert out.f_hat == pytest.approx(0.5 * (lo + hi)) and out.eps == pytest.approx(0.5 * (hi - lo))
    assert abs(out.f_hat - 0.45) <= out.eps and out.eps < N_SIGMA * SIGMA


def test_a_stiffness_outside_k_range_is_said():
    est = estimator()
    chi, v, f, f_m = trajectory(600, 6, k=600.0)  # k = 600 > k_hi = 360: the kinematics under-predict f
    seen = [est.update(f_m[i], chi[i], v[i], DT if i else 0.0) for i in range(len(f))]
    assert seen[0].evidence is ForceEvidence.STIFFNESS_INCONSISTENT
    assert sum(o.evidence is ForceEvidence.STIFFNESS_INCONSISTENT for o in seen) > 0.9 * len(seen)
    # the ablation: the same run with k inside the range is never flagged
    est = estimator()
    chi, v, f, f_m = trajectory(600, 6)
    assert all(est.update(f_m[i], chi[i], v[i], DT if i else 0.0).evidence == 0 for i in range(len(f)))


def test_a_measurement_beyond_the_noise_bound_is_said():
    est = estimator()
    chi = np.sqrt(1.0 / K_TRUE)
    for i in range(100):
        assert est.update(1.0, chi, 0.0, DT if i else 0.0).evidence is ForceEvidence.CONSISTENT
    out = est.update(1.0 + 12 * SIGMA, chi, 0.0, DT)  # a 12-sigma outlier at rest
    assert out.evidence is ForceEvidence.MEASUREMENT_INCONSISTENT
