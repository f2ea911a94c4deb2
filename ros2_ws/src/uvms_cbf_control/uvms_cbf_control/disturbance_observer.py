"""Momentum-based observer of the lumped generalized disturbance delta (beyond the paper; derivation
note D26), pure numpy.

Dynamics (paper eq. (7)): M zeta_dot + h + J^T lambda + delta = tau, with p = M zeta:
    p_dot = M_dot zeta + tau - h - J^T lambda - delta.
The estimate follows delta through a first-order filter of bandwidth K_O (1/s) without differentiating
zeta (only M, whose change is smooth):
    delta_hat = K_O [ int (tau - h - J^T lambda + M_dot zeta - delta_hat) dt - (p - p_0) ],
so that d/dt delta_hat = K_O (delta - delta_hat). Discrete form at the controller period: the integral
takes the command applied over the last period (zero-order hold) and the previous estimate, M_dot zeta is
(M_k - M_{k-1}) zeta_k / dt. delta lumps everything the nominal model does not know: current drag, model
error, buoyancy mismatch, contact-force error.
"""

from __future__ import annotations

import numpy as np


class MomentumObserver:
    """update(t, M, zeta, tau_applied, h_plus_JtL) -> delta_hat (10,). tau_applied: the torque that acted
    since the previous update (the last command); h_plus_JtL: h + J^T lambda of the nominal model now."""

    def __init__(self, gain: float, n: int = 10):
        if not gain > 0.0:
            raise ValueError(f"observer gain must be > 0, got {gain}")
        self.gain = float(gain)
        self.n = n
        self.reset()

    def reset(self) -> None:
        self.t_prev = None
        self.M_prev = None
        self.p0 = None
        self.hJ_prev = None
        self.integral = np.zeros(self.n)
        self.delta_hat = np.zeros(self.n)

    def update(self, t: float, M, zeta, tau_applied, h_plus_JtL) -> np.ndarray:
        p = M @ zeta
        if self.t_prev is None:
            self.p0, self.M_prev, self.hJ_prev, self.t_prev = p, M, h_plus_JtL, t
            return self.delta_hat
        if not t > self.t_prev:
            return self.delta_hat
        dt = t - self.t_prev
        M_dot_zeta = (M - self.M_prev) @ zeta / dt
        # rectangle rule over the last period: the command that acted, h + J^T lambda at its start
        self.integral = self.integral + dt * (tau_applied - self.hJ_prev + M_dot_zeta - self.delta_hat)
        self.delta_hat = self.gain * (self.integral - (p - self.p0))
        self.M_prev, self.hJ_prev, self.t_prev = M, h_plus_JtL, t
        return self.delta_hat
