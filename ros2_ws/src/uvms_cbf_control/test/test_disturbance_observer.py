"""MomentumObserver (derivation note D26): converges to a constant disturbance on a plant with a
configuration-dependent mass matrix, at the rate its gain sets."""

import numpy as np
import pytest

from uvms_cbf_control.disturbance_observer import MomentumObserver

DT = 0.01  # controller period
SUB = 10  # plant steps per period (1 kHz plant, as the simulator)


def _mass(x):
    return np.diag([2.0 + np.sin(x[0]), 3.0 + 0.5 * np.cos(x[1])])


def _run(gain, delta, seconds):
    """2-DOF plant M(x) x_ddot + h + delta = tau, h = 0.3 v (damping), tau a varying command held per
    period; semi-implicit Euler at DT / SUB. Returns the estimate after `seconds`."""
    obs = MomentumObserver(gain, n=2)
    x, v = np.zeros(2), np.zeros(2)
    tau = np.zeros(2)
    est = None
    for k in range(int(round(seconds / DT)) + 1):
        t = k * DT
        est = obs.update(t, _mass(x), v, tau, 0.3 * v).copy()
        tau = np.array([np.sin(0.7 * t), 0.5 * np.cos(1.3 * t)]) - 0.5 * x  # next command (held)
        for _ in range(SUB):
            acc = np.linalg.solve(_mass(x), tau - 0.3 * v - delta)
            v = v + DT / SUB * acc
            x = x + DT / SUB * v
    return est


@pytest.mark.parametrize("gain", [2.0, 5.0])
def test_the_estimate_converges_to_a_constant_disturbance(gain):
    delta = np.array([0.8, -0.4])
    est = _run(gain, delta, 10.0 / gain + 2.0)  # 10 time constants and more
    # discretisation (ZOH command, 1 kHz plant against a 100 Hz observer) leaves a small bias: <= 2 %
    assert np.allclose(est, delta, rtol=0.0, atol=0.02 * np.max(np.abs(delta))), est


def test_after_one_time_constant_the_estimate_is_about_63_percent():
    delta = np.array([1.0, 1.0])
    est = _run(2.0, delta, 0.5)  # 1 / gain
    assert np.all((0.55 < est) & (est < 0.72)), est


def test_a_non_positive_gain_is_refused():
    with pytest.raises(ValueError, match="gain must be > 0"):
        MomentumObserver(0.0)
